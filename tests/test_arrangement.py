"""The arrangement of directed segments behind the fast no-fit polygon (hybridnest/arrangement.py)."""

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridnest.arrangement import boundary_cycles, interior_point
from hybridnest.geometry import rotate

from conftest import star


def directed_rings(rings):
    """The edges of closed rings as (points, src, dst)."""
    xy = np.concatenate(rings)
    src, dst, start = [], [], 0
    for r in rings:
        idx = np.arange(start, start + len(r))
        src += idx.tolist()
        dst += np.roll(idx, -1).tolist()
        start += len(r)
    return xy, np.array(src), np.array(dst)


@settings(max_examples=30, deadline=None)
@given(st.integers(3, 40), st.integers(3, 40), st.integers(0, 10**6), st.floats(0, 360))
def test_two_crossing_outlines(n, m, seed, angle):
    """Two CCW outlines: the unbounded face's boundary is their union's outline (traced CW), the
    map passes Euler's check, faces tile the plane (cycle areas sum to zero) and a face all of
    whose edges run against their segments lies outside both outlines."""
    a = star(n, seed)
    b = rotate(star(m, seed + 1), angle) + np.array([4.0, 1.0])
    pts, starts, area, against, ok = boundary_cycles(*directed_rings([a, b]))
    assert ok
    assert abs(area.sum()) < 1e-9 * abs(area).max()
    A, B = shapely.Polygon(a), shapely.Polygon(b)
    union = A.union(B)
    outer = int(np.argmin(area))
    assert abs(-area[outer] - shapely.Polygon(union.exterior).area) < 1e-9 * union.area
    assert against[outer]
    for c in np.flatnonzero(against & (area > 1e-9)):
        p = shapely.Point(interior_point(pts[starts[c]:starts[c + 1]]))
        assert not A.contains(p) and not B.contains(p)


@settings(max_examples=50, deadline=None)
@given(st.integers(3, 60), st.integers(0, 10**6), st.floats(0, 360))
def test_interior_point_is_inside(n, seed, angle):
    ring = rotate(star(n, seed), angle)
    assert shapely.Polygon(ring).contains(shapely.Point(interior_point(ring)))


def test_coincident_segments_keep_a_plane_map():
    """Two squares sharing an edge (run the same way by one, the other way by the other) and a
    duplicate of one square: coincident segments are ordered laterally, the map stays plane."""
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    pts, starts, area, against, ok = boundary_cycles(*directed_rings([sq, sq + [1, 0], sq.copy()]))
    assert ok
    assert abs(area.min() + 2.0) < 1e-12       # the outline of the 2 x 1 union
