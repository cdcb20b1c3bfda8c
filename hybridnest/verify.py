"""Independent verification of a layout: exact segment tests on the TRUE outlines (not the
collision shapes the search used), containment, spacing, copies and reported numbers.

A pair of copies overlaps when two of their edges properly cross or a vertex of one lies
strictly inside the other's material (inside its outline, outside its holes). Touching is
allowed. With spacing s > 0 every pair must also keep a distance >= s - tolerance, where the
tolerance is VERIFY_TOLERANCE times the instance's length scale.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .constants import ROTATION_TOLERANCE, VERIFY_TOLERANCE
from .geometry import _segments_cross, angle_gaps, packed_rings, rotate
from .instance import Instance
from .layout import Layout, copy_boxes, placed_rings
from .panel import fits


@numba.njit(cache=True)
def _point_segment_d2(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    L = dx * dx + dy * dy
    t = 0.0 if L == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L))
    ex, ey = ax + t * dx - px, ay + t * dy - py
    return ex * ex + ey * ey


@numba.njit(cache=True)
def _rings_min_d2(a, b, stop_below):
    """Squared distance between two rings' boundaries, exact wherever it is below `stop_below`
    (else some value at least that); -1 when they properly cross. A sweep: b's edges sorted by
    their left ends, and each edge of a compared only with those whose x and y ranges come within
    sqrt(stop_below) of its own, since any other pair is farther apart than that and cannot cross
    (dense outlines: a few edges each instead of all of them)."""
    n, m = a.shape[0], b.shape[0]
    reach = math.sqrt(max(stop_below, 0.0))
    left = np.empty(m)
    longest = 0.0
    for j in range(m):
        x0, x1 = b[j, 0], b[(j + 1) % m, 0]
        left[j] = min(x0, x1)
        longest = max(longest, abs(x1 - x0))
    order = np.argsort(left)
    left = left[order]
    best = math.inf
    for i in range(n):
        ax, ay, bx, by = a[i, 0], a[i, 1], a[(i + 1) % n, 0], a[(i + 1) % n, 1]
        x_lo, x_hi = min(ax, bx) - reach, max(ax, bx) + reach
        y_lo, y_hi = min(ay, by) - reach, max(ay, by) + reach
        k = np.searchsorted(left, x_lo - longest)   # edges starting further left end before x_lo
        while k < m and left[k] <= x_hi:
            j = order[k]
            k += 1
            cx, cy, dx, dy = b[j, 0], b[j, 1], b[(j + 1) % m, 0], b[(j + 1) % m, 1]
            if max(cx, dx) < x_lo or min(cy, dy) > y_hi or max(cy, dy) < y_lo:
                continue
            if _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
                return -1.0
            d = min(_point_segment_d2(ax, ay, cx, cy, dx, dy), _point_segment_d2(bx, by, cx, cy, dx, dy),
                    _point_segment_d2(cx, cy, ax, ay, bx, by), _point_segment_d2(dx, dy, ax, ay, bx, by))
            if d < best:
                best = d
                if best < stop_below:
                    return best
    return best


@numba.njit(cache=True)
def _in_ring(px, py, pts, s, e, dx, dy, strict):
    """Even-odd test of (px, py) against the ring pts[s:e] translated by (dx, dy). With `strict`
    a point on the boundary counts as outside (touching is allowed); without it the distance
    test is skipped, ~3x faster, for points known to lie off every boundary (the NFP's pocket
    tests)."""
    inside = False
    j = e - 1
    for i in range(s, e):
        ay, by = pts[j, 1] + dy, pts[i, 1] + dy
        if strict and _point_segment_d2(px, py, pts[j, 0] + dx, ay, pts[i, 0] + dx, by) == 0.0:
            return False
        if (ay > py) != (by > py):
            ax, bx = pts[j, 0] + dx, pts[i, 0] + dx
            if ax + (py - ay) * (bx - ax) / (by - ay) > px:
                inside = not inside
        j = i
    return inside


@numba.njit(cache=True)
def _in_material(px, py, pts, starts, dx, dy, strict):
    """Is (px, py) inside the material of rings packed as pts[starts[r]:starts[r + 1]] (outline
    first, then holes), translated by (dx, dy)? `strict` as for `_in_ring`."""
    if not _in_ring(px, py, pts, starts[0], starts[1], dx, dy, strict):
        return False
    for r in range(1, starts.shape[0] - 1):
        if _in_ring(px, py, pts, starts[r], starts[r + 1], dx, dy, strict):
            return False
    return True


@numba.njit(cache=True)
def _any_in_packed_material(points, pts, starts):
    """Does any of `points` lie strictly inside the material of the packed rings (outline first,
    then holes)? The answer of `_in_material(..., strict=True)` for each point, but each point
    meets only the edges whose y-range holds it (binary search among the edges sorted by their
    lower end) and none at all outside the outline's box: on dense outlines a few edges instead
    of thousands. Edges keep `_in_ring`'s direction (previous vertex to vertex), so every test
    computes the same numbers."""
    total, rings = pts.shape[0], starts.shape[0] - 1
    lower = np.empty(total)
    prev = np.empty(total, np.int64)
    ring_of = np.empty(total, np.int64)
    tallest = 0.0
    for r in range(rings):
        for i in range(starts[r], starts[r + 1]):
            j = i - 1 if i > starts[r] else starts[r + 1] - 1
            prev[i], ring_of[i] = j, r
            lower[i] = min(pts[i, 1], pts[j, 1])
            tallest = max(tallest, abs(pts[i, 1] - pts[j, 1]))
    order = np.argsort(lower)
    lower = lower[order]
    outline = pts[starts[0]:starts[1]]
    x_lo, x_hi = outline[:, 0].min(), outline[:, 0].max()
    y_lo, y_hi = outline[:, 1].min(), outline[:, 1].max()
    odd = np.zeros(rings, np.bool_)
    on_boundary = np.zeros(rings, np.bool_)
    for p in range(points.shape[0]):
        px, py = points[p, 0], points[p, 1]
        if px < x_lo or px > x_hi or py < y_lo or py > y_hi:
            continue
        odd[:] = False
        on_boundary[:] = False
        k = np.searchsorted(lower, py - tallest)
        while k < total and lower[k] <= py:
            i = order[k]
            k += 1
            j, r = prev[i], ring_of[i]
            ax, ay, bx, by = pts[j, 0], pts[j, 1], pts[i, 0], pts[i, 1]
            if max(ay, by) < py or on_boundary[r]:
                continue
            if _point_segment_d2(px, py, ax, ay, bx, by) == 0.0:
                on_boundary[r] = True
            elif (ay > py) != (by > py) and ax + (py - ay) * (bx - ax) / (by - ay) > px:
                odd[r] = not odd[r]
        inside = odd[0] and not on_boundary[0]
        for r in range(1, rings):
            if odd[r] and not on_boundary[r]:
                inside = False
        if inside:
            return True
    return False


def _any_in_material(points: np.ndarray, rings: list[np.ndarray]) -> bool:
    """Does any point lie strictly inside the material of `rings` (outline, then holes)?"""
    return _any_in_packed_material(np.ascontiguousarray(points, dtype=np.float64), *packed_rings(rings))


@numba.njit(cache=True)
def _probes(ring, eps):
    """The vertices, and points just inside the ring at each edge midpoint: with no crossing
    edges, a pair overlaps exactly when one of these lies inside the other's material (even
    for identical outlines stacked on each other, whose vertices all sit on the boundary)."""
    n = ring.shape[0]
    out = np.empty((2 * n, 2))
    for i in range(n):
        dx, dy = ring[(i + 1) % n, 0] - ring[i, 0], ring[(i + 1) % n, 1] - ring[i, 1]
        length = max(math.hypot(dx, dy), 1e-300)
        out[i, 0], out[i, 1] = ring[i, 0], ring[i, 1]
        # ring is CCW: left is inside
        out[n + i, 0] = ring[i, 0] + dx / 2 - eps * dy / length
        out[n + i, 1] = ring[i, 1] + dy / 2 + eps * dx / length
    return out


def pair_problem(a: list[np.ndarray], b: list[np.ndarray], spacing: float, tol: float) -> str | None:
    """What is wrong between two placed copies (lists of rings), or None."""
    need = max(spacing - tol, 0.0) ** 2
    for ra in a:
        for rb in b:
            d2 = _rings_min_d2(ra, rb, need)
            if d2 < 0:
                return "outlines cross"
            if spacing > 0 and d2 < need:
                return f"closer than the spacing ({math.sqrt(d2):.6g} < {spacing:g})"
    if (_any_in_material(_probes(np.ascontiguousarray(b[0], dtype=np.float64), tol), a)
            or _any_in_material(_probes(np.ascontiguousarray(a[0], dtype=np.float64), tol), b)):
        return "one overlaps the inside of the other"
    return None


@numba.njit(cache=True)
def _sweep_pairs(boxes, reach, axis):
    """The pairs (i < j) of `boxes` that come within `reach` of each other, found by sorting
    them along `axis` and sweeping: each box meets only those that start before it ends."""
    n = boxes.shape[0]
    other = 1 - axis
    order = np.argsort(boxes[:, axis])
    out = np.empty((max(4 * n, 16), 2), dtype=np.int64)
    m = 0
    for a in range(n):
        i = order[a]
        end = boxes[i, 2 + axis] + reach
        for b in range(a + 1, n):
            j = order[b]
            if boxes[j, axis] > end:
                break
            if boxes[j, other] <= boxes[i, 2 + other] + reach and boxes[i, other] <= boxes[j, 2 + other] + reach:
                if m == out.shape[0]:
                    grown = np.empty((2 * m, 2), dtype=np.int64)
                    grown[:m] = out
                    out = grown
                out[m, 0], out[m, 1] = min(i, j), max(i, j)
                m += 1
    return out[:m]


def box_pairs(boxes: np.ndarray, reach: float) -> np.ndarray:
    """(P, 2) pairs i < j, in increasing order, of the boxes ([x0, y0, x1, y1] rows) that come
    within `reach` of each other: the only pairs of copies whose outlines can meet. A sweep
    along the layout's longer side, so its cost follows the number of neighbours, not n^2."""
    if len(boxes) < 2:
        return np.empty((0, 2), dtype=np.int64)
    extent = boxes[:, 2:].max(axis=0) - boxes[:, :2].min(axis=0)
    pairs = _sweep_pairs(np.ascontiguousarray(boxes, dtype=float), float(reach), int(extent[1] > extent[0]))
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _boxes_near(boxes: np.ndarray, box: np.ndarray, reach: float) -> np.ndarray:
    """Which of `boxes` ([x0, y0, x1, y1] rows) come within `reach` of `box`: the only copies
    whose outlines can overlap or breach the spacing, so the only pairs the exact test reads."""
    (x0, y0), (x1, y1) = box[:2] - reach, box[2:] + reach
    # column by column: 5-10x faster than .all(axis=1) over the two-column views (scripts/bench_verify.py)
    return (boxes[:, 0] <= x1) & (boxes[:, 1] <= y1) & (boxes[:, 2] >= x0) & (boxes[:, 3] >= y0)


def placement_problem(inst: Instance, layout: Layout, c: int, rot: float, t: np.ndarray,
                      present: np.ndarray | None = None) -> str | None:
    """What is wrong with copy c placed at (rot, t) against the other copies of `layout` that
    `present` flags (default: all), by the same test as `layout_problems`; None when it fits."""
    copies, items = inst.copies, inst.items
    tol = VERIFY_TOLERANCE * inst.length_scale
    moving = [rotate(r, rot) + t for r in items[copies[c]].rings]
    boxes = copy_boxes(inst, layout)   # from memoized turned boxes: only copies near c turn their rings
    near = _boxes_near(boxes, np.concatenate([moving[0].min(axis=0), moving[0].max(axis=0)]), inst.spacing)
    near[c] = False
    if present is not None:
        near &= present
    for j in np.flatnonzero(near):
        why = pair_problem(placed_rings(inst, layout, int(j)), moving, inst.spacing, tol)
        if why:
            return why
    return None


def layout_problems(inst: Instance, layout: Layout) -> list[str]:
    """Every rotation an item's list does not allow, overlap or spacing breach between copies,
    and a layout too large for the panel, as readable lines (empty: valid)."""
    tol = VERIFY_TOLERANCE * inst.length_scale
    boxes = copy_boxes(inst, layout)
    rings = [placed_rings(inst, layout, c) for c in range(len(boxes))]
    names = [f"{inst.items[k].id}#{n}" for k, n in _copy_numbers(inst)]
    out = [f"{names[c]}: rotation {float(layout.rotation[c]):.9g} is not among its allowed rotations"
           for c in _disallowed_rotations(inst, layout)]
    for i, j in box_pairs(boxes, inst.spacing).tolist():
        why = pair_problem(rings[i], rings[j], inst.spacing, tol)
        if why:
            out.append(f"{names[i]} and {names[j]}: {why}")
    if inst.panel.bounded:
        w = float(boxes[:, 2].max() - boxes[:, 0].min())
        h = float(boxes[:, 3].max() - boxes[:, 1].min())
        if not fits(inst.panel, inst.margin, w, h, inst.length_scale):
            room_w, room_h = inst.panel.room(inst.margin)
            out.append(f"the layout ({w:.9g} x {h:.9g}) exceeds the panel's room ({room_w:.9g} x {room_h:.9g})")
    return out


def _disallowed_rotations(inst: Instance, layout: Layout) -> list[int]:
    """The copies of items with a list of rotations (free ones may take any angle) whose rotation
    is none of them (mod 360, within ROTATION_TOLERANCE degrees)."""
    out = []
    for c, k in enumerate(inst.copies):
        rot = float(layout.rotation[c])
        if inst.items[k].rotations is not None and angle_gaps(inst.allowed_rotations(k), rot).min() > ROTATION_TOLERANCE:
            out.append(c)
    return out


def _copy_numbers(inst: Instance):
    seen: dict[int, int] = {}
    for k in inst.copies:
        seen[k] = seen.get(k, 0) + 1
        yield k, seen[k]
