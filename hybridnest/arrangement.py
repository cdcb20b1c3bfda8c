"""Faces of the arrangement of directed segments, for the boundary of a Minkowski sum.

The boundary of A ⊕ (−B) lies on the reduced convolution (the segments of one polygon's edge at
a convex vertex of the other: at a reflex vertex the two overlap on both sides of the contact;
the reduced convolution of Behar & Lien, IROS 2011, which CGAL's `minkowski_sum_2` also uses),
and every such segment has the sum on its left. So in the arrangement of those segments the unbounded face's
boundary is the sum's outline, and a hole of the sum is a bounded face whose every edge runs
against its segment's direction (the face on its right); such candidates still need one
collision test (nfp.py), since faces inside the sum can look the same.

Crossings are found on a uniform grid, every pair tested once (in the lowest grid cell both
segments' boxes share). Half-edges leaving a vertex are ordered by the direction of their
segment (exact for every piece of a segment), ties of coincident segments by a fixed lateral
order, so the face tracing never depends on rounded crossing points. Euler's formula for plane
maps (cycles = E − V + 2C) checks the result; a float arrangement that fails it is reported and
nfp.py takes the exact Clipper2 route instead.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .constants import GRID_FACTOR


@numba.njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@numba.njit(cache=True)
def _param(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    return ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)


@numba.njit(cache=True, inline="always")
def _room(rows, n):
    """`rows` with room for row n: itself, or a copy twice as long when full."""
    if n < rows.shape[0]:
        return rows
    bigger = np.empty((2 * n, rows.shape[1]))
    bigger[:n] = rows
    return bigger


@numba.njit(cache=True, inline="always")
def _push(recs, n, seg, t, vid):
    """Append (segment, parameter, vertex) to a growable record array; returns it and n + 1."""
    recs = _room(recs, n)
    recs[n, 0], recs[n, 1], recs[n, 2] = seg, t, vid
    return recs, n + 1


@numba.njit(cache=True)
def _merge_vertices(xy):
    """Ids of equal points made equal: returns (vertex id of every point, count). An open-
    addressing hash table on the coordinates' bits."""
    bits = (xy + 0.0).view(np.int64)     # + 0.0: -0.0 and 0.0 get the same bits
    size = 1
    while size < 2 * xy.shape[0]:
        size *= 2
    table = np.full(size, -1, np.int64)
    vid = np.empty(xy.shape[0], np.int64)
    first = np.empty(xy.shape[0], np.int64)    # the first point of every id
    count = 0
    for p in range(xy.shape[0]):
        bx, by = bits[p, 0], bits[p, 1]
        slot = ((bx * 0x9E3779B97F4A7C15) ^ (by * 0xC2B2AE3D27D4EB4F)) & (size - 1)
        while True:
            q = table[slot]
            if q < 0:
                table[slot] = count
                first[count] = p
                vid[p] = count
                count += 1
                break
            f = first[q]
            if bits[f, 0] == bx and bits[f, 1] == by:
                vid[p] = q
                break
            slot = (slot + 1) & (size - 1)
    return vid, count


@numba.njit(cache=True)
def _split_records(xy, src, dst):
    """Every vertex that lies on each segment: its endpoints, the crossings with other segments
    (new vertices) and the endpoints of others touching it. Returns (records, n, vertex xy)."""
    k = src.shape[0]
    nv = xy.shape[0]
    vxy = np.empty((nv + 4 * k + 16, 2))
    vxy[:nv] = xy
    recs = np.empty((4 * k + 16, 3))
    n = 0
    seg = np.empty((k, 4))      # the segments' coordinates, then their boxes, row by row
    box = np.empty((k, 4))
    for s in range(k):
        recs, n = _push(recs, n, s, 0.0, src[s])
        recs, n = _push(recs, n, s, 1.0, dst[s])
        ax, ay, bx, by = xy[src[s], 0], xy[src[s], 1], xy[dst[s], 0], xy[dst[s], 1]
        seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3] = ax, ay, bx, by
        box[s, 0], box[s, 1], box[s, 2], box[s, 3] = min(ax, bx), min(ay, by), max(ax, bx), max(ay, by)
    # uniform grid over the segments' bounding box, about GRID_FACTOR^2 cells per segment
    lo_x, lo_y = box[:, 0].min(), box[:, 1].min()
    g = max(1, int(GRID_FACTOR * math.sqrt(k)))
    cw = max(box[:, 2].max() - lo_x, box[:, 3].max() - lo_y) / g * (1 + 1e-9) + 1e-300
    cells = np.empty((k, 4), np.int64)
    entries = 0
    for s in range(k):
        cells[s, 0] = min(g - 1, int((box[s, 0] - lo_x) / cw))
        cells[s, 1] = min(g - 1, int((box[s, 1] - lo_y) / cw))
        cells[s, 2] = min(g - 1, int((box[s, 2] - lo_x) / cw))
        cells[s, 3] = min(g - 1, int((box[s, 3] - lo_y) / cw))
        entries += (cells[s, 2] - cells[s, 0] + 1) * (cells[s, 3] - cells[s, 1] + 1)
    entry_cell = np.empty(entries, np.int64)     # (cell, segment) for every cell a box covers
    entry_seg = np.empty(entries, np.int64)
    u = 0
    for s in range(k):
        for cx in range(cells[s, 0], cells[s, 2] + 1):
            for cy in range(cells[s, 1], cells[s, 3] + 1):
                entry_cell[u], entry_seg[u] = cx * g + cy, s
                u += 1
    first, order = grouped(entry_cell, g * g)
    entry = entry_seg[order]
    for c in range(g * g):
        cx, cy = c // g, c % g
        for u in range(first[c], first[c + 1]):
            s1 = entry[u]
            for w in range(u + 1, first[c + 1]):
                s2 = entry[w]
                if (box[s1, 2] < box[s2, 0] or box[s2, 2] < box[s1, 0]
                        or box[s1, 3] < box[s2, 1] or box[s2, 3] < box[s1, 1]):
                    continue
                if max(cells[s1, 0], cells[s2, 0]) != cx or max(cells[s1, 1], cells[s2, 1]) != cy:
                    continue    # this pair is tested in its lowest common cell
                recs, n, nv, vxy = _test_pair(seg, src, dst, s1, s2, recs, n, nv, vxy)
    return recs, n, vxy[:nv]


@numba.njit(cache=True, inline="always")
def _test_pair(seg, src, dst, s1, s2, recs, n, nv, vxy):
    ax, ay, bx, by = seg[s1, 0], seg[s1, 1], seg[s1, 2], seg[s1, 3]
    cx, cy, dx, dy = seg[s2, 0], seg[s2, 1], seg[s2, 2], seg[s2, 3]
    d1 = _orient(cx, cy, dx, dy, ax, ay)
    d2 = _orient(cx, cy, dx, dy, bx, by)
    d3 = _orient(ax, ay, bx, by, cx, cy)
    d4 = _orient(ax, ay, bx, by, dx, dy)
    if d1 == 0 and d2 == 0:     # collinear: each takes the other's endpoints inside it
        a, b, c, d = src[s1], dst[s1], src[s2], dst[s2]
        for p, px, py, s, o0, o1 in ((c, cx, cy, s1, a, b), (d, dx, dy, s1, a, b),
                                     (a, ax, ay, s2, c, d), (b, bx, by, s2, c, d)):
            if p == o0 or p == o1:
                continue
            t = _param(px, py, seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3])
            if 0 < t < 1:
                recs, n = _push(recs, n, s, t, p)
        return recs, n, nv, vxy
    cross12 = (d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)
    cross34 = (d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)
    if cross12 and cross34:
        t1, t2 = d1 / (d1 - d2), d3 / (d3 - d4)
        vxy = _room(vxy, nv)
        vxy[nv, 0], vxy[nv, 1] = ax + t1 * (bx - ax), ay + t1 * (by - ay)
        recs, n = _push(recs, n, s1, t1, nv)
        recs, n = _push(recs, n, s2, t2, nv)
        return recs, n, nv + 1, vxy
    # an endpoint of one exactly on the other's interior (shared endpoints give two zeros)
    if cross34:
        if d1 == 0:
            recs, n = _push(recs, n, s2, d3 / (d3 - d4), src[s1])
        elif d2 == 0:
            recs, n = _push(recs, n, s2, d3 / (d3 - d4), dst[s1])
    if cross12:
        if d3 == 0:
            recs, n = _push(recs, n, s1, d1 / (d1 - d2), src[s2])
        elif d4 == 0:
            recs, n = _push(recs, n, s1, d1 / (d1 - d2), dst[s2])
    return recs, n, nv, vxy


@numba.njit(cache=True)
def boundary_cycles(xy, src, dst):
    """Face boundaries of the arrangement of the directed segments xy[src[s]] -> xy[dst[s]].

    Returns (points, starts, area, against, ok): cycle c is points[starts[c]:starts[c+1]]
    traced with its face on the left, `area` its signed area, `against` whether every edge of
    it runs against its segment, and ok = False when the map fails Euler's formula.
    """
    vid, _ = _merge_vertices(xy)
    mxy = np.empty((vid.max() + 1, 2))
    for p in range(xy.shape[0]):
        mxy[vid[p], 0], mxy[vid[p], 1] = xy[p, 0], xy[p, 1]
    msrc, mdst = vid[src], vid[dst]
    keep = msrc != mdst
    msrc, mdst = msrc[keep], mdst[keep]
    recs, n, vxy = _split_records(mxy, msrc, mdst)
    e_from, e_to, e_seg = _sub_edges(recs, n, msrc.shape[0])
    h_org, nxt = _next_half_edges(vxy.shape[0], e_from, e_to, e_seg, mxy, msrc, mdst)
    pts, starts, area, against = _faces(h_org, nxt, vxy)
    ok = area.shape[0] == e_from.shape[0] - _vertices_and_components(vxy.shape[0], e_from, e_to)
    return pts, starts, area, against, ok


@numba.njit(cache=True)
def grouped(keys, count):
    """Counting sort of indices by key (keys in [0, count)): members[first[k]:first[k + 1]] are
    the indices i with keys[i] == k, ascending."""
    first = np.zeros(count + 1, np.int64)
    for i in range(keys.shape[0]):
        first[keys[i] + 1] += 1
    for k in range(count):
        first[k + 1] += first[k]
    fill = first[:-1].copy()
    members = np.empty(keys.shape[0], np.int64)
    for i in range(keys.shape[0]):
        members[fill[keys[i]]] = i
        fill[keys[i]] += 1
    return first, members


@numba.njit(cache=True)
def _sub_edges(recs, n, k):
    """The pieces of the k segments between consecutive vertices on them: (from, to, segment)."""
    first, by_seg = grouped(recs[:n, 0].astype(np.int64), k)    # records by segment ...
    e_from = np.empty(n, np.int64)
    e_to = np.empty(n, np.int64)
    e_seg = np.empty(n, np.int64)
    ne = 0
    for s in range(k):
        lo, hi = first[s], first[s + 1]
        for i in range(lo + 1, hi):           # ... then ordered along it: few per segment
            r = by_seg[i]
            j = i - 1
            while j >= lo and recs[by_seg[j], 1] > recs[r, 1]:
                by_seg[j + 1] = by_seg[j]
                j -= 1
            by_seg[j + 1] = r
        prev = int(recs[by_seg[lo], 2])
        for i in range(lo + 1, hi):
            v = int(recs[by_seg[i], 2])
            if v != prev:
                e_from[ne], e_to[ne], e_seg[ne] = prev, v, s
                ne += 1
                prev = v
    return e_from[:ne], e_to[:ne], e_seg[:ne]


@numba.njit(cache=True)
def _next_half_edges(nv, e_from, e_to, e_seg, mxy, msrc, mdst):
    """Half-edge 2e runs along sub-edge e's segment, 2e + 1 against it. Returns their origins and
    the next half-edge of the face on each one's left: at its head, the out-half-edge just
    clockwise of its twin. Out-half-edges are ordered ccw by their segment's direction (the same
    float for every piece of a segment); coincident segments by a lateral order, as if segment s
    were moved s units (times an infinitesimal) to its left, which keeps the map plane."""
    nh = 2 * e_from.shape[0]
    h_org = np.empty(nh, np.int64)
    h_ang = np.empty(nh)
    h_lat = np.empty(nh, np.int64)
    for e in range(e_from.shape[0]):
        s = e_seg[e]
        dx = mxy[mdst[s], 0] - mxy[msrc[s], 0]
        dy = mxy[mdst[s], 1] - mxy[msrc[s], 1]
        h_org[2 * e], h_org[2 * e + 1] = e_from[e], e_to[e]
        h_ang[2 * e], h_ang[2 * e + 1] = math.atan2(dy, dx), math.atan2(-dy, -dx)
        h_lat[2 * e], h_lat[2 * e + 1] = s, -s - 1
    vfirst, rot = grouped(h_org, nv)         # out-half-edges by origin ...
    pos = np.empty(nh, np.int64)
    for v in range(nv):
        lo, hi = vfirst[v], vfirst[v + 1]
        for i in range(lo + 1, hi):           # ... then ordered around it: vertices have few
            h = rot[i]
            j = i - 1
            while j >= lo and (h_ang[rot[j]] > h_ang[h] or (h_ang[rot[j]] == h_ang[h] and h_lat[rot[j]] > h_lat[h])):
                rot[j + 1] = rot[j]
                j -= 1
            rot[j + 1] = h
        for i in range(lo, hi):
            pos[rot[i]] = i
    nxt = np.empty(nh, np.int64)
    for h in range(nh):
        t = h ^ 1
        v = h_org[t]
        i = pos[t] - 1
        if i < vfirst[v]:
            i = vfirst[v + 1] - 1
        nxt[h] = rot[i]
    return h_org, nxt


@numba.njit(cache=True)
def _faces(h_org, nxt, vxy):
    """The cycles of `nxt`: their points, starts, signed areas and whether every half-edge of a
    cycle runs against its segment (odd)."""
    nh = h_org.shape[0]
    cycle_of = np.full(nh, -1, np.int64)
    pts = np.empty((nh, 2))
    starts = np.empty(nh + 1, np.int64)
    area = np.empty(nh)
    against = np.empty(nh, np.bool_)
    nc, c = 0, 0
    for h0 in range(nh):
        if cycle_of[h0] >= 0:
            continue
        starts[nc] = c
        a2 = 0.0
        all_against = True
        h = h0
        while cycle_of[h] < 0:
            cycle_of[h] = nc
            p, q = h_org[h], h_org[h ^ 1]
            pts[c, 0], pts[c, 1] = vxy[p, 0], vxy[p, 1]
            c += 1
            a2 += vxy[p, 0] * vxy[q, 1] - vxy[q, 0] * vxy[p, 1]
            all_against = all_against and (h & 1) == 1
            h = nxt[h]
        area[nc] = 0.5 * a2
        against[nc] = all_against
        nc += 1
    starts[nc] = c
    return pts[:c], starts[:nc + 1], area[:nc], against[:nc]


@numba.njit(cache=True)
def _vertices_and_components(nv, e_from, e_to):
    """V - 2C of the graph of the sub-edges (V: vertices on some edge, C: its connected
    components): a plane map has E - (V - 2C) face boundary cycles (Euler's formula)."""
    parent = np.arange(nv)
    used = np.zeros(nv, np.bool_)
    for e in range(e_from.shape[0]):
        x, y = e_from[e], e_to[e]
        used[x] = used[y] = True
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        while parent[y] != y:
            parent[y] = parent[parent[y]]
            y = parent[y]
        if x != y:
            parent[x] = y
    verts, comps = 0, 0
    for v in range(nv):
        if used[v]:
            verts += 1
            if parent[v] == v:
                comps += 1
    return verts - 2 * comps


@numba.njit(cache=True)
def interior_point(ring):
    """A point strictly inside a simple ring: the middle of the widest span of the horizontal
    line through the middle of the ring's tallest edge."""
    n = ring.shape[0]
    best, y = -1.0, 0.0
    for i in range(n):
        dy = abs(ring[(i + 1) % n, 1] - ring[i, 1])
        if dy > best:
            best, y = dy, 0.5 * (ring[(i + 1) % n, 1] + ring[i, 1])
    xs = np.empty(n)
    k = 0
    for i in range(n):
        ay, by = ring[i, 1], ring[(i + 1) % n, 1]
        if (ay > y) != (by > y):
            ax, bx = ring[i, 0], ring[(i + 1) % n, 0]
            xs[k] = ax + (y - ay) * (bx - ax) / (by - ay)
            k += 1
    xs = np.sort(xs[:k])
    x, width = xs[0], -1.0
    for i in range(0, k - 1, 2):
        if xs[i + 1] - xs[i] > width:
            x, width = 0.5 * (xs[i] + xs[i + 1]), xs[i + 1] - xs[i]
    return x, y
