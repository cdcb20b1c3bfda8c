"""Compression through overlap: shrink the box, then separate the copies (DESIGN §6, after
sparrow's exploration phase and its separator, `JeroenGar/sparrow` src/optimizer/).

Relocate and ruin moves never leave the feasible set, so a layout whose box can shrink only when
many copies move together is a dead end for them. `compress` takes a slice of width `ratio` x
the box out of one axis at a random position (the copies beyond it shift in), which leaves
overlaps, and `separate` resolves them: every colliding copy in turn moves to the pose of least
weighted loss inside the shrunk box, and the weights of pairs that keep colliding grow (guided
local search, as in sparrow). The overlap of a pair is its penetration depth, the distance from
the moving copy's reference point to the boundary of the pair's no-fit polygon when it lies
inside: the shortest translation that separates them, exact, and free with the NFP cache; its
loss is that depth shaped as sparrow shapes its overlap proxy (LOSS_EPS). The pose search runs
in numba kernels (`_search_pose`) on NFPs packed once per moving item and rotation, each pose
reading only the NFPs whose boxes hold it (`_grid`), so its cost follows the copy's neighbourhood.
Its samples spread over the copy's rotation and a few of the item's cached angles
(`SearchConfig.pose_rotations`), as sparrow draws each sample's angle from the allowed ones: a
new angle there would cost its NFPs, a cached one nothing but its share of the samples.
Losses and weights are held only for the pairs that have them (`PairTable`), and the first
losses are read only for pairs whose boxes meet (`box_pairs`): the set-up follows the overlaps,
not n^2 (12,800 copies took 30 s and 2.6 GB with dense matrices).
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
from hybridnest.layout import Layout, bounding_box, copy_boxes, layout_cost, rotated_box
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import _point_segment_d2, box_pairs, layout_problems

from .config import POSE_ROTATIONS_MAX
from .pair_table import PairTable
from .proposals import RotationProposal

# sparrow's table of parameters (explore phase): K_x strikes of N_x rounds without progress,
# GLS weights grown by M_u on colliding pairs and decayed by M_d (never below 1) on the others
SEPARATE_STRIKES = 3
SEPARATE_ROUNDS = 10
WEIGHT_GROWTH = (1.2, 2.0)   # sparrow's Algorithm 8: from 1.2 up to 2 with the pair's share of the worst loss
WEIGHT_DECAY = 0.95
# sparrow's Algorithm 4 shapes a pair's loss: sqrt(overlap^2 + eps^2) x sqrt(sqrt(hull_a) sqrt(hull_b)),
# eps LOSS_EPS x the larger diameter. A shallow overlap then costs about as much as any other (it is
# no easier to resolve), and overlaps of large copies cost more than those of small ones, so small
# copies give way. Without it strips of boards with integer sides stalled where two 6-wide boards
# met in a 12-wide row (jakobs1 at 81.7 %; with it 88.2 % in 60 s)
LOSS_EPS = 0.01
PROGRESS = 0.98         # sparrow: only an overlap below 98 % of the best so far counts as progress
BOX_SAMPLES = 50        # sparrow's Algorithm 6: poses drawn uniformly in the box per copy move ...
FOCUS_SAMPLES = 25      # ... and with the reference point anywhere in the copy's own box around it
DESCENTS = 3            # the best distinct samples refined by coordinate descent, then the best once more
DISTINCT = 0.05         # samples closer than this x the copy's smaller box side are one sample
# coordinate descent steps x the copy's smaller box side, (first, last): the refinement of the
# DESCENTS samples, then the final one of their best (sparrow's consts.rs); a step grows x1.1
# after a success and halves after a failure
REFINE_STEPS = ((0.25, 0.02), (0.01, 0.001))
STEP_SUCCESS, STEP_FAIL = 1.1, 0.5
DESCENT_ROUNDS = 40     # a cap: with the steps above a descent ends after about 5-20 rounds
# the 8 neighbours tried each round (sparrow tries the 2 of one random axis a round)
DESCENT_DIRECTIONS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [-1, -1], [-1, 1], [1, -1]])
ROTATE_SHARE = 0.25     # copy moves that also try one other rotation, ...
FEW_ROTATIONS = 4       # ... or every one, where an item has at most this many (ESICUP's 0/180 or quarter turns)
FIT_TRIES = 8           # rotations drawn for a copy that fits the shrunk box on none of its axes
LARGE_SHARE = 0.75      # large copies: the biggest ones holding this share of the area


@numba.njit(cache=True, inline="always")
def _depth(px, py, edges, lo, hi, box):
    """Penetration depth of (px, py) into the polygon of edges[lo:hi] (x0, y0, x1, y1; even-odd
    rings) whose box is `box` ([x0, y0, x1, y1], both in the polygon's frame): the distance to
    its boundary inside, 0 outside."""
    if px <= box[0] or px >= box[2] or py <= box[1] or py >= box[3]:
        return 0.0
    inside = False
    for e in range(lo, hi):   # parity first: most poses a search tries lie outside, and skip the distances
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        if (ay > py) != (by > py) and ax + (py - ay) * (bx - ax) / (by - ay) > px:
            inside = not inside
    if not inside:
        return 0.0
    best = np.inf
    for e in range(lo, hi):
        best = min(best, _point_segment_d2(px, py, edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]))
    return np.sqrt(best)


@numba.njit(cache=True)
def _depths(points, edges, first, group, shift, boxes):
    """(m, K) penetration depths of `points` into K no-fit polygons. Polygon k is the one of its
    group, group[k], translated by shift[k]: the edges of group g are edges[first[g]:first[g + 1]]
    and its box (untranslated) is boxes[g]."""
    m, K = points.shape[0], group.shape[0]
    out = np.zeros((m, K))
    for p in range(m):
        for k in range(K):
            g = group[k]
            out[p, k] = _depth(points[p, 0] - shift[k, 0], points[p, 1] - shift[k, 1], edges,
                               first[g], first[g + 1], boxes[g])
    return out


@numba.njit(cache=True)
def _grid(lo, hi, group, shift, boxes, skip):
    """A uniform grid over the translations [lo, hi] listing, per cell, the polygons whose box
    reaches into it, in increasing order (so a sum over a cell's list adds the same nonzero terms
    in the same order as one over every polygon), polygon `skip` left out (-1: none): (origin and
    cell side [x0, y0, side], columns, rows, CSR start per cell, polygon indices). About one cell
    per polygon, so a pose reads the few polygons near it, not all of them: the pose search's
    cost follows the neighbourhood."""
    K = group.shape[0]
    w, h = hi[0] - lo[0], hi[1] - lo[1]
    side = max(np.sqrt(w * h / max(K, 1)), max(w, h) / max(K, 1), 1e-12)
    nx, ny = int(w / side) + 1, int(h / side) + 1
    span = np.empty((K, 4), dtype=np.int64)
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    for k in range(K):
        g = group[k]
        x0, y0 = boxes[g, 0] + shift[k, 0], boxes[g, 1] + shift[k, 1]
        x1, y1 = boxes[g, 2] + shift[k, 0], boxes[g, 3] + shift[k, 1]
        if k == skip or x1 < lo[0] or x0 > hi[0] or y1 < lo[1] or y0 > hi[1]:
            span[k, 0] = -1
            continue
        span[k, 0] = min(max(int((x0 - lo[0]) / side), 0), nx - 1)
        span[k, 1] = min(max(int((x1 - lo[0]) / side), 0), nx - 1)
        span[k, 2] = min(max(int((y0 - lo[1]) / side), 0), ny - 1)
        span[k, 3] = min(max(int((y1 - lo[1]) / side), 0), ny - 1)
        for iy in range(span[k, 2], span[k, 3] + 1):
            for ix in range(span[k, 0], span[k, 1] + 1):
                count[iy * nx + ix + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    members = np.empty(start[-1], dtype=np.int64)
    for k in range(K):
        if span[k, 0] < 0:
            continue
        for iy in range(span[k, 2], span[k, 3] + 1):
            for ix in range(span[k, 0], span[k, 1] + 1):
                members[fill[iy * nx + ix]] = k
                fill[iy * nx + ix] += 1
    return np.array([lo[0], lo[1], side]), nx, ny, start, members


@numba.njit(cache=True)
def _pair_loss(d, eps):
    """A pair's loss at penetration depth d > 0 before its scale and weight: sqrt(d^2 + eps^2)
    (LOSS_EPS; sparrow's shaped penetration, never 0 for an overlap however shallow)."""
    return np.sqrt(d * d + eps * eps)


@numba.njit(cache=True)
def _shaped(depths, scale, eps):
    """(m, K) pair losses from (m, K) depths (0: apart) and the K pairs' scale and eps."""
    out = np.zeros(depths.shape)
    for i in range(depths.shape[0]):
        for k in range(depths.shape[1]):
            if depths[i, k] > 0:
                out[i, k] = _pair_loss(depths[i, k], eps[k]) * scale[k]
    return out


@numba.njit(cache=True)
def _energy(px, py, grid, edges, first, group, shift, boxes, weight, eps, touching, bound):
    """Weighted loss of the moving copy at (px, py) inside the grid's range: the sum of weight[k]
    x _pair_loss(depth, eps[k]) over the polygons k it lies deeper than `touching` in (the scale
    of LOSS_EPS folded into the weights); stops early once it reaches `bound` (then some value
    at least `bound`)."""
    origin, nx, ny, start, members = grid
    ix = min(max(int((px - origin[0]) / origin[2]), 0), nx - 1)
    iy = min(max(int((py - origin[1]) / origin[2]), 0), ny - 1)
    cell = iy * nx + ix
    total = 0.0
    for m in range(start[cell], start[cell + 1]):
        k = members[m]
        g = group[k]
        d = _depth(px - shift[k, 0], py - shift[k, 1], edges, first[g], first[g + 1], boxes[g])
        if d > touching:
            total += weight[k] * _pair_loss(d, eps[k])
            if total >= bound:
                return total
    return total


@numba.njit(cache=True)
def _descend(x, y, e, step, limit, lo, hi, grid, edges, first, group, shift, boxes, weight, eps, touching):
    """Coordinate descent from (x, y) of weighted overlap e (sparrow's refine_coord_desc): each
    round tries the 8 neighbours at the current step and moves to the best one if it is better
    (the step grows by STEP_SUCCESS), else the step shrinks by STEP_FAIL; it ends at zero overlap,
    a step below `limit` or after DESCENT_ROUNDS rounds."""
    for _ in range(DESCENT_ROUNDS):
        if e <= 0.0 or step < limit:
            break
        bx, by, be = x, y, e
        for j in range(DESCENT_DIRECTIONS.shape[0]):
            cx = min(max(x + DESCENT_DIRECTIONS[j, 0] * step, lo[0]), hi[0])
            cy = min(max(y + DESCENT_DIRECTIONS[j, 1] * step, lo[1]), hi[1])
            ce = _energy(cx, cy, grid, edges, first, group, shift, boxes, weight, eps, touching, be)
            if ce < be:
                bx, by, be = cx, cy, ce
        if be < e:
            x, y, e = bx, by, be
            step *= STEP_SUCCESS
        else:
            step *= STEP_FAIL
    return x, y, e


@numba.njit(cache=True)
def _pair_shape(root_hull, eps_of, c, cols):
    """(scale, eps) of copy c's pairs with the copies `cols` (LOSS_EPS): a pair's loss is
    _pair_loss(depth, eps) x scale; root_hull and eps_of per copy (`Overlaps`)."""
    return np.sqrt(root_hull[c] * root_hull[cols]), np.maximum(eps_of[c], eps_of[cols])


@numba.njit(cache=True)
def _samples(draws, here, extent, lo, hi):
    """The poses a pose search starts from, over R rotations: `here[0]` at rotation 0 (the copy's
    own pose), then draw i at rotation i % R, the first BOX_SAMPLES uniform in the rotation's
    translations [lo[r], hi[r]] and the rest with the reference point anywhere in the copy's own
    box (`extent[r]`) around `here[r]`, from uniform `draws` in [0, 1)^2. Returns (translations,
    rotation indices)."""
    R = lo.shape[0]
    out = np.empty((draws.shape[0] + 1, 2))
    turn = np.zeros(draws.shape[0] + 1, dtype=np.int64)
    out[0] = here[0]
    for i in range(draws.shape[0]):
        r = i % R
        turn[i + 1] = r
        for a in range(2):
            if i < BOX_SAMPLES:
                out[i + 1, a] = lo[r, a] + draws[i, a] * (hi[r, a] - lo[r, a])
            else:
                out[i + 1, a] = min(max(here[r, a] + (draws[i, a] - 0.5) * extent[r, a], lo[r, a]), hi[r, a])
    return out, turn


@numba.njit(cache=True)
def _search_pose(samples, turn, lo, hi, side, edges, first, boxes, group, shift, weight, root_hull, eps_of, c,
                 touching):
    """sparrow's Algorithm 6 for copy c over R rotations, against every other copy k (its NFP
    group[k] translated by shift[k], its pair's GLS weight weight[k]; the loss shaped by
    root_hull and eps_of as `_pair_shape` says): evaluate `samples` (translations, sample i at
    rotation turn[i], inside [lo[r], hi[r]]; rotation r's NFPs are edges[r], first[r], boxes[r],
    tuples of POSE_ROTATIONS_MAX packs, the first R read), refine the best DESCENTS of them no
    two of one rotation closer than DISTINCT x `side` by coordinate descent at their rotation,
    and their best once more with finer steps. Returns (weighted overlap, rotation index, x, y, the pair losses there, 0
    against c itself)."""
    K, R = group.shape[0], lo.shape[0]
    scale, eps = _pair_shape(root_hull, eps_of, c, np.arange(K))
    weight = weight * scale
    grids = [_grid(lo[r], hi[r], group, shift, boxes[r], c) for r in range(R)]
    m = samples.shape[0]
    e = np.empty(m)
    for i in range(m):
        r = turn[i]
        e[i] = _energy(samples[i, 0], samples[i, 1], grids[r], edges[r], first[r], group, shift, boxes[r], weight,
                       eps, touching, np.inf)
    order = np.argsort(e, kind="mergesort")
    chosen = np.empty(DESCENTS, dtype=np.int64)
    n = 0
    apart = (DISTINCT * side) ** 2
    for i in order:
        ok = True
        for j in range(n):
            dx, dy = samples[i, 0] - samples[chosen[j], 0], samples[i, 1] - samples[chosen[j], 1]
            if turn[i] == turn[chosen[j]] and dx * dx + dy * dy < apart:
                ok = False
                break
        if ok:
            chosen[n] = i
            n += 1
            if n == DESCENTS:
                break
    (first_step, last_step), (fine_first, fine_last) = REFINE_STEPS
    bx, by, be, br = samples[order[0], 0], samples[order[0], 1], e[order[0]], turn[order[0]]
    for j in range(n):
        i = chosen[j]
        r = turn[i]
        x, y, ej = _descend(samples[i, 0], samples[i, 1], e[i], first_step * side, last_step * side, lo[r], hi[r],
                            grids[r], edges[r], first[r], group, shift, boxes[r], weight, eps, touching)
        if ej < be:
            bx, by, be, br = x, y, ej, r
    x, y, e_best = _descend(bx, by, be, fine_first * side, fine_last * side, lo[br], hi[br], grids[br], edges[br],
                            first[br], group, shift, boxes[br], weight, eps, touching)
    losses = np.zeros(K)
    for k in range(K):
        if k != c:
            g = group[k]
            d = _depth(x - shift[k, 0], y - shift[k, 1], edges[br], first[br][g], first[br][g + 1], boxes[br][g])
            if d > touching:
                losses[k] = _pair_loss(d, eps[k]) * scale[k]
    return e_best, br, x, y, losses


class _Stopped(Exception):
    """The search was told to stop while it read a layout's overlaps."""


class Overlaps:
    """Pair losses of a (possibly overlapping) layout (penetration depths shaped as LOSS_EPS
    says) and their GLS weights, both held for the pairs that have them only (`PairTable`), and
    the weighted loss of candidate poses of one copy against all others.

    The no-fit polygons a pose search reads are packed once per (item, rotation) of the moving
    copy, against every (item, rotation) the layout has held (`keys`); a copy's group in that
    pack is the key of its own item and rotation (`copy_key`), so a search only gathers the
    others' keys and translations."""

    def __init__(self, inst: Instance, cache: NFPCache, layout: Layout,
                 should_stop: Callable[[], bool] = lambda: False):
        self.inst, self.cache = inst, cache
        # depths within the collision margin leave the true outlines apart: touching, not overlap
        self.touching = COLLISION_MARGIN * inst.length_scale
        # in a canonical order, so the separations of one trajectory share their packs (NFPCache.packed)
        held = sorted(set(zip(map(int, inst.copies), map(float, layout.rotation))))
        self.keys: dict[tuple[int, float], int] = {k: i for i, k in enumerate(held)}
        self.packs: dict[tuple[int, float], tuple] = {}
        self.restore(layout, None)
        n = len(inst.copies)
        self.weight = PairTable(n, 1.0)
        # a pair's loss is _pair_loss(depth, eps) x scale (LOSS_EPS, `shape`): per copy its sqrt(hull) and eps
        self.root_hull = np.sqrt(inst.item_hull_areas)[inst.copies_array]
        self.eps_of = LOSS_EPS * inst.item_diameters[inst.copies_array]
        # only pairs whose boxes meet (grown by both collision pads) can overlap; each pair once
        # (losses are symmetric: NFP(B, A) = -NFP(A, B))
        pairs = box_pairs(copy_boxes(inst, layout), 2 * float(cache.pad.max()))
        starts = np.flatnonzero(np.diff(pairs[:, 0], prepend=-1))
        for c, cols in zip(pairs[starts, 0].tolist(), np.split(pairs[:, 1], starts[1:])):
            if should_stop():
                raise _Stopped
            rot, here = float(layout.rotation[c]), layout.translation[c]
            for d, v in zip(cols.tolist(), self.losses(self.target(c, rot, cols), here[None], c)[0].tolist()):
                if v > 0:
                    self.loss[c, d] = v

    def restore(self, layout: Layout, loss: PairTable | None) -> None:
        """Take `layout` (and its pair losses; None: none yet, to be filled)."""
        self.layout = layout
        self.loss = PairTable(len(self.inst.copies)) if loss is None else loss
        self.copy_key = np.array([self._key(int(k), float(r)) for k, r in zip(self.inst.copies, layout.rotation)],
                                 dtype=np.int64)

    def _key(self, item: int, rot: float) -> int:
        return self.keys.setdefault((item, rot), len(self.keys))

    def _pack(self, item: int, rot: float) -> tuple:
        """(edges, first, boxes) of the NFPs of every key against `item` moving at `rot`."""
        hit = self.packs.get((item, rot))
        if hit is None or len(hit[2]) < len(self.keys):
            hit = self.cache.packed(tuple(self.keys), item, rot)   # keys in index order
            self.packs[(item, rot)] = hit
        return hit

    def target(self, c: int, rot: float, cols: np.ndarray | None = None) -> tuple | None:
        """The no-fit polygons of copy c at rotation `rot` against the copies `cols` (default:
        every other), packed for the kernels: (edges, first, group, shift, boxes, cols)."""
        if cols is None:
            cols = np.delete(np.arange(len(self.inst.copies)), c)
        if not len(cols):
            return None
        edges, first, boxes = self._pack(int(self.inst.copies[c]), rot)
        return edges, first, self.copy_key[cols], self.layout.translation[cols], boxes, cols

    def depths(self, target: tuple | None, points: np.ndarray) -> np.ndarray:
        """(m, len(cols)) penetration depths of the target's copy at `points` into the target's
        copies `cols` (0 within touching)."""
        if target is None:
            return np.zeros((len(points), 0))
        out = _depths(np.ascontiguousarray(points, dtype=float), *target[:-1])
        return np.where(out > self.touching, out, 0.0)

    def shape(self, c: int, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(scale, eps) of copy c's pairs with `cols` (`_pair_shape`)."""
        return _pair_shape(self.root_hull, self.eps_of, c, np.asarray(cols, dtype=np.int64))

    def losses(self, target: tuple | None, points: np.ndarray, c: int,
               shape: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """(m, len(cols)) pair losses (LOSS_EPS) of copy c, the target's, at `points` (`shape`:
        its pairs' `shape`, where the caller has it)."""
        d = self.depths(target, points)
        if target is None:
            return d
        scale, eps = shape or self.shape(c, target[-1])
        return _shaped(d, scale, eps)

    def total(self) -> float:
        return self.loss.total()

    def colliding(self) -> np.ndarray:
        return self.loss.held()

    def place(self, c: int, rot: float, t: np.ndarray, cols: np.ndarray, losses: np.ndarray) -> None:
        """Copy c to (rot, t), where its pair losses against `cols` are `losses` (0 against the rest)."""
        self.layout.rotation[c], self.layout.translation[c] = rot, t
        self.copy_key[c] = self._key(int(self.inst.copies[c]), rot)
        self.loss.set_row(c, cols, losses)

    def reweigh(self) -> None:
        """sparrow's Algorithm 8: colliding pairs' weights grow with their share of the worst
        loss, the others' decay towards 1."""
        worst = max((v for _, _, v in self.loss.pairs()), default=0.0)
        low, high = WEIGHT_GROWTH
        for a, b, w in list(self.weight.pairs()):
            if not self.loss[a, b]:
                self.weight[a, b] = max(1.0, w * WEIGHT_DECAY)
        for a, b, v in self.loss.pairs():
            self.weight[a, b] = self.weight[a, b] * (low + (high - low) * v / max(worst, 1e-300))


def _translation_range(inst: Instance, c: int, rot: float, box: np.ndarray) -> np.ndarray | None:
    """[tx0, ty0, tx1, ty1]: where copy c's reference point may go so it stays inside `box`."""
    own = rotated_box(inst, inst.copies[c], rot)
    lo = box[:2] - own[:2]
    hi = box[2:] - own[2:]
    if (hi < lo).any():
        return None
    return np.concatenate([lo, hi])


def _best_pose(ov: Overlaps, c: int, rots: list[float], box: np.ndarray, rng: np.random.Generator):
    """(weighted loss, rotation, translation, the copies, their pair losses: 0 against c) of the best pose of
    copy c at the rotations `rots` inside `box` (sparrow's Algorithm 6, `_search_pose`; its samples spread
    over the rotations, as sparrow's draw theirs from the allowed ones): uniform samples in the box and
    focused ones with the reference point anywhere in the copy's own box around where it is. The first
    rotation holds the copy's own pose; a rotation at which the copy spans the box is left out (None: all)."""
    spans = [(r, span) for r in rots if (span := _translation_range(ov.inst, c, r, box)) is not None]
    if not spans:
        return None
    item = int(ov.inst.copies[c])
    lo = np.array([span[:2] for _, span in spans])
    hi = np.array([span[2:] for _, span in spans])
    own = np.array([rotated_box(ov.inst, item, r) for r, _ in spans])
    extent = own[:, 2:] - own[:, :2]
    here = np.clip(ov.layout.translation[c], lo, hi)
    n = len(ov.inst.copies)
    if n < 2:
        return 0.0, spans[0][0], here[0], np.empty(0, dtype=np.int64), np.empty(0)
    packs = [ov._pack(item, r) for r, _ in spans]
    packs += packs[:1] * (POSE_ROTATIONS_MAX - len(packs))   # one tuple length: one compiled kernel for any R
    samples, turn = _samples(rng.random((BOX_SAMPLES + FOCUS_SAMPLES, 2)), here, extent, lo, hi)
    e, r, x, y, losses = _search_pose(samples, turn, lo, hi, float(extent[0].min()), *map(tuple, zip(*packs)),
                                      ov.copy_key, ov.layout.translation, ov.weight.row(c), ov.root_hull,
                                      ov.eps_of, c, ov.touching)
    return e, spans[r][0], np.array([x, y]), np.arange(n), losses


def separate(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
             box: np.ndarray, rng: np.random.Generator,
             should_stop: Callable[[], bool], max_moves: int | None = None) -> tuple[Layout | None, int]:
    """Push every copy inside `box` (turning one that spans it), then move colliding copies
    inside it until none collide (the layout) or the strikes or `max_moves` copy moves run out
    (None, also when a copy fits the box at no rotation tried); also returns the number of copy
    moves made."""
    least, overlap, moves = least_overlap(inst, cache, rotations, layout, box, rng, should_stop,
                                          max_moves=max_moves)
    return (least if overlap <= 0 else None), moves


def least_overlap(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
                  box: np.ndarray, rng: np.random.Generator, should_stop: Callable[[], bool],
                  rounds: int = SEPARATE_ROUNDS, max_moves: int | None = None,
                  on_round: Callable[[int, float, int], None] | None = None) -> tuple[Layout | None, float, int]:
    """`separate`'s search, which also hands back its failures: (the layout of least total
    overlap found inside `box`, that overlap (0: separated), copy moves made); the layout is
    None when a copy fits the box at no rotation tried, or `should_stop()` came before the
    overlaps were read. A strike ends after `rounds` rounds without progress; the search ends
    after the round that makes `max_moves` copy moves (None: only when the strikes run out).
    `on_round(copy moves, total overlap, colliding copies)` is told the start and each round's end."""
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
    try:
        ov = Overlaps(inst, cache, layout, should_stop)
    except _Stopped:
        return None, np.inf, 0
    best_total, best, best_loss = ov.total(), ov.layout.copy(), ov.loss.copy()
    moves = strikes = 0
    if on_round is not None:
        on_round(0, best_total, len(ov.colliding()))
    # sparrow's Algorithm 9: a strike is `rounds` rounds without progress (an overlap below
    # PROGRESS x the best); a strike that made progress over its start does not count
    while strikes < SEPARATE_STRIKES:
        stale, strike_start = 0, best_total
        while stale < rounds:
            if best_total <= 0:
                return best, 0.0, moves
            if should_stop() or max_moves is not None and moves >= max_moves:
                return best, best_total, moves
            for c in rng.permutation(ov.colliding()):
                if not ov.loss.rows[c]:   # freed by an earlier move of this round
                    continue
                if should_stop():   # a round of thousands of colliding copies takes seconds
                    return best, best_total, moves
                rot, k = float(ov.layout.rotation[c]), int(inst.copies[c])
                spread = _spread_rotations(rotations, k, rot, rng)
                found = _best_pose(ov, c, [rot, *spread], box, rng)
                rotations.record_spread(k, spread, None if found is None else found[1])
                for other in _other_rotations(rotations, k, rot, rng):
                    alt = _best_pose(ov, c, [other], box, rng)
                    if alt is not None and (found is None or alt[0] < found[0]):
                        found = alt
                moves += 1
                if found is not None:
                    ov.place(c, *found[1:])
            total = ov.total()
            if on_round is not None:
                on_round(moves, total, len(ov.colliding()))
            ov.reweigh()
            if total < best_total * (1 - 1e-9):
                if total < PROGRESS * best_total:
                    stale = 0
                best_total, best, best_loss = total, ov.layout.copy(), ov.loss.copy()
            else:
                stale += 1
        strikes = strikes + 1 if best_total >= PROGRESS * strike_start else 0
        # the next strike starts from the least overlap, weights kept
        ov.restore(best.copy(), best_loss.copy())
    return best, max(best_total, 0.0), moves


def _spread_rotations(rotations: RotationProposal, k: int, rot: float, rng: np.random.Generator) -> list[float]:
    """The cached angles of item k (its used ones, whose NFPs the search has) besides `rot` that a
    copy move's pose search spreads its samples over: `pose_rotations` - 1 of them, drawn as
    `pose_spread` says (RotationProposal.pick_cached); none where the item has at most
    FEW_ROTATIONS angles (a move searches each of them in full)."""
    if len(rotations.allowed[k]) <= FEW_ROTATIONS:
        return []
    others = [a for a in rotations.used[k] if a != rot]
    want = min(rotations.cfg.pose_rotations - 1, len(others))
    return rotations.pick_cached(k, others, want, rng) if want > 0 else []


def _other_rotations(rotations: RotationProposal, k: int, rot: float, rng: np.random.Generator) -> list[float]:
    """The rotations a move of a copy of item k tries besides its current one: every allowed one
    where there are at most FEW_ROTATIONS (sparrow samples every orientation), else, ROTATE_SHARE
    of the time (a new angle costs its NFPs), `separator_rotations` drawn ones."""
    allowed = rotations.allowed[k]
    if len(allowed) <= FEW_ROTATIONS:
        return [float(a) for a in allowed if float(a) != rot]
    if rng.random() >= ROTATE_SHARE:
        return []
    drawn = (rotations.draw(k, rot, rng) for _ in range(rotations.cfg.separator_rotations))
    return list(dict.fromkeys(a for a in drawn if a != rot))


def shrinkable_axes(inst: Instance, box: np.ndarray) -> list[int]:
    """The axes along which a smaller box makes a cheaper panel: not the height in strip mode,
    not an axis the panel's minimum size pads anyway."""
    w, h = box[2:] - box[:2]
    panel, m = inst.panel, inst.margin
    axes = [0] if w + 2 * m > panel.min_width else []
    if panel.height is None and h + 2 * m > panel.min_height:
        axes.append(1)
    return axes


def draw_slice(inst: Instance, layout: Layout, rng: np.random.Generator) -> tuple[int, float] | None:
    """Where `compress` takes its slice when not told: a random shrinkable axis and a uniform
    position along it (as a share of the box's extent); None when no axis can shrink."""
    axes = shrinkable_axes(inst, bounding_box(inst, layout))
    return _draw_slice(axes, rng) if axes else None


def _draw_slice(axes: list[int], rng: np.random.Generator) -> tuple[int, float]:
    return axes[int(rng.integers(len(axes)))], float(rng.random())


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
             should_stop: Callable[[], bool], swap: float = 0.0,
             slice_at: tuple[int, float] | None = None,
             max_moves: int | None = None) -> tuple[tuple[Layout, float] | None, int]:
    """Take a slice of `ratio` x the box's extent out of one shrinkable axis at a random
    position (`slice_at`: that axis and the position as a share of the box's extent instead),
    shift the copies whose centre lies beyond it in (with probability `swap`, swap two large
    copies first), and separate, giving up after `max_moves` copy moves. Returns ((layout,
    panel cost) or None when it failed or is not cheaper, copy moves made: 0 when there is no
    pair to separate or no axis can shrink)."""
    n = len(inst.copies)
    if n < 2:
        return None, 0
    boxes = copy_boxes(inst, layout)
    box = np.concatenate([boxes[:, :2].min(axis=0), boxes[:, 2:].max(axis=0)])
    axes = shrinkable_axes(inst, box)
    if not axes:
        return None, 0
    if slice_at is None:
        axis, at = _draw_slice(axes, rng)
    elif slice_at[0] in axes:
        axis, at = slice_at
    else:
        return None, 0
    extent = box[2 + axis] - box[axis]
    cut = box[axis] + at * extent
    delta = ratio * extent
    shrunk = box.copy()
    shrunk[2 + axis] -= delta
    out = layout.copy()
    if swap > 0 and rng.random() < swap:
        swap_large(inst, out, boxes, rng)
    out.translation[(boxes[:, axis] + boxes[:, 2 + axis]) / 2 > cut, axis] -= delta
    separated, moves = separate(inst, cache, rotations, out, shrunk, rng, should_stop, max_moves)
    if separated is None or layout_problems(inst, separated):
        return None, moves
    new_cost = layout_cost(inst, separated)
    return ((separated, new_cost) if new_cost < cost * (1 - 1e-12) else None), moves


def reshape(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout, aspect: float,
            slack: float, rng: np.random.Generator,
            should_stop: Callable[[], bool]) -> tuple[tuple[Layout, float] | None, int]:
    """The layout in a box of another shape: its width x sqrt(aspect), its height / sqrt(aspect),
    both grown by sqrt(1 + slack); the copies' centres spread and squeezed alike, then
    separated. A box shape the search drifted away from (a few parts settle in columns) is one
    that sparrow's strip heights visit; the episode's compressions then tighten it. Returns
    ((layout, panel cost) or None when it did not separate, copy moves made)."""
    boxes = copy_boxes(inst, layout)
    lo, hi = boxes[:, :2].min(axis=0), boxes[:, 2:].max(axis=0)
    stretch = np.array([np.sqrt(aspect), 1 / np.sqrt(aspect)]) * np.sqrt(1 + slack)   # the box's and the centres'
    centre = (boxes[:, :2] + boxes[:, 2:]) / 2
    out = layout.copy()
    out.translation += lo + (centre - lo) * stretch - centre
    separated, moves = separate(inst, cache, rotations, out, np.concatenate([lo, lo + (hi - lo) * stretch]), rng,
                                should_stop)
    if separated is None or layout_problems(inst, separated):
        return None, moves
    return (separated, layout_cost(inst, separated)), moves
