"""Plain polygon geometry on numpy rings.

A ring is a float64 array of shape (n, 2) without the closing point. Outlines are kept
counter-clockwise and holes clockwise (the orientation the positive fill rule expects).
"""

from __future__ import annotations

import math
from itertools import accumulate

import numba
import numpy as np
import shapely
from manifold3d import CrossSection, JoinType

from .edge_grid import edges_near, long_edges, new_grid

LONG_EDGE_SHARE = 8   # past 1 / LONG_EDGE_SHARE of a ring's edges in the grid's long list, test all pairs

Ring = np.ndarray


def signed_area(ring: Ring) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def oriented(ring: Ring, ccw: bool) -> Ring:
    """The ring in the asked orientation (counter-clockwise when `ccw`)."""
    return ring if (signed_area(ring) > 0) == ccw else ring[::-1].copy()


def rotation_matrix(degrees: float) -> np.ndarray:
    t = math.radians(degrees)
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s], [s, c]])


def rotate(points: np.ndarray, degrees: float) -> np.ndarray:
    """Counter-clockwise rotation about the origin (the transform convention of DESIGN §2)."""
    if degrees == 0.0:
        return points
    return points @ rotation_matrix(degrees).T


def packed_rings(rings: list[Ring]) -> tuple[np.ndarray, np.ndarray]:
    """Rings as one contiguous array and their starts (ring r: pts[starts[r]:starts[r + 1]]),
    the form the numba kernels take."""
    pts = rings[0] if len(rings) == 1 else np.vstack(rings)
    return np.ascontiguousarray(pts, dtype=np.float64), offsets([len(r) for r in rings])


def offsets(lengths: list[int]) -> np.ndarray:
    """The starts of consecutive blocks of these lengths, and their end: [0, l0, l0 + l1, ...]
    (np.cumsum of a Python list costs more than the list on the moves' hot path)."""
    return np.fromiter(accumulate(lengths, initial=0), np.int64, len(lengths) + 1)


def successors(starts: np.ndarray) -> np.ndarray:
    """Each vertex's next one along its ring, for rings packed as `packed_rings` packs them
    (`starts` its starts): a ring's last vertex closes onto its first."""
    nxt = np.arange(1, starts[-1] + 1)
    nxt[starts[1:] - 1] = starts[:-1]
    return nxt


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull from the lowest-x (then lowest-y) vertex, collinear points dropped
    (GEOS's: a whole layout's hull takes every copy's vertices, 400,000 at 100,000 copies)."""
    hull = shapely.convex_hull(shapely.multipoints(points))   # repeated points change nothing
    if hull.geom_type != "Polygon":   # one point, or collinear: its two ends, in order
        return np.unique(np.array(hull.coords), axis=0)
    ring = oriented(np.array(hull.exterior.coords)[:-1], ccw=True)
    return np.roll(ring, -int(np.lexsort((ring[:, 1], ring[:, 0]))[0]), axis=0)


@numba.njit(inline="always")
def _beyond(p, q, dx, dy):
    """How much farther point p reaches than q along (dx, dy) (from their difference: exact
    where their coordinates are large and the reaches nearly tie)."""
    return dx * (p[0] - q[0]) + dy * (p[1] - q[1])


@numba.njit(inline="always")
def _advanced(hull, j, dx, dy):
    """Vertex j of a strictly convex polygon moved forward while the next one reaches farther
    along (dx, dy): rotating calipers' step (each extreme advances monotonically around)."""
    h = hull.shape[0]
    for _ in range(h):
        if _beyond(hull[(j + 1) % h], hull[j], dx, dy) <= 0:
            break
        j = (j + 1) % h
    return j


@numba.njit(cache=True)
def _calipers(hull):
    """The largest squared distance between two vertices of a strictly convex CCW polygon, by
    rotating calipers (Shamos): the vertex farthest across each edge."""
    h = hull.shape[0]
    best, j = 0.0, 1
    for i in range(h):
        a, b = hull[i], hull[(i + 1) % h]
        j = _advanced(hull, j, a[1] - b[1], b[0] - a[0])   # along the edge's inward normal
        c = hull[j]
        best = max(best, (c[0] - a[0]) ** 2 + (c[1] - a[1]) ** 2, (c[0] - b[0]) ** 2 + (c[1] - b[1]) ** 2)
    return best


def diameter(points: np.ndarray) -> float:
    """Longest distance between two vertices (in linear memory: a finely flattened round board
    has tens of thousands)."""
    hull = np.ascontiguousarray(convex_hull(points), dtype=np.float64)
    if len(hull) < 3:   # one point, or a segment's two ends
        return float(np.hypot(*(hull[-1] - hull[0])))
    return float(np.sqrt(_calipers(hull)))


@numba.njit(cache=True)
def _edge_boxes(hull):
    """For each edge of a strictly convex CCW polygon, the area of the smallest rectangle with a
    side along it, by rotating calipers (Toussaint): the vertices farthest ahead along it, behind
    it and across it, found by a scan for the first edge and advanced for each later one."""
    h = hull.shape[0]
    out = np.empty(h)
    for i in range(h):
        a, b = hull[i], hull[(i + 1) % h]
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        if i == 0:
            ahead, behind, across = 0, 0, 0
            for j in range(h):
                ahead = j if _beyond(hull[j], hull[ahead], ux, uy) > 0 else ahead
                behind = j if _beyond(hull[j], hull[behind], -ux, -uy) > 0 else behind
                across = j if _beyond(hull[j], hull[across], -uy, ux) > 0 else across
        ahead = _advanced(hull, ahead, ux, uy)
        behind = _advanced(hull, behind, -ux, -uy)
        across = _advanced(hull, across, -uy, ux)
        out[i] = _beyond(hull[ahead], hull[behind], ux, uy) * _beyond(hull[across], a, -uy, ux)
    return out


def min_area_rect_angle(points: np.ndarray) -> float:
    """The rotation (degrees, CCW) after which the points' axis-aligned box is smallest.

    Rotating calipers: the minimum-area enclosing rectangle has a side on a hull edge. Edges
    of one direction modulo a quarter turn share their rectangle; the first such direction, in
    increasing order, of the least area (to 1e-12 of it) is taken.
    """
    hull = np.ascontiguousarray(convex_hull(points), dtype=np.float64)
    if len(hull) < 3:
        return 0.0
    edges = np.roll(hull, -1, axis=0) - hull
    keys = np.round(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), math.pi / 2), 12)
    directions, edge_direction = np.unique(keys, return_inverse=True)
    areas = np.full(len(directions), math.inf)
    np.minimum.at(areas, edge_direction, _edge_boxes(hull))
    best, best_angle = math.inf, 0.0
    for a, area in zip(directions, areas):
        if area < best * (1 - 1e-12):
            best, best_angle = area, -math.degrees(a)
    return best_angle


def hull_edge_angles(points: np.ndarray, count: int) -> list[float]:
    """The rotations (degrees, CCW, in [0, 360)) that lay one of the `count` longest edges of the
    points' convex hull along an axis, in quarter turns, longest edge first. A copy on the side
    of a bounding box packs flush there: of these angles for the 3 longest edges, 22.5 % are
    within half a degree of the angle the search's best layout gives the item, against 1.7 %
    of all angles (hybridnest/policy/checkpoints/README.md, "the angle prior")."""
    hull = convex_hull(points)
    if len(hull) < 3:
        return [0.0, 90.0, 180.0, 270.0]
    edges = np.roll(hull, -1, axis=0) - hull
    out: list[float] = []
    for i in np.argsort(-np.hypot(edges[:, 0], edges[:, 1]), kind="stable")[:count]:
        flat = -math.degrees(math.atan2(edges[i, 1], edges[i, 0]))
        out += [float((flat + 90.0 * q) % 360.0) for q in range(4)]
    return out


def angle_gaps(angles, target: float) -> np.ndarray:
    """The angular distances (degrees, 0 to 180) between each of `angles` and `target`."""
    return np.abs((np.asarray(angles, dtype=np.float64) - target + 180.0) % 360.0 - 180.0)


def nearest_angle(angles, target: float) -> int:
    """The index of the one of `angles` nearest to `target` (degrees, around the circle)."""
    return int(np.argmin(angle_gaps(angles, target)))


def axis_share(ring: Ring, tolerance_deg: float = 1.0) -> float:
    """The share of the ring's perimeter on edges parallel to its minimum-area rectangle's sides
    (1 for rectangles and L/U/notched boards, about 0 for discs and coastlines)."""
    edges = np.roll(ring, -1, axis=0) - ring
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    off = (np.degrees(np.arctan2(edges[:, 1], edges[:, 0])) + min_area_rect_angle(ring)) % 90.0
    along = (off < tolerance_deg) | (off > 90.0 - tolerance_deg)
    return float(lengths[along].sum() / max(lengths.sum(), 1e-300))


def resample_ring(ring: Ring, n: int) -> np.ndarray:
    """`n` points spaced uniformly by arc length along the closed ring."""
    closed = np.vstack([ring, ring[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0.0, cum[-1], n, endpoint=False)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    t = ((s - cum[idx]) / np.where(seg[idx] > 0, seg[idx], 1.0))[:, None]
    return closed[idx] * (1 - t) + closed[idx + 1] * t


def region(rings: list[Ring], scale: float) -> CrossSection:
    """The positive-winding region of `rings` (manifold3d's CrossSection, whose constructor reads
    contours with the positive fill rule): coordinates go in multiplied by `scale`, see
    CLIPPER_RANGE."""
    return CrossSection([r * scale for r in rings])


def region_rings(section: CrossSection, scale: float) -> list[Ring]:
    """The rings of a region made by `region` at the same scale: outlines CCW, holes CW."""
    return [np.asarray(p, dtype=np.float64) / scale for p in section.to_polygons()]


def box_minus_region(box: np.ndarray, rings: list[Ring], scale: float) -> list[Ring]:
    """The rings of the box [x0, y0, x1, y1] less the region of `rings` (as `region_rings`)."""
    x0, y0, x1, y1 = box
    free = region([np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])], scale)
    return region_rings(free - region(rings, scale) if rings else free, scale)


def offset_polygon(outline: Ring, holes: list[Ring], delta: float, scale: float) -> list[Ring]:
    """Outline grown and holes shrunk by `delta`, conservatively (mitred corners, squared past
    twice `delta`, contain the rounded offset). Returns rings, outlines CCW and holes CW; several
    outlines can result when holes vanish or split."""
    if delta <= 0:
        return [outline, *holes]
    grown = region([oriented(outline, ccw=True), *(oriented(h, ccw=False) for h in holes)], scale)
    return region_rings(grown.offset(delta * scale, JoinType.Miter, 2.0), scale)


@numba.njit(cache=True)
def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy) -> bool:
    """Proper or touching intersection of segments ab and cd."""
    d1 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d2 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    d3 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d4 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and ((d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)):
        return True
    return False


@numba.njit(cache=True)
def _first_crossing_of_pairs(ring):
    n = ring.shape[0]
    for i in range(n):
        ax, ay = ring[i, 0], ring[i, 1]
        bx, by = ring[(i + 1) % n, 0], ring[(i + 1) % n, 1]
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            cx, cy = ring[j, 0], ring[j, 1]
            dx, dy = ring[(j + 1) % n, 0], ring[(j + 1) % n, 1]
            if _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
                return i, j
    return -1, -1


@numba.njit(cache=True)
def _first_self_crossing(ring):
    """The least (i, j), i < j, of two edges that properly cross, or (-1, -1): each edge read
    against those near it (edge_grid), not all n; against all where many edges span the shape
    (a star of long spikes), as the grid would read them all anyway."""
    n = ring.shape[0]
    nxt = np.roll(np.arange(n), -1)
    frame, head, pool, _ = new_grid(ring, nxt, np.ones(n, np.bool_))
    if long_edges(frame, head, pool) > n // LONG_EDGE_SHARE:
        return _first_crossing_of_pairs(ring)
    for i in range(n):
        ax, ay = ring[i, 0], ring[i, 1]
        bx, by = ring[nxt[i], 0], ring[nxt[i], 1]
        first = n
        for j in edges_near(frame, head, pool, min(ax, bx), min(ay, by), max(ax, bx), max(ay, by)):
            if j < i + 2 or j >= first or (i == 0 and j == n - 1):
                continue
            cx, cy = ring[j, 0], ring[j, 1]
            dx, dy = ring[nxt[j], 0], ring[nxt[j], 1]
            if _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
                first = j
        if first < n:
            return i, first
    return -1, -1


def self_crossing(ring: Ring) -> tuple[int, int] | None:
    """Indices (i, j) of two edges (edge k runs from vertex k to k+1) that properly cross, or None."""
    i, j = _first_self_crossing(np.ascontiguousarray(ring, dtype=np.float64))
    return None if i < 0 else (int(i), int(j))
