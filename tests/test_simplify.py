"""Property tests of the inflate-only simplification (DESIGN §4)."""

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridnest.geometry import signed_area
from hybridnest.simplify import MIN_RING, inflated

from conftest import star


def shape(rings):
    return shapely.Polygon(rings[0], rings[1:])


def dense_ring(n: int, seed: int, noise: float = 0.2) -> np.ndarray:
    """A dense, wobbly, non-convex CCW outline of n vertices about the origin, its radii jittered
    by up to `noise`."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 10 * (1 + 0.15 * np.sin(5 * t + seed % 7)) + rng.uniform(-noise, noise, n)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


@settings(max_examples=30, deadline=None)
@given(st.integers(5, 600), st.integers(0, 10**6), st.sampled_from([1e-4, 1e-3, 1e-2]), st.booleans())
def test_the_simplified_shape_contains_the_original_within_its_budgets(n, seed, ratio, holed):
    rings = [star(n, seed) if n < 60 else dense_ring(n, seed)]
    if holed:
        rings.append(0.25 * dense_ring(max(n // 3, 8), seed + 1)[::-1])
    out = inflated(rings, 4, ratio, max_distance=0.1)
    true, simple = shape(rings), shape(out)
    assert simple.is_valid
    assert true.difference(simple).area < 1e-9 * true.area
    assert simple.area - true.area <= ratio * true.area * (1 + 1e-9)
    boundary = shapely.get_coordinates(shapely.segmentize(simple.boundary, 0.01))
    assert shapely.distance(true, shapely.points(boundary)).max() <= 0.1 * (1 + 1e-9)
    assert all(len(a) <= len(b) and len(a) >= min(len(b), MIN_RING) for a, b in zip(out, rings))
    assert [signed_area(r) > 0 for r in out] == [signed_area(r) > 0 for r in rings]


def test_a_dense_outline_loses_most_of_its_vertices_at_a_small_inflation():
    ring = dense_ring(1000, 3, noise=0.01)    # a finely sampled curve
    out = inflated([ring], 4, 1e-3, max_distance=0.05)
    assert len(out[0]) < 0.3 * len(ring)


def test_a_coarse_outline_is_left_alone_at_a_small_inflation():
    square_with_notch = np.array([[0, 0], [10, 0], [10, 10], [6, 10], [5, 6], [4, 10], [0, 10]], float)
    out = inflated([square_with_notch], 4, 1e-3, max_distance=0.02)
    assert np.array_equal(out[0], square_with_notch)


def test_tiny_holes_are_filled_and_wide_ones_kept():
    square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    tiny = np.array([[2, 2], [2, 2.05], [2.05, 2.05], [2.05, 2]])     # clockwise
    wide = np.array([[5, 5], [5, 8], [8, 8], [8, 5]], float)
    out = inflated([square, tiny, wide], 4, 1e-3, max_distance=0.05)
    assert len(out) == 2 and np.array_equal(out[1], wide)


def test_it_stops_at_the_vertex_target():
    ring = dense_ring(500, 5, noise=0.05)
    out = inflated([ring], 120, 0.5, max_distance=5.0)
    assert len(out[0]) == 120


def test_a_flat_tip_is_replaced_by_the_corner_its_neighbours_meet_at():
    cut_square = np.array([[0, 0], [2, 0], [2, 1.8], [1.8, 2], [0, 2]], float)
    out = inflated([cut_square], 4, 0.01, max_distance=0.5)
    assert sorted(map(tuple, out[0])) == [(0, 0), (0, 2), (2, 0), (2, 2)]
