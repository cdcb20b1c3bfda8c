"""Convex decomposition of a simple polygon (the moving side of the no-fit polygon, DESIGN §4).

Ear-cut triangulation, then Hertel-Mehlhorn merging: drop a diagonal whenever both of its ends
stay convex in the merged piece. Longer diagonals are tried first, which tends to leave fewer,
fatter pieces. At most four times the optimal number of pieces.
"""

from __future__ import annotations

import mapbox_earcut
import numpy as np

from .geometry import Ring, oriented


def _is_convex_at(piece: list[int], pos: int, pts: np.ndarray) -> bool:
    a, b, c = pts[piece[pos - 1]], pts[piece[pos]], pts[piece[(pos + 1) % len(piece)]]
    return (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) >= 0


def convex_pieces(ring: Ring) -> list[Ring]:
    """Convex CCW pieces whose union is the polygon bounded by `ring`."""
    pts = oriented(np.asarray(ring, dtype=np.float64), ccw=True)
    n = len(pts)
    tri = mapbox_earcut.triangulate_float64(pts, np.array([n], dtype=np.uint32)).reshape(-1, 3)
    pieces: dict[int, list[int]] = {}
    owner: dict[tuple[int, int], int] = {}
    for pid, (a, b, c) in enumerate(tri.tolist()):
        if (pts[b][0] - pts[a][0]) * (pts[c][1] - pts[a][1]) - (pts[b][1] - pts[a][1]) * (pts[c][0] - pts[a][0]) < 0:
            b, c = c, b
        pieces[pid] = [a, b, c]
        for u, v in ((a, b), (b, c), (c, a)):
            owner[(u, v)] = pid
    diagonals = [(u, v) for (u, v) in owner if u < v and (v, u) in owner]
    diagonals.sort(key=lambda e: -float(np.hypot(*(pts[e[0]] - pts[e[1]]))))
    for u, v in diagonals:
        p, q = owner.get((u, v)), owner.get((v, u))
        if p is None or q is None or p == q:
            continue
        cp, cq = pieces[p], pieces[q]
        iv, iu = cp.index(v), cq.index(u)
        # p runs ... u v ...; q runs ... v u ...: walk p from v round to u, then q from u to v.
        merged = cp[iv:] + cp[:iv]
        tail = cq[iu:] + cq[:iu]
        merged = merged + tail[1:-1]
        iu_m, iv_m = len(cp) - 1, 0
        if not (_is_convex_at(merged, iu_m, pts) and _is_convex_at(merged, iv_m, pts)):
            continue
        pieces[p] = merged
        del pieces[q]
        owner.pop((u, v)), owner.pop((v, u))
        for a, b in zip(merged, merged[1:] + merged[:1]):
            owner[(a, b)] = p
    return [pts[idx] for idx in pieces.values()]
