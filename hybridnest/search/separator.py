"""Compression through overlap: shrink the box, then separate the copies (DESIGN §6, after
sparrow's exploration phase and its separator, `JeroenGar/sparrow` src/optimizer/).

Relocate and ruin moves never leave the feasible set, so a layout whose box can shrink only when
many copies move together is a dead end for them. `compress` takes a slice of width `ratio` x
the box out of one axis at a random position (the copies beyond it shift in), which leaves
overlaps, and `separate` resolves them: every colliding copy in turn moves to the pose of least
weighted overlap inside the shrunk box, and the weights of pairs that keep colliding grow (guided
local search, as in sparrow). The overlap of a pair is its penetration depth, the distance from
the moving copy's reference point to the boundary of the pair's no-fit polygon when it lies
inside: the shortest translation that separates them, exact, and free with the NFP cache.
A share of the compressions can also swap two large copies first (sparrow's disruption of its
exploration phase; `SearchConfig.compress_swap`, off by default: it lost on P8 at 0.3).
"""

from __future__ import annotations

from itertools import chain
from typing import Callable

import numba
import numpy as np

from hybridnest.constants import COLLISION_MARGIN
from hybridnest.instance import Instance
from hybridnest.layout import Layout, copy_boxes, layout_cost, rotated_box
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import _point_segment_d2, layout_problems

from .proposals import RotationProposal

# sparrow's table of parameters (explore phase): K_x strikes of N_x rounds without progress,
# GLS weights grown by M_u on colliding pairs and decayed by M_d (never below 1) on the others
SEPARATE_STRIKES = 3
SEPARATE_ROUNDS = 10
WEIGHT_GROWTH = 1.2
WEIGHT_DECAY = 0.95
BOX_SAMPLES = 40        # poses drawn uniformly in the box per copy move ...
LOCAL_SAMPLES = 20      # ... and near the copy's current pose (LOCAL_SPREAD x the box size)
LOCAL_SPREAD = 0.05
REFINE_ROUNDS = 12      # coordinate descent after sampling, step halved when stuck
REFINE_STEP = 0.01      # first step, x the box size
REFINE_DIRECTIONS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])   # the steps tried each round
ROTATE_SHARE = 0.25     # copy moves that also try one other rotation
FIT_TRIES = 8           # rotations drawn for a copy that fits the shrunk box on none of its axes
LARGE_SHARE = 0.75      # large copies: the biggest ones holding this share of the area


@numba.njit(cache=True)
def _depths(points, edges, first, group, shift, boxes):
    """(m, K) penetration depths of `points` into K no-fit polygons. Polygon k is the one of its
    group, group[k], translated by shift[k]: the edges of group g are edges[first[g]:first[g + 1]]
    (x0, y0, x1, y1; even-odd rings); boxes[k] is polygon k's box, translated."""
    m, K = points.shape[0], group.shape[0]
    out = np.zeros((m, K))
    for p in range(m):
        for k in range(K):
            if (points[p, 0] <= boxes[k, 0] or points[p, 0] >= boxes[k, 2]
                    or points[p, 1] <= boxes[k, 1] or points[p, 1] >= boxes[k, 3]):
                continue
            px, py = points[p, 0] - shift[k, 0], points[p, 1] - shift[k, 1]
            inside = False
            best = np.inf
            for e in range(first[group[k]], first[group[k] + 1]):
                ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
                if (ay > py) != (by > py) and ax + (py - ay) * (bx - ax) / (by - ay) > px:
                    inside = not inside
                best = min(best, _point_segment_d2(px, py, ax, ay, bx, by))
            if inside:
                out[p, k] = np.sqrt(best)
    return out


class Overlaps:
    """Pairwise penetration depths of a (possibly overlapping) layout, and the weighted overlap
    of candidate poses of one copy against all others."""

    def __init__(self, inst: Instance, cache: NFPCache, layout: Layout):
        self.inst, self.cache, self.layout = inst, cache, layout
        # depths within the collision margin leave the true outlines apart: touching, not overlap
        self.touching = COLLISION_MARGIN * inst.length_scale
        n = len(inst.copies)
        self.depth = np.zeros((n, n))
        self.weight = np.ones((n, n))
        # only pairs whose NFP can hold the copy's reference point can overlap; each pair once
        # (depths are symmetric: NFP(B, A) = -NFP(A, B))
        boxes, copies = copy_boxes(inst, layout), inst.copies_array
        for c in range(n - 1):
            rot, here = float(layout.rotation[c]), layout.translation[c]
            cols = np.arange(c + 1, n)
            cols = cols[cache.may_reach(boxes[cols], copies[cols], rotated_box(inst, int(copies[c]), rot),
                                        int(copies[c]), np.tile(here, 2))]
            if len(cols):
                self.depth[c, cols] = self.depths(self.target(c, rot, cols), here[None])[0, cols]
        self.depth = np.maximum(self.depth, self.depth.T)

    def target(self, c: int, rot: float, cols: np.ndarray | None = None) -> tuple | None:
        """The no-fit polygons of copy c at rotation `rot` against the copies `cols` (default:
        every other), packed for `depths` (built once per pose search, evaluated many times).
        Copies of one item at one rotation share their NFP, looked up once."""
        copies, lay = self.inst.copies_array, self.layout
        if cols is None:
            cols = np.delete(np.arange(len(copies)), c)
        if not len(cols):
            return None
        item = copies[cols]
        keys, group = np.unique(np.stack([item, lay.rotation[cols]]), axis=1, return_inverse=True)
        nfps = [self.cache.oriented(int(k), float(r), int(copies[c]), rot) for k, r in keys.T]
        first = np.concatenate([[0], np.cumsum([len(n.edges) for n in nfps])]).astype(np.int64)
        shift = lay.translation[cols]
        boxes = np.array([n.box for n in nfps])[group] + np.tile(shift, 2)
        return np.vstack([n.edges for n in nfps]), first, group.astype(np.int64).ravel(), shift, boxes, cols

    def depths(self, target: tuple | None, points: np.ndarray) -> np.ndarray:
        """(m, n) depths of the target's copy at `points` into the target's copies (0 elsewhere)."""
        out = np.zeros((len(points), len(self.inst.copies)))
        if target is not None:
            *packed, cols = target
            out[:, cols] = _depths(np.ascontiguousarray(points, dtype=float), *packed)
        return np.where(out > self.touching, out, 0.0)

    def total(self) -> float:
        return float(np.triu(self.depth, 1).sum())

    def colliding(self) -> np.ndarray:
        return np.flatnonzero((self.depth > 0).any(axis=1))

    def place(self, c: int, rot: float, t: np.ndarray, depth_row: np.ndarray) -> None:
        self.layout.rotation[c], self.layout.translation[c] = rot, t
        self.depth[c], self.depth[:, c] = depth_row, depth_row

    def reweigh(self) -> None:
        hit = self.depth > 0
        self.weight = np.where(hit, self.weight * WEIGHT_GROWTH, np.maximum(1.0, self.weight * WEIGHT_DECAY))


def _translation_range(inst: Instance, c: int, rot: float, box: np.ndarray) -> np.ndarray | None:
    """[tx0, ty0, tx1, ty1]: where copy c's reference point may go so it stays inside `box`."""
    own = rotated_box(inst, inst.copies[c], rot)
    lo = box[:2] - own[:2]
    hi = box[2:] - own[2:]
    if (hi < lo).any():
        return None
    return np.concatenate([lo, hi])


def _best_pose(ov: Overlaps, c: int, rot: float, box: np.ndarray, rng: np.random.Generator):
    """(weighted overlap, translation, depth row) of the best pose of copy c at rotation `rot`
    inside `box`: the best of uniform and local samples, refined by coordinate descent."""
    span = _translation_range(ov.inst, c, rot, box)
    if span is None:
        return None
    lo, hi = span[:2], span[2:]
    size = box[2:] - box[:2]
    here = np.clip(ov.layout.translation[c], lo, hi)
    pts = np.vstack([here[None],
                     lo + rng.random((BOX_SAMPLES, 2)) * (hi - lo),
                     np.clip(here + rng.normal(0, LOCAL_SPREAD, (LOCAL_SAMPLES, 2)) * size, lo, hi)])
    w, target = ov.weight[c], ov.target(c, rot)

    def score(points):
        d = ov.depths(target, points)
        return d @ w, d

    e, d = score(pts)
    k = int(np.argmin(e))
    best_e, best_t, best_d = float(e[k]), pts[k], d[k]
    step = REFINE_STEP * size
    for _ in range(REFINE_ROUNDS):
        if best_e <= 0:
            break
        moves = np.clip(best_t + REFINE_DIRECTIONS * step, lo, hi)
        e, d = score(moves)
        k = int(np.argmin(e))
        if e[k] < best_e:
            best_e, best_t, best_d = float(e[k]), moves[k], d[k]
        else:
            step = step / 2
    return best_e, best_t.copy(), best_d


def separate(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
             box: np.ndarray, rng: np.random.Generator,
             should_stop: Callable[[], bool]) -> tuple[Layout | None, int]:
    """Push every copy inside `box` (turning one that spans it), then move colliding copies
    inside it until none collide (the layout) or the strikes run out (None, also when a copy
    fits the box at no rotation tried); also returns the number of copy moves made."""
    least, overlap, moves = least_overlap(inst, cache, rotations, layout, box, rng, should_stop)
    return (least if overlap <= 0 else None), moves


def least_overlap(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
                  box: np.ndarray, rng: np.random.Generator, should_stop: Callable[[], bool],
                  rounds: int = SEPARATE_ROUNDS) -> tuple[Layout | None, float, int]:
    """`separate`'s search, which also hands back its failures: (the layout of least total
    overlap found inside `box`, that overlap (0: separated), copy moves made); the layout is
    None when a copy fits the box at no rotation tried. A strike ends after `rounds` rounds
    without progress."""
    layout = layout.copy()
    for c in range(len(inst.copies)):
        rot = current = float(layout.rotation[c])
        span = _translation_range(inst, c, rot, box)
        if span is None:   # it spans the box: turn it onto one of its own axes, or draw
            k = inst.copies[c]
            # drawn lazily: a draw may remember a new angle, whose NFPs the search then computes
            turns = chain(rng.permutation(rotations.aligned[k]),
                          (rotations.draw(k, current, rng) for _ in range(FIT_TRIES)))
            for rot in map(float, turns):
                span = _translation_range(inst, c, rot, box)
                if span is not None:
                    break
        if span is None:
            return None, np.inf, 0
        layout.rotation[c] = rot
        layout.translation[c] = np.clip(layout.translation[c], span[:2], span[2:])
    ov = Overlaps(inst, cache, layout)
    best_total, best, best_depth = ov.total(), ov.layout.copy(), ov.depth.copy()
    moves = 0
    for _ in range(SEPARATE_STRIKES):
        stale = 0
        while stale < rounds:
            if best_total <= 0:
                return best, 0.0, moves
            if should_stop():
                return best, best_total, moves
            for c in rng.permutation(ov.colliding()):
                if not (ov.depth[c] > 0).any():   # freed by an earlier move of this round
                    continue
                rot = float(ov.layout.rotation[c])
                found = _best_pose(ov, c, rot, box, rng)
                if rng.random() < ROTATE_SHARE:
                    other = rotations.draw(inst.copies[c], rot, rng)
                    alt = _best_pose(ov, c, other, box, rng) if other != rot else None
                    if alt is not None and (found is None or alt[0] < found[0]):
                        found, rot = alt, other
                moves += 1
                if found is not None:
                    ov.place(c, rot, found[1], found[2])
            ov.reweigh()
            total = ov.total()
            if total < best_total * (1 - 1e-9):
                best_total, best, best_depth, stale = total, ov.layout.copy(), ov.depth.copy(), 0
            else:
                stale += 1
        # the next strike starts from the least overlap, weights kept
        ov.layout, ov.depth = best.copy(), best_depth.copy()
    return best, max(best_total, 0.0), moves


def shrinkable_axes(inst: Instance, box: np.ndarray) -> list[int]:
    """The axes along which a smaller box makes a cheaper panel: not the height in strip mode,
    not an axis the panel's minimum size pads anyway."""
    w, h = box[2:] - box[:2]
    panel, m = inst.panel, inst.margin
    axes = [0] if w + 2 * m > panel.min_width else []
    if panel.height is None and h + 2 * m > panel.min_height:
        axes.append(1)
    return axes


def swap_large(inst: Instance, layout: Layout, boxes: np.ndarray, rng: np.random.Generator) -> None:
    """Swap the poses of two large copies of different items, centre for centre (sparrow's
    disruption): a new structure for the separator to resolve. `boxes` (copy_boxes) follow."""
    area = np.array([inst.items[k].area for k in inst.copies])
    order = np.argsort(-area)
    cut = np.searchsorted(np.cumsum(area[order]), LARGE_SHARE * area.sum())
    large = order[:cut + 1]
    a = int(rng.choice(large))
    others = [c for c in large if inst.copies[c] != inst.copies[a]] or \
             [c for c in range(len(inst.copies)) if inst.copies[c] != inst.copies[a]]
    if not others:
        return
    b = int(rng.choice(others))
    # each keeps its rotation: always allowed, and its NFPs stay cached
    centre = (boxes[:, :2] + boxes[:, 2:]) / 2
    shift = centre[b] - centre[a]
    layout.translation[a] += shift
    layout.translation[b] -= shift
    boxes[a] += np.tile(shift, 2)
    boxes[b] -= np.tile(shift, 2)


def compress(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
             cost: float, ratio: float, rng: np.random.Generator,
             should_stop: Callable[[], bool], swap: float = 0.0) -> tuple[tuple[Layout, float] | None, int]:
    """Take a slice of `ratio` x the box's extent out of one shrinkable axis at a random
    position, shift the copies whose centre lies beyond it in (with probability `swap`, swap two
    large copies first), and separate. Returns ((layout, panel cost) or None when it failed or
    is not cheaper, copy moves made: 0 when there is no pair to separate or no axis can shrink)."""
    n = len(inst.copies)
    if n < 2:
        return None, 0
    boxes = copy_boxes(inst, layout)
    box = np.concatenate([boxes[:, :2].min(axis=0), boxes[:, 2:].max(axis=0)])
    axes = shrinkable_axes(inst, box)
    if not axes:
        return None, 0
    axis = axes[int(rng.integers(len(axes)))]
    extent = box[2 + axis] - box[axis]
    cut = box[axis] + rng.random() * extent
    delta = ratio * extent
    shrunk = box.copy()
    shrunk[2 + axis] -= delta
    out = layout.copy()
    if swap > 0 and rng.random() < swap:
        swap_large(inst, out, boxes, rng)
    out.translation[(boxes[:, axis] + boxes[:, 2 + axis]) / 2 > cut, axis] -= delta
    separated, moves = separate(inst, cache, rotations, out, shrunk, rng, should_stop)
    if separated is None or layout_problems(inst, separated):
        return None, moves
    new_cost = layout_cost(inst, separated)
    return ((separated, new_cost) if new_cost < cost * (1 - 1e-12) else None), moves
