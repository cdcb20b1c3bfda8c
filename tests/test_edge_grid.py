"""The edge grid finds every edge near a box, and the outline check built on it finds the same
first crossing as testing every pair of edges."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridnest.edge_grid import add_edge, edges_near, new_grid
from hybridnest.geometry import _segments_cross, self_crossing


def first_crossing_of_all_pairs(ring):
    n = len(ring)
    for i in range(n):
        for j in range(i + 2, n):
            if (i, j) != (0, n - 1) and _segments_cross(*ring[i], *ring[(i + 1) % n], *ring[j], *ring[(j + 1) % n]):
                return i, j
    return None


def star(n: int, jitter: float, seed: int) -> np.ndarray:
    """A star-shaped ring whose angles are jittered: past a vertex's share of the turn, edges cross."""
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + jitter * rng.uniform(-1, 1, n)) * 2 * np.pi / n
    r = rng.uniform(0.2, 1.0, n) * 10
    return np.c_[r * np.cos(t), r * np.sin(t)]


@settings(max_examples=60, deadline=None)
@given(st.integers(4, 120), st.floats(0.0, 3.0), st.integers(0, 10_000))
def test_the_first_self_crossing_is_that_of_every_pair(n, jitter, seed):
    ring = star(n, jitter, seed)
    assert self_crossing(ring) == first_crossing_of_all_pairs(ring)


@settings(max_examples=40, deadline=None)
@given(st.integers(3, 200), st.integers(0, 10_000))
def test_a_query_finds_every_edge_whose_box_overlaps_it_after_edges_move(n, seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 100, (n, 2))
    nxt = np.roll(np.arange(n), -1)
    frame, head, pool, used = new_grid(pts, nxt, np.ones(n, np.bool_))
    for u in rng.integers(n, size=n // 2):   # moved vertices, some of them beyond the grid
        pts[u] = rng.uniform(-50, 150, 2)
        for e in (u, (u - 1) % n):
            pool, used = add_edge(e, pts, nxt, frame, head, pool, used)
    for _ in range(20):
        lo = rng.uniform(-60, 160, 2)
        hi = lo + rng.uniform(0, 40, 2)
        found = set(edges_near(frame, head, pool, lo[0], lo[1], hi[0], hi[1]).tolist())
        a, b = pts, pts[nxt]
        overlaps = (np.minimum(a, b) <= hi).all(axis=1) & (np.maximum(a, b) >= lo).all(axis=1)
        assert set(np.flatnonzero(overlaps).tolist()) <= found
