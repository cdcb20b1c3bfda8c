"""The forbidden region F(i, θ) = ∪_{j≠i} NFP(P_j, P_i^θ) and placements on its boundary.

Every point of ∂F places copy i touching others without overlap (seed §CORL, DESIGN §4), holes
of F included (free pockets). Bounding-box evaluation of a candidate is O(1): the others' box is
fixed, and along one boundary edge the box area is a product of two piecewise-linear functions
of the edge parameter whose pieces are monotone or concave, so its minimum over ∂F lies at a
vertex or where an edge of the moving box lines up with an edge of the others' box. Those
candidates make `best_placement` exact over the whole boundary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .geometry import Ring, box_minus_region, packed_rings, region, region_rings, resample_ring, successors
from .instance import Instance
from .layout import Layout, copy_boxes, rotated_box
from .nfp_cache import NFPCache
from .panel import panel_cost
from .verify import placement_problem

MAX_CHECKED = 64  # candidates tried, best first, before a move gives up


def forbidden_boundary(inst: Instance, cache: NFPCache, layout: Layout, c: int, rot: float,
                       present: np.ndarray | None = None, window: np.ndarray | None = None,
                       boxes: np.ndarray | None = None) -> list[Ring]:
    """Rings of ∂F for copy c at rotation `rot`, against the copies flagged in `present`
    (default: all others). With `window` ([x0, y0, x1, y1] of c's translations) the boundary of
    the free translations inside it instead: only the copies whose NFPs reach into the window
    are read, so a move's cost follows its neighbourhood, not the kit; every point of those
    rings places the copy without overlap (W's own edges included, where no copy touches).
    `boxes`: the layout's copy boxes, when the caller has them."""
    copies = inst.copies_array
    keep = np.ones(len(copies), bool) if present is None else present.copy()
    keep[c] = False
    if window is not None:
        boxes = copy_boxes(inst, layout) if boxes is None else boxes
        keep &= cache.may_reach(boxes, copies, rotated_box(inst, int(copies[c]), rot), int(copies[c]), window)
    others = np.flatnonzero(keep)
    rings = cache.placed(copies[others], layout.rotation[others], layout.translation[others], int(copies[c]), rot)
    if window is not None:
        return box_minus_region(window, rings, cache.scale)
    if len(others) <= 1:
        return rings
    return region_rings(region(rings, cache.scale), cache.scale)


def sample_boundary(rings: list[Ring], n: int, rng: np.random.Generator) -> np.ndarray:
    """About n points spread uniformly by arc length over all rings (randomized rounding of
    each ring's share)."""
    lengths = np.array([np.hypot(*np.diff(np.vstack([r, r[:1]]), axis=0).T).sum() for r in rings])
    counts = np.floor(n * lengths / lengths.sum() + rng.random(len(rings))).astype(int)
    pts = [resample_ring(r, k) for r, k in zip(rings, counts) if k > 0]
    return np.vstack(pts) if pts else np.empty((0, 2))


@dataclass
class Placement:
    translation: np.ndarray
    cost: float          # panel cost of the layout with the copy placed there (hybridnest.panel)
    gravity: float       # squared distance of the copy's box centre to the others' box centre


def _candidates(rings: list[Ring], box: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Boundary vertices plus the points where the moving box lines up with the others' box."""
    pts, starts = packed_rings(rings)
    return _lined_up(pts, successors(starts), others - box)


@numba.njit(cache=True)
def _lined_up(pts, nxt, gaps):
    """`_candidates` in one kernel: the vertices `pts` (each edge from a vertex to its `nxt`),
    then, axis by axis, low side then high, the inner points of edges where the moving box's
    side meets the others' (its reference point moved by that side's entry of `gaps`)."""
    n = pts.shape[0]
    out = np.empty((5 * n, 2))
    out[:n] = pts
    m = n
    for axis in range(2):
        for side in (axis, axis + 2):
            for i in range(n):
                d = pts[nxt[i], axis] - pts[i, axis]
                if d == 0.0:
                    continue
                s = (gaps[side] - pts[i, axis]) / d
                if 0.0 < s < 1.0:
                    out[m, 0] = pts[i, 0] + s * (pts[nxt[i], 0] - pts[i, 0])
                    out[m, 1] = pts[i, 1] + s * (pts[nxt[i], 1] - pts[i, 1])
                    m += 1
    return out[:m]


def evaluate(inst: Instance, points: np.ndarray, box: np.ndarray, others: np.ndarray | None,
             aspect: tuple[float, float] | None = None):
    """Panel cost (the bounding-box area without constraints; inf where the panel is exceeded)
    and gravity of placing a copy whose box (at translation 0) is `box` at each of `points`,
    next to fixed copies whose joint box is `others` (None when alone). With `aspect` (least,
    most; 1 <= least <= most; an unconstrained panel only) the cost is instead the area of the
    least rectangle around the box whose aspect ratio, either way up, lies in that range: what a
    constructive start grows, aimed at one shape (least = most) or kept from strips (1, most)."""
    x0, y0 = points[:, 0] + box[0], points[:, 1] + box[1]
    x1, y1 = points[:, 0] + box[2], points[:, 1] + box[3]
    if others is None:
        w, h, g = x1 - x0, y1 - y0, np.zeros(len(points))
    else:
        w = np.maximum(x1, others[2]) - np.minimum(x0, others[0])
        h = np.maximum(y1, others[3]) - np.minimum(y0, others[1])
        cx, cy = (others[0] + others[2]) / 2, (others[1] + others[3]) / 2
        g = ((x0 + x1) / 2 - cx) ** 2 + ((y0 + y1) / 2 - cy) ** 2
    cost = panel_cost(inst.panel, inst.margin, w, h, inst.length_scale)
    if aspect is not None and not inst.panel.bounded:
        (least, most), long, short = aspect, np.maximum(w, h), np.minimum(w, h)
        cost = np.maximum(cost, np.maximum(long ** 2 / most, least * short ** 2))
    return cost, g


def others_box(boxes: np.ndarray, c: int, present: np.ndarray | None = None):
    """The joint box of the copies other than c flagged in `present` (default: all), None when
    there are none; `boxes`: the layout's copy boxes."""
    keep = np.ones(len(boxes), bool) if present is None else present.copy()
    keep[c] = False
    if not keep.any():
        return None
    b = boxes[keep]
    return np.array([b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()])


def best_placement(inst: Instance, cache: NFPCache, layout: Layout, c: int, rot: float,
                   rng: np.random.Generator, present: np.ndarray | None = None,
                   rings: list[Ring] | None = None, aspect: tuple[float, float] | None = None,
                   window: np.ndarray | None = None, boxes: np.ndarray | None = None) -> Placement | None:
    """The point of ∂F of least panel cost (ties: nearest the others' centre, then random); None
    when no point of ∂F fits the panel. `aspect`: the cost of `evaluate` aimed at that range of shapes
    (the candidates are then a heuristic: its minimum on an edge can lie between them).
    `window`: the least-cost free translation within it (`forbidden_boundary`). `boxes`: the
    layout's copy boxes, when the caller has them."""
    box = rotated_box(inst, inst.copies[c], rot)
    boxes = copy_boxes(inst, layout) if boxes is None else boxes
    others = others_box(boxes, c, present)
    if others is None:
        cost = float(evaluate(inst, np.zeros((1, 2)), box, None, aspect)[0][0])
        return Placement(np.zeros(2), cost, 0.0) if np.isfinite(cost) else None
    if rings is None:
        rings = forbidden_boundary(inst, cache, layout, c, rot, present, window, boxes)
    if not rings:
        return None
    pts = _candidates(rings, box, others)
    cost, grav = evaluate(inst, pts, box, others, aspect)
    ok = np.isfinite(cost)
    if not ok.any():
        return None
    pts, cost, grav = pts[ok], cost[ok], grav[ok]
    # least cost, then least gravity, then random; each pick must pass the verifier's own test
    # on the true outlines (a safety net under Clipper's rounding)
    order = np.lexsort((rng.random(len(pts)), np.round(grav, 9), np.round(cost / cost.min(), 9)))
    for k in order[:MAX_CHECKED]:
        if placement_problem(inst, layout, c, rot, pts[k], present) is None:
            return Placement(pts[k].copy(), float(cost[k]), float(grav[k]))
    return None

