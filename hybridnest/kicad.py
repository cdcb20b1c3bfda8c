"""Board outlines from KiCad boards (.kicad_pcb, the S-expression format of KiCad 6-9).

A board's edge is the graphics on its Edge.Cuts layer: lines, arcs, circles, rectangles,
polygons and Bézier curves, on the board itself or inside footprints (placed by the footprint's
position and orientation). They are read with `sexpdata` (a plain S-expression parser, so new
tokens of later KiCad versions pass through), flattened like the other importers' curves,
chained into loops in KiCad's own coordinates (so an open outline's gap is reported where KiCad
shows it) and only then turned into ours: KiCad's y axis points down, ours up. Units are mm.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import InputError
from .geometry import Ring

EDGE_LAYER = "Edge.Cuts"
BOARD_GRAPHICS = {"gr_line", "gr_arc", "gr_circle", "gr_rect", "gr_poly", "gr_curve"}
FOOTPRINT_GRAPHICS = {"fp_line", "fp_arc", "fp_circle", "fp_rect", "fp_poly", "fp_curve"}
FOOTPRINTS = {"footprint", "module"}   # "module": the name before KiCad 6


def _head(node) -> str | None:
    return str(node[0]) if isinstance(node, list) and node else None


def _child(node: list, name: str) -> list | None:
    return next((c for c in node[1:] if _head(c) == name), None)


def _point(node: list, name: str, where: str) -> np.ndarray:
    c = _child(node, name)
    if c is None or len(c) < 3:
        raise InputError(f"{where}: a {_head(node)} without its ({name} x y)")
    return np.array([float(c[1]), float(c[2])])


def _arc_points(start: np.ndarray, mid: np.ndarray, end: np.ndarray, tolerance: float) -> np.ndarray:
    """The arc from `start` through `mid` to `end`, flattened so that no point of it is farther
    than `tolerance` from the polyline (its ends exact)."""
    (ax, ay), (bx, by), (cx, cy) = start, mid, end
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-12 * max(1.0, float(np.abs([ax, ay, bx, by, cx, cy]).max())) ** 2:
        return np.array([start, end])   # collinear: a straight line
    ux = ((ax * ax + ay * ay) * (by - cy) + (bx * bx + by * by) * (cy - ay) + (cx * cx + cy * cy) * (ay - by)) / d
    uy = ((ax * ax + ay * ay) * (cx - bx) + (bx * bx + by * by) * (ax - cx) + (cx * cx + cy * cy) * (bx - ax)) / d
    r = math.hypot(ax - ux, ay - uy)
    a0, a1 = (math.atan2(p[1] - uy, p[0] - ux) for p in (start, end))
    ccw = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) > 0    # the turn start -> mid -> end
    sweep = (a1 - a0) % (2 * math.pi) if ccw else -((a0 - a1) % (2 * math.pi))
    if sweep == 0.0:   # start == end: a full circle through mid
        sweep = 2 * math.pi if ccw else -2 * math.pi
    steps = max(2, math.ceil(abs(sweep) / _step_angle(r, tolerance)))
    t = a0 + sweep * np.linspace(0.0, 1.0, steps + 1)
    pts = np.column_stack([ux + r * np.cos(t), uy + r * np.sin(t)])
    pts[0], pts[-1] = start, end
    return pts


def _step_angle(r: float, tolerance: float) -> float:
    """The largest angle a chord of a circle of radius r may span within `tolerance`."""
    return 2 * math.acos(max(-1.0, 1 - tolerance / r)) if r > tolerance else math.pi / 2


def _circle(centre: np.ndarray, r: float, tolerance: float) -> np.ndarray:
    steps = max(8, math.ceil(2 * math.pi / _step_angle(r, tolerance)))
    t = np.linspace(0.0, 2 * math.pi, steps, endpoint=False)
    return np.column_stack([centre[0] + r * np.cos(t), centre[1] + r * np.sin(t)])


def _bezier(ctrl: np.ndarray, tolerance: float) -> np.ndarray:
    """A cubic Bézier curve, flattened: the control polygon bounds the curve's deviation."""
    length = float(np.hypot(*np.diff(ctrl, axis=0).T).sum())
    steps = max(4, math.ceil(math.sqrt(length / tolerance)))
    t = np.linspace(0.0, 1.0, steps + 1)[:, None]
    return ((1 - t) ** 3 * ctrl[0] + 3 * (1 - t) ** 2 * t * ctrl[1] + 3 * (1 - t) * t ** 2 * ctrl[2]
            + t ** 3 * ctrl[3])


def _polygon(node: list, tolerance: float, where: str) -> np.ndarray:
    """The ring of a (gr_poly (pts (xy ...) (arc (start) (mid) (end)) ...))."""
    pts = _child(node, "pts")
    if pts is None:
        raise InputError(f"{where}: a {_head(node)} without (pts ...)")
    out: list[np.ndarray] = []
    for p in pts[1:]:
        if _head(p) == "xy":
            out.append(np.array([[float(p[1]), float(p[2])]]))
        elif _head(p) == "arc":
            out.append(_arc_points(*(_point(p, k, where) for k in ("start", "mid", "end")), tolerance))
    if not out:
        raise InputError(f"{where}: a {_head(node)} without points")
    ring = np.vstack(out)
    keep = np.r_[True, np.hypot(*np.diff(ring, axis=0).T) > 0]   # an arc repeats its neighbours' points
    return ring[keep]


def _shape(node: list, tolerance: float, where: str) -> tuple[np.ndarray, bool]:
    """One Edge.Cuts graphic as (points, closed)."""
    kind = _head(node)[3:]   # line, arc, circle, rect, poly, curve
    if kind == "line":
        return np.array([_point(node, "start", where), _point(node, "end", where)]), False
    if kind == "arc":
        if _child(node, "mid") is None:
            raise InputError(f"{where}: an arc without (mid x y): a board file from before KiCad 6; "
                             "open and save it in KiCad 6 or later")
        return _arc_points(*(_point(node, k, where) for k in ("start", "mid", "end")), tolerance), False
    if kind == "circle":
        centre = _point(node, "center", where)
        return _circle(centre, float(np.hypot(*(_point(node, "end", where) - centre))), tolerance), True
    if kind == "rect":
        (x0, y0), (x1, y1) = _point(node, "start", where), _point(node, "end", where)
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]), True
    if kind == "poly":
        return _polygon(node, tolerance, where), True
    ctrl = _child(node, "pts")
    return _bezier(np.array([[float(p[1]), float(p[2])] for p in ctrl[1:] if _head(p) == "xy"][:4]), tolerance), False


def _on_edge(node: list) -> bool:
    layer = _child(node, "layer")
    return layer is not None and len(layer) > 1 and str(layer[1]) == EDGE_LAYER


def _placed(points: np.ndarray, at: list | None) -> np.ndarray:
    """Footprint-local points on the board: turned by the footprint's orientation (KiCad's
    RotatePoint in its y-down frame: counter-clockwise on screen) and moved to its position."""
    if at is None:
        return points
    x, y = float(at[1]), float(at[2])
    a = math.radians(float(at[3])) if len(at) > 3 else 0.0
    c, s = math.cos(a), math.sin(a)
    return np.column_stack([points[:, 0] * c + points[:, 1] * s + x, -points[:, 0] * s + points[:, 1] * c + y])


def read_board(path: Path) -> list:
    text = path.read_text(errors="replace")
    if not text.lstrip().startswith("(kicad_pcb"):
        raise InputError(f"{path}: not a KiCad board (a .kicad_pcb file starts with '(kicad_pcb')")
    import sexpdata

    try:
        return sexpdata.loads(text)
    except (sexpdata.ExpectClosingBracket, sexpdata.ExpectNothing, sexpdata.ExpectSExp) as e:
        raise InputError(f"{path}: cannot read the KiCad board: {e}") from None


def kicad_loops(path: Path, tolerance: float) -> list[Ring]:
    """The closed loops of a board's Edge.Cuts layer, mm, y up."""
    from .importers import chain_loops   # the loop chaining every importer shares

    board = read_board(path)
    where = str(path)
    closed: list[np.ndarray] = []
    pieces: list[np.ndarray] = []
    graphics = [(n, None) for n in board[1:] if _head(n) in BOARD_GRAPHICS]
    for fp in (n for n in board[1:] if _head(n) in FOOTPRINTS):
        graphics += [(n, _child(fp, "at")) for n in fp[1:] if _head(n) in FOOTPRINT_GRAPHICS]
    for node, at in graphics:
        if not _on_edge(node):
            continue
        try:
            pts, is_closed = _shape(node, tolerance, where)
        except (ValueError, TypeError, IndexError) as e:   # a number that is not one, points missing
            raise InputError(f"{where}: a malformed {_head(node)}: {e}") from None
        pts = _placed(pts, at)
        if len(pts) >= 2:
            (closed if is_closed else pieces).append(pts)
    if not closed and not pieces:
        raise InputError(f"{where}: no board outline: nothing is drawn on the {EDGE_LAYER} layer")
    loops = closed + (chain_loops(pieces, where) if pieces else [])
    return [np.column_stack([r[:, 0], -r[:, 1]]) for r in loops]
