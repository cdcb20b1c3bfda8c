"""A uniform grid over the edges of rings, for the edge-against-edge tests of dense outlines.

Testing a segment against every edge of a ring of n vertices costs n; the outline checks
(geometry.self_crossing) and the simplifier (simplify.inflated, one test per step it takes) did
that n times, which took seconds at 20,000 vertices. The grid keeps, per cell, the edges whose
boxes overlap it, so a test reads only the edges near the segment.

Edge u runs from vertex u to nxt[u] (rings as linked lists, as the simplifier keeps them). The
cells' lists share one pool of (edge, next entry) rows. An edge whose end points change is added
again where it now lies; its old entries stay, and a query reads every edge's current end
points, so a stale entry costs one box test and nothing else. Points beyond the grid fall in
its border cells (indices are clamped), where a query beyond it looks too. An edge whose box
spans more than LONG_EDGE_CELLS cells (a spike across the shape) goes to one list that every
query reads instead, so an edge never takes more than LONG_EDGE_CELLS entries; where many edges
are long, every query reads them all, and testing every pair is cheaper (geometry.self_crossing
falls back to it).
"""

from __future__ import annotations

import math

import numba
import numpy as np

LONG_EDGE_CELLS = 64

# grid = (frame, head, pool, used): frame [x0, y0, cell size, nx, ny]; head[cell]: the cell's
# first entry in pool (-1: none), head[nx * ny] that of the long edges' list; pool[entry] =
# (edge, next entry); used: pool rows taken


@numba.njit(cache=True)
def new_grid(pts, nxt, alive):
    """A grid over the edges u -> nxt[u] of the live vertices u, of about one cell per edge."""
    n = len(pts)
    x0, y0, x1, y1 = math.inf, math.inf, -math.inf, -math.inf
    live = 0
    for u in range(n):
        if alive[u]:
            x0, x1 = min(x0, pts[u, 0]), max(x1, pts[u, 0])
            y0, y1 = min(y0, pts[u, 1]), max(y1, pts[u, 1])
            live += 1
    live = max(live, 1)
    w, h = max(x1 - x0, 0.0), max(y1 - y0, 0.0)
    # cells of side sqrt(area / edges), and at most `live` along a side (a thin shape's box has
    # little area): at most about as many cells as edges
    size = max(math.sqrt(w * h / live), max(w, h) / live, 1e-300)
    nx, ny = int(w / size) + 1, int(h / size) + 1
    frame = np.array([x0, y0, size, nx, ny])
    head = np.full(nx * ny + 1, -1, np.int64)
    pool = np.empty((4 * live, 2), np.int64)
    used = 0
    for u in range(n):
        if alive[u]:
            pool, used = add_edge(u, pts, nxt, frame, head, pool, used)
    return frame, head, pool, used


@numba.njit(cache=True)
def _cells(frame, lox, loy, hix, hiy):
    """The index ranges (ix0, iy0, ix1, iy1) of the cells a box overlaps, clamped to the grid."""
    x0, y0, size, nx, ny = frame[0], frame[1], frame[2], int(frame[3]), int(frame[4])
    ix0 = min(max(int(math.floor((lox - x0) / size)), 0), nx - 1)
    ix1 = min(max(int(math.floor((hix - x0) / size)), 0), nx - 1)
    iy0 = min(max(int(math.floor((loy - y0) / size)), 0), ny - 1)
    iy1 = min(max(int(math.floor((hiy - y0) / size)), 0), ny - 1)
    return ix0, iy0, ix1, iy1


@numba.njit(cache=True)
def _enter(u, cell, head, pool, used):
    if used == len(pool):
        grown = np.empty((2 * len(pool), 2), np.int64)
        grown[:used] = pool
        pool = grown
    pool[used, 0], pool[used, 1] = u, head[cell]
    head[cell] = used
    return pool, used + 1


@numba.njit(cache=True)
def add_edge(u, pts, nxt, frame, head, pool, used):
    """Enter edge u -> nxt[u] in every cell its box overlaps (a long edge: in the long edges'
    list); the pool (grown when full) and its rows used."""
    w = nxt[u]
    ix0, iy0, ix1, iy1 = _cells(frame, min(pts[u, 0], pts[w, 0]), min(pts[u, 1], pts[w, 1]),
                                max(pts[u, 0], pts[w, 0]), max(pts[u, 1], pts[w, 1]))
    nx, ny = int(frame[3]), int(frame[4])
    if (ix1 - ix0 + 1) * (iy1 - iy0 + 1) > LONG_EDGE_CELLS:
        return _enter(u, nx * ny, head, pool, used)
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            pool, used = _enter(u, iy * nx + ix, head, pool, used)
    return pool, used


@numba.njit(cache=True)
def _walk(e, pool, out, count):
    """Entries of the list from entry e on, into out from count (out None: only counted)."""
    while e >= 0:
        if out is not None:
            out[count] = pool[e, 0]
        count += 1
        e = pool[e, 1]
    return count


@numba.njit(cache=True)
def long_edges(frame, head, pool):
    """How many entries the long edges' list holds."""
    return _walk(head[int(frame[3]) * int(frame[4])], pool, None, 0)


@numba.njit(cache=True)
def edges_near(frame, head, pool, lox, loy, hix, hiy):
    """The entries of the edges in the cells a box overlaps and of the long edges (an edge
    once per entry: it may come more than once, and stale)."""
    ix0, iy0, ix1, iy1 = _cells(frame, lox, loy, hix, hiy)
    nx, ny = int(frame[3]), int(frame[4])
    count = _walk(head[nx * ny], pool, None, 0)
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            count = _walk(head[iy * nx + ix], pool, None, count)
    out = np.empty(count, np.int64)
    count = _walk(head[nx * ny], pool, out, 0)
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            count = _walk(head[iy * nx + ix], pool, out, count)
    return out
