"""Placements read back from a drawing of placed boards (a KiKit panel).

A panel file holds outlines, not placements, and not even the kit's vertices: KiKit writes each
board's edge as its own polyline (arcs in its own segments). So every drawn board is matched to
a kit item by the rigid motion that lays the item's outline onto it: started from the two
shapes' area centroids at every degree (the best few kept), refined by symmetric
point-to-polyline ICP (Besl & McKay 1992: the item's vertices pulled to their nearest points on
the board's edge and the board's vertices to the item's, each step a 2D Kabsch fit). A board
counts as that item when every vertex of either lies within FIT_TOLERANCE_MM of the other's edge
(two flattenings of one arc differ by at most the import tolerance, 0.01 mm, each); the fitted
placements then go to the ordinary verifier, which checks overlaps and spacing on the kit's own
outlines.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError, SolutionMismatch
from .geometry import Ring, angle_gaps, rotate, signed_area
from .instance import Instance
from .layout import Layout
from .solution import Solution

FIT_TOLERANCE_MM = 0.025
START_ANGLES = 360       # starting rotations, 1 degree apart; the best few are refined
REFINED_STARTS = 3
ICP_STEPS = 200


def _centroid(ring: np.ndarray) -> np.ndarray:
    x, y = ring[:, 0], ring[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * signed_area(ring))


def _nearest_on(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """For each point, the nearest point on the closed polyline `ring`."""
    a, b = ring, np.roll(ring, -1, axis=0)
    d = b - a
    t = ((points[:, None, :] - a[None]) * d[None]).sum(axis=2) / np.maximum((d * d).sum(axis=1), 1e-300)
    foot = a[None] + np.clip(t, 0.0, 1.0)[..., None] * d[None]
    dist = ((points[:, None, :] - foot) ** 2).sum(axis=2)
    return foot[np.arange(len(points)), dist.argmin(axis=1)]


def _gaps(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Each point's distance to the closed polyline `ring`."""
    return np.linalg.norm(points - _nearest_on(points, ring), axis=1)


def _kabsch(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray]:
    """(degrees, translation) of the rigid motion taking src to dst with least squares."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    s, d = src - cs, dst - cd
    angle = math.degrees(math.atan2((s[:, 0] * d[:, 1] - s[:, 1] * d[:, 0]).sum(), (s * d).sum()))
    return angle, cd - rotate(cs[None], angle)[0]


def _misfit(item: np.ndarray, board: np.ndarray, angle: float, t: np.ndarray) -> float:
    placed = rotate(item, angle) + t
    return max(float(_gaps(placed, board).max()), float(_gaps(board, placed).max()))


def fit_ring(item: Ring, board: Ring) -> tuple[float, np.ndarray, float]:
    """(rotation in degrees, translation, largest misfit in the drawing's units) of the rigid
    motion that best lays the closed outline `item` onto `board`."""
    item, board = np.asarray(item, dtype=np.float64), np.asarray(board, dtype=np.float64)
    ci, cb = _centroid(item), _centroid(board)
    starts = []
    for angle in np.arange(START_ANGLES) * (360.0 / START_ANGLES):
        t = cb - rotate(ci[None], angle)[0]
        starts.append((float(_gaps(rotate(item, angle) + t, board).mean()), angle, t))
    best = None
    for _, angle, t in sorted(starts, key=lambda s: s[0])[:REFINED_STARTS]:
        for _ in range(ICP_STEPS):
            placed = rotate(item, angle) + t
            on_board = _nearest_on(placed, board)
            on_item = rotate(_nearest_on(board, placed) - t, -angle)   # back in the item's axes
            new_angle, new_t = _kabsch(np.vstack([item, on_item]), np.vstack([on_board, board]))
            done = angle_gaps(new_angle, angle) < 1e-10 and np.abs(new_t - t).max() < 1e-10
            angle, t = new_angle, new_t
            if done:
                break
        misfit = _misfit(item, board, angle, t)
        if best is None or misfit < best[2]:
            best = (angle % 360.0, t, misfit)
    return best


def fit_solution(inst: Instance, boards: list[tuple[Ring, list[Ring]]], where: str) -> Solution:
    """The solution whose placements put the kit's copies where `boards` (outline, holes) are
    drawn. A board that is no kit item, or more copies of an item than the kit asks for, is a
    SolutionMismatch (an invalid layout, not bad input)."""
    if not boards:
        raise InputError(f"{where}: no boards found")
    left = {k: it.quantity for k, it in enumerate(inst.items)}
    rows: dict[int, list[tuple[float, float, float]]] = {k: [] for k in left}
    areas = [abs(signed_area(it.outline)) for it in inst.items]
    for n, (outline, _holes) in enumerate(boards):
        best = None
        for k, it in enumerate(inst.items):
            if abs(abs(signed_area(outline)) - areas[k]) > 0.01 * areas[k]:
                continue
            rot, t, misfit = fit_ring(it.outline, outline)
            if misfit <= FIT_TOLERANCE_MM and (best is None or misfit < best[3]):
                best = (k, rot, t, misfit)
        if best is None:
            raise SolutionMismatch(f"{where}: board {n + 1} (around {np.round(_centroid(outline), 3).tolist()}) "
                                   f"is none of the kit's items")
        k, rot, t, _ = best
        if left[k] == 0:
            raise SolutionMismatch(f"{where}: more than {inst.items[k].quantity} copies of {inst.items[k].id!r}")
        left[k] -= 1
        rows[k].append((rot, float(t[0]), float(t[1])))
    missing = [f"{inst.items[k].id!r} x{q}" for k, q in left.items() if q]
    if missing:
        raise SolutionMismatch(f"{where}: missing copies: {', '.join(missing)}")
    arr = np.array([rows[k].pop(0) for k in inst.copies], dtype=np.float64)
    return Solution(inst, Layout(arr[:, 0], arr[:, 1:].copy()), {"read_from": where})
