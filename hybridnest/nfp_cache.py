"""Collision shapes of an instance's items and their no-fit polygons, cached by relative rotation.

NFP(R_a A, R_b B) = R_a · NFP(A, R_{b−a} B), so a pair needs one NFP per relative angle (at most
`rotation_bins` of them), and NFP(B, R_{−d} A) = −R_{−d} NFP(A, R_d B) halves that again
(DESIGN §4). Collision shapes are the outlines grown by half the spacing plus the collision
margin (dense ones then simplified by adding material only, DENSE_OUTLINE), so touching
collision shapes keep the true outlines `spacing` apart.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import NamedTuple

import numba
import numpy as np
import shapely

from .constants import (CLIPPER_RANGE, COLLISION_MARGIN, CROSSING_SAMPLES, DENSE_DEVIATION, DENSE_INFLATION,
                        DENSE_OUTLINE, NFP_CROSSINGS, PACKED_NFPS)
from .geometry import Ring, diameter, offset_polygon, offsets, packed_rings, signed_area, successors
from .instance import Instance
from .nfp import Shape, convolution_crossings, no_fit_polygon
from .simplify import inflated


def collision_rings(inst: Instance, k: int, scale: float) -> list[Ring]:
    """Item k's collision shape, an outline CCW then holes CW."""
    it = inst.items[k]
    grow = inst.spacing / 2 + COLLISION_MARGIN * inst.length_scale
    rings = offset_polygon(it.outline, list(it.holes), grow, scale)
    outer = max(rings, key=signed_area)
    rings = [outer] + [r for r in rings if signed_area(r) < 0]
    size = diameter(it.outline)
    if it.vertices > DENSE_OUTLINE:
        # simplified after growing: the grow has already filled notches narrower than the spacing
        rings = inflated(rings, DENSE_OUTLINE, DENSE_INFLATION, DENSE_DEVIATION * size)
    return _tamed(rings, size)


def _tamed(rings: list[Ring], size: float) -> list[Ring]:
    """`rings` simplified further, by adding material only, until their no-fit polygon with
    themselves has at most NFP_CROSSINGS crossings (a gear's teeth): each round takes away a
    fifth of the vertices, within twice the area and distance bounds of the round before (after
    16 rounds they bound nothing)."""
    area_ratio, deviation = DENSE_INFLATION, DENSE_DEVIATION
    for _ in range(16):
        if convolution_crossings(rings[0], np.ascontiguousarray(-rings[0]), CROSSING_SAMPLES) <= NFP_CROSSINGS:
            break
        rings = inflated(rings, int(0.8 * sum(len(r) for r in rings)), area_ratio, deviation * size)
        area_ratio, deviation = 2 * area_ratio, 2 * deviation
    return rings


class OrientedNFP(NamedTuple):
    """NFP(R_a A, R_b B) for A at translation 0: its rings, every ring edge as a row
    (x0, y0, x1, y1; rings in order), and its box [xmin, ymin, xmax, ymax]."""
    rings: list[Ring]
    edges: np.ndarray
    box: np.ndarray


class _StoredNFP(NamedTuple):
    """NFP(A, R_rel B) as the kernels read it: vertices of all rings, each ring's (start, end)
    in them and each vertex's successor on its ring."""
    pts: np.ndarray
    spans: list[tuple[int, int]]
    nxt: np.ndarray


@numba.njit(cache=True)
def _turned(pts, nxt, first, radians, sign, shift):
    """Groups of stored NFPs (group g: vertices first[g]:first[g + 1], nxt within the group)
    each turned by its own `radians`, scaled by its `sign` (±1) and moved by its `shift`: the
    vertices, their edges (x0, y0, x1, y1; each vertex to its successor) and each group's box,
    in one pass over every group (a move reads the NFPs against every other copy)."""
    n, groups = pts.shape[0], radians.shape[0]
    out = np.empty((n, 2))
    edges = np.empty((n, 4))
    boxes = np.empty((groups, 4))
    for g in range(groups):
        c, s = sign[g] * np.cos(radians[g]), sign[g] * np.sin(radians[g])
        lo, hi = first[g], first[g + 1]
        for i in range(lo, hi):
            out[i, 0] = c * pts[i, 0] - s * pts[i, 1] + shift[g, 0]
            out[i, 1] = s * pts[i, 0] + c * pts[i, 1] + shift[g, 1]
        for i in range(lo, hi):
            j = lo + nxt[i]
            edges[i, 0], edges[i, 1], edges[i, 2], edges[i, 3] = out[i, 0], out[i, 1], out[j, 0], out[j, 1]
        boxes[g, 0], boxes[g, 1] = out[lo:hi, 0].min(), out[lo:hi, 1].min()
        boxes[g, 2], boxes[g, 3] = out[lo:hi, 0].max(), out[lo:hi, 1].max()
    return out, edges, boxes


def _angle_key(degrees: float) -> float:
    return round(degrees % 360.0, 9) % 360.0


class NFPCache:
    def __init__(self, inst: Instance):
        self.scale = CLIPPER_RANGE / inst.length_scale
        rings = [collision_rings(inst, k, self.scale) for k in range(len(inst.items))]
        self.shapes = [Shape(r) for r in rings]
        # how far an item's collision shape reaches past its outline: at any rotation its box
        # lies within the outline's box grown by this much (the extremes are vertices)
        self.pad = np.array([max(shapely.Polygon(it.outline).distance(shapely.points(r[0])).max(), 0.0)
                             for it, r in zip(inst.items, rings)])
        self._store: dict[tuple[int, int, float], _StoredNFP] = {}   # a <= b only (DESIGN §4)
        self._packed: OrderedDict[tuple, tuple] = OrderedDict()
        self.computed = 0
        self.compute_s = 0.0   # time spent computing NFPs

    def __len__(self) -> int:
        return len(self._store)

    def _canonical(self, a: int, b: int, rel: float) -> _StoredNFP:
        """NFP(A, R_rel B) for a <= b, computed on first use."""
        key = (a, b, _angle_key(rel))
        hit = self._store.get(key)
        if hit is None:
            t0 = time.perf_counter()
            pts, starts = packed_rings(no_fit_polygon(self.shapes[a], self.shapes[b].rotated(key[2]), self.scale))
            hit = self._store[key] = _StoredNFP(pts, list(zip(starts[:-1].tolist(), starts[1:].tolist())),
                                                successors(starts))
            self.computed += 1
            self.compute_s += time.perf_counter() - t0
        return hit

    def _turn(self, fixed: list[tuple[int, float]], b: int, rot_b: float,
              shift: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list]:
        """The NFPs of each (item a, rotation rot_a) in `fixed`, moved by its row of `shift`
        (default: none), for item b moving at rotation rot_b: R_a NFP(A, R_{b-a} B), or for
        a > b, where the cache holds NFP(B, R_{a-b} A), −R_b of it. All in one kernel call:
        (vertices, edges, first (key g's: first[g]:first[g + 1]), boxes, each key's stored NFP)."""
        stored, turn, sign = [], [], []
        for a, rot_a in fixed:
            if a <= b:
                stored.append(self._canonical(a, b, rot_b - rot_a))
                turn.append(rot_a)
                sign.append(1.0)
            else:
                stored.append(self._canonical(b, a, rot_a - rot_b))
                turn.append(rot_b)
                sign.append(-1.0)
        first = offsets([len(n.pts) for n in stored])
        pts, edges, boxes = _turned(np.concatenate([n.pts for n in stored]), np.concatenate([n.nxt for n in stored]),
                                    first, np.radians(turn), np.array(sign),
                                    np.zeros((len(stored), 2)) if shift is None else shift)
        return pts, edges, first, boxes, stored

    def oriented(self, a: int, rot_a: float, b: int, rot_b: float) -> OrientedNFP:
        """NFP of item a at rotation rot_a (translation 0) for item b moving at rotation rot_b."""
        pts, edges, _, boxes, (stored,) = self._turn([(a, rot_a)], b, rot_b)
        return OrientedNFP([pts[i:j] for i, j in stored.spans], edges, boxes[0])

    def packed(self, keys: tuple[tuple[int, float], ...], b: int, rot_b: float) -> tuple:
        """The oriented NFPs of every (item, rotation) in `keys` for item b moving at rot_b, packed
        for numba kernels: (edges stacked, first (edges of key g: first[g]:first[g + 1]), boxes
        (one per key)). An LRU of PACKED_NFPS: a separator reads the same packs all along."""
        key = (keys, b, rot_b)
        hit = self._packed.get(key)
        if hit is not None:
            self._packed.move_to_end(key)
            return hit
        _, edges, first, boxes, _ = self._turn(list(keys), b, rot_b)
        hit = self._packed[key] = (edges, first, boxes)
        if len(self._packed) > PACKED_NFPS:
            self._packed.popitem(last=False)
        return hit

    def may_reach(self, boxes: np.ndarray, items: np.ndarray, box: np.ndarray, item: int,
                  window: np.ndarray) -> np.ndarray:
        """Which of the copies with outline boxes `boxes` (placed) of `items` may have a placed
        NFP reaching into `window` ([x0, y0, x1, y1] of translations; a point: x0 = x1, y0 = y1)
        for a copy of `item` whose box at translation 0 is `box`, without reading the NFPs: their
        boxes lie within the boxes' Minkowski difference grown by both collision pads."""
        grow = (self.pad[items] + self.pad[item])[:, None]
        lo, hi = boxes[:, :2] - box[2:] - grow, boxes[:, 2:] - box[:2] + grow
        return (lo < window[2:]).all(axis=1) & (hi > window[:2]).all(axis=1)

    def placed(self, items: np.ndarray, rotations: np.ndarray, positions: np.ndarray, b: int,
               rot_b: float) -> list[Ring]:
        """The rings of the NFPs of copies of `items` placed at `rotations` and `positions` for item
        b moving at rotation rot_b (the copies' rings in order)."""
        if not len(items):
            return []
        pts, _, first, _, stored = self._turn(list(zip(items.tolist(), rotations.tolist())), b, rot_b, positions)
        return [pts[start + i:start + j] for start, n in zip(first.tolist(), stored) for i, j in n.spans]
