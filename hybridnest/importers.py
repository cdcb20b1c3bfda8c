"""Board outlines from CAD files: DXF, SVG, GeoJSON, WKT and KiCad boards (panelization; the
KiCad reader is hybridnest/kicad.py).

Every source becomes closed loops in millimetres. The loop of largest area is a board's outline
and the loops inside it are its holes; loops outside every outline are further boards, which
are an error unless `split` asks for one item per board. Curves (arcs, bulges, circles,
ellipses, splines, Béziers) are flattened so that no point of the curve is farther than
`tolerance` from the polyline.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import shapely

from .errors import InputError, read_text
from .geometry import Ring, oriented, signed_area

DEFAULT_TOLERANCE = 0.01        # mm, curve flattening
JOIN_TOLERANCE = 1e-3           # mm: chain ends closer than this are one point
SVG_PX_MM = 25.4 / 96.0         # CSS pixel
# DXF $INSUNITS -> millimetres (0: unitless, read as mm)
DXF_UNITS_MM = {0: 1.0, 1: 25.4, 2: 304.8, 3: 1_609_344.0, 4: 1.0, 5: 10.0, 6: 1000.0, 7: 1e6,
                8: 2.54e-5, 9: 0.0254, 10: 914.4, 11: 1e-7, 12: 1e-6, 13: 1e-3, 14: 100.0}


def _fmt(p) -> str:
    return f"({p[0]:.6g}, {p[1]:.6g})"


def chain_loops(pieces: list[np.ndarray], where: str, join: float = JOIN_TOLERANCE) -> list[Ring]:
    """Join open polylines end to end into closed loops; an end that meets nothing is an error
    that says where the gap is."""
    cells: dict[tuple[int, int], list[tuple[int, int]]] = {}

    def cell(p):
        return int(math.floor(p[0] / join)), int(math.floor(p[1] / join))

    for k, piece in enumerate(pieces):
        for end in (0, 1):
            cells.setdefault(cell(piece[-end]), []).append((k, end))
    used = [False] * len(pieces)

    def partner(p, exclude: int):
        cx, cy = cell(p)
        best = None
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for k, end in cells.get((cx + dx, cy + dy), ()):
                    if used[k] or k == exclude:
                        continue
                    d = float(np.hypot(*(pieces[k][-end] - p)))
                    if d <= join and (best is None or d < best[2]):
                        best = (k, end, d)
        return best

    loops = []
    for k0 in range(len(pieces)):
        if used[k0]:
            continue
        used[k0] = True
        chain = [pieces[k0]]
        start, tip = pieces[k0][0], pieces[k0][-1]
        while np.hypot(*(tip - start)) > join:
            nxt = partner(tip, -1)
            if nxt is None:
                free = [pieces[k][e] for k in range(len(pieces)) if not used[k] for e in (0, -1)]
                gap = min((float(np.hypot(*(q - tip))) for q in free), default=float(np.hypot(*(start - tip))))
                raise InputError(f"{where}: open outline: the chain from {_fmt(start)} ends at {_fmt(tip)} "
                                 f"(gap of {gap:.6g} mm to the nearest loose end)")
            k, end, _ = nxt
            used[k] = True
            seg = pieces[k] if end == 0 else pieces[k][::-1]
            chain.append(seg[1:])
            tip = seg[-1]
        ring = np.vstack(chain)
        loops.append(ring[:-1] if np.hypot(*(ring[-1] - ring[0])) <= join else ring)
    return loops


def boards(loops: list[Ring], where: str, split: bool) -> list[tuple[Ring, list[Ring]]]:
    """Group loops into boards: (outline CCW, holes CW). Loops inside a board's outline (and not
    inside one of its holes) are its holes; a loop inside a hole is another board."""
    polys = []
    for ring in loops:
        ring = np.asarray(ring, dtype=np.float64)
        if len(ring) >= 3 and abs(signed_area(ring)) > 0:
            polys.append((abs(signed_area(ring)), ring, shapely.Polygon(ring)))
    polys.sort(key=lambda t: -t[0])
    found: list[tuple[Ring, list[Ring], shapely.Polygon, list[shapely.Polygon]]] = []
    for _, ring, poly in polys:
        point = poly.representative_point()
        owner = None
        for b in found:
            if b[2].contains(point) and not any(h.contains(point) for h in b[3]):
                owner = b
                break
        if owner is None:
            found.append((oriented(ring, ccw=True), [], poly, []))
        else:
            owner[1].append(oriented(ring, ccw=False))
            owner[3].append(poly)
    if not found:
        raise InputError(f"{where}: no closed outline found")
    if len(found) > 1 and not split:
        raise InputError(f"{where}: {len(found)} disjoint outlines; import them as separate items with --split")
    return [(o, h) for o, h, _, _ in found]


def _sort_polyline(pts: np.ndarray, is_closed: bool, closed: list, pieces: list) -> None:
    """A flattened polyline is a loop (closed, or ending where it starts) or a piece of a chain."""
    meets = np.hypot(*(pts[-1] - pts[0])) <= JOIN_TOLERANCE
    if is_closed or meets:
        closed.append(pts[:-1] if meets else pts)
    else:
        pieces.append(pts)


# -- DXF -----------------------------------------------------------------------------------
def dxf_loops(path: Path, tolerance: float) -> list[Ring]:
    import ezdxf
    from ezdxf import path as dxf_path

    try:
        doc = ezdxf.readfile(str(path))
    except (OSError, ezdxf.DXFError) as e:
        raise InputError(f"{path}: cannot read DXF: {e}") from None
    scale = DXF_UNITS_MM.get(int(doc.header.get("$INSUNITS", 0)), 1.0)
    closed, pieces = [], []
    kinds = {"LWPOLYLINE", "POLYLINE", "LINE", "ARC", "CIRCLE", "ELLIPSE", "SPLINE"}
    for e in doc.modelspace():
        kind = e.dxftype()
        if kind not in kinds:
            continue
        p = dxf_path.make_path(e)
        pts = np.array([(v.x, v.y) for v in p.flattening(tolerance / scale)], dtype=np.float64) * scale
        if len(pts) < 2:
            continue
        is_closed = kind in ("CIRCLE",) or (kind in ("LWPOLYLINE", "POLYLINE") and e.is_closed) or \
            (kind == "SPLINE" and e.closed)
        _sort_polyline(pts, is_closed, closed, pieces)
    return closed + (chain_loops(pieces, str(path)) if pieces else [])


# -- SVG -----------------------------------------------------------------------------------
def svg_loops(path: Path, tolerance: float) -> list[Ring]:
    import svgelements as se

    try:
        svg = se.SVG.parse(str(path), reify=True, ppi=96.0)
    except (OSError, ValueError, SyntaxError) as e:
        raise InputError(f"{path}: cannot read SVG: {e}") from None
    closed, pieces = [], []
    tol_px = tolerance / SVG_PX_MM
    for el in svg.elements():
        if not isinstance(el, se.Shape) or isinstance(el, se.SVGText):
            continue
        for sub in se.Path(el).as_subpaths():
            pts, is_closed = [], False
            for seg in sub:
                if isinstance(seg, se.Move):
                    pts.append((seg.end.x, seg.end.y))
                elif isinstance(seg, se.Close):
                    is_closed = True
                elif isinstance(seg, se.Line):
                    pts.append((seg.end.x, seg.end.y))
                elif seg.start is not None and seg.end is not None:
                    n = max(2, int(math.ceil(math.sqrt(seg.length(error=1e-4) / max(tol_px, 1e-9)))) + 1)
                    for q in seg.npoint(np.linspace(0, 1, n)[1:]):
                        pts.append((q[0], q[1]))
            ring = np.array(pts, dtype=np.float64) * SVG_PX_MM
            if len(ring) < 2:
                continue
            ring[:, 1] = -ring[:, 1]   # SVG's y points down
            _sort_polyline(ring, is_closed, closed, pieces)
    return closed + (chain_loops(pieces, str(path)) if pieces else [])


# -- GeoJSON / WKT -------------------------------------------------------------------------
def shapely_loops(path: Path) -> list[Ring]:
    text = read_text(path)
    try:
        if path.suffix.lower() in (".geojson", ".json"):
            doc = json.loads(text)
            feats = doc["features"] if doc.get("type") == "FeatureCollection" else [doc]
            geoms = [shapely.geometry.shape(f.get("geometry", f)) for f in feats]
        else:
            geoms = [shapely.from_wkt(text.strip())]
    except (json.JSONDecodeError, KeyError, TypeError, AttributeError, shapely.errors.ShapelyError) as e:
        raise InputError(f"{path}: cannot read the geometry: {e}") from None
    loops = []
    for g in geoms:
        for poly in getattr(g, "geoms", [g]):
            if poly.geom_type != "Polygon":
                raise InputError(f"{path}: expected polygons, found a {poly.geom_type}")
            loops.append(np.asarray(poly.exterior.coords)[:-1])
            loops += [np.asarray(r.coords)[:-1] for r in poly.interiors]
    return loops


def import_file(path: str | Path, tolerance: float = DEFAULT_TOLERANCE, split: bool = False) -> list[tuple[Ring, list[Ring]]]:
    """The boards of one file as (outline, holes), millimetres."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if tolerance <= 0:
        raise InputError("--tolerance: must be positive")
    ext = path.suffix.lower()
    if ext == ".dxf":
        loops = dxf_loops(path, tolerance)
    elif ext == ".svg":
        loops = svg_loops(path, tolerance)
    elif ext in (".geojson", ".json", ".wkt", ".txt"):
        loops = shapely_loops(path)
    elif ext == ".kicad_pcb":
        from .kicad import kicad_loops

        loops = kicad_loops(path, tolerance)
    else:
        raise InputError(f"{path}: unknown format {ext!r} (DXF, SVG, GeoJSON, WKT, .kicad_pcb)")
    return boards(loops, str(path), split)


def import_kit(paths: list[str], quantity: int = 1, spacing: float = 0.0, tolerance: float = DEFAULT_TOLERANCE,
               split: bool = False, name: str = "kit") -> dict:
    """A native instance document (DESIGN §2) with one item per board found."""
    if quantity < 1:
        raise InputError("--quantity: must be >= 1")
    if spacing < 0 or not math.isfinite(spacing):
        raise InputError("--spacing: must be >= 0")
    items = []
    for p in paths:
        found = import_file(p, tolerance, split)
        for k, (outline, holes) in enumerate(found):
            item_id = Path(p).stem + (f"_{k + 1}" if len(found) > 1 else "")
            item = {"id": item_id, "outline": np.round(outline, 6).tolist(), "quantity": quantity}
            if holes:
                item["holes"] = [np.round(h, 6).tolist() for h in holes]
            items.append(item)
    ids = [it["id"] for it in items]
    if len(set(ids)) != len(ids):
        raise InputError("two input files have the same name; item ids must be unique")
    return {"name": name, "units": "mm", "spacing": spacing, "items": items}
