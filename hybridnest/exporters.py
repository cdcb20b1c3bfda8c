"""A solved layout for CAD and assembly: DXF (one layer per board, the panel rectangle, optional
rails), SVG in physical units, and a placement table (CSV) for CAM, pick-and-place or KiKit.

Placement convention (DESIGN §2): a copy is its item's outline, as written in the instance,
rotated `rotation` degrees counter-clockwise about the item's own origin (0, 0) and then moved by
(x, y). The panel's lower-left corner is at (0, 0).
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

from .errors import InputError
from .layout import bounding_box, placed_rings
from .render import layout_svg
from .solution import Solution, write_atomic

DXF_INSUNITS = {"mm": 4, "cm": 5, "m": 6, "in": 1, "inch": 1, "mil": 9}


def layer_name(item_id: str) -> str:
    """A DXF layer name for a board (DXF forbids <>/\\":;?*|=' in names)."""
    return "BOARD_" + re.sub(r"[<>/\\\":;?*|=',\s]", "_", item_id)


def layout_dxf(sol: Solution, rails: float = 0.0) -> str:
    """DXF text: every copy's outline and holes as closed polylines on its board's layer, the
    layout's bounding rectangle on PANEL, and `rails` wide strips above and below it on RAILS."""
    import ezdxf

    inst, layout = sol.instance, sol.layout
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = DXF_INSUNITS.get(inst.units.lower(), 0)
    msp = doc.modelspace()
    for k, item in enumerate(inst.items):
        doc.layers.add(layer_name(item.id), color=1 + k % 254)
    doc.layers.add("PANEL", color=7)
    for c, k in enumerate(inst.copies):
        for ring in placed_rings(inst, layout, c):
            msp.add_lwpolyline(ring.tolist(), close=True, dxfattribs={"layer": layer_name(inst.items[k].id)})
    x0, y0, x1, y1 = bounding_box(inst, layout)
    msp.add_lwpolyline([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], close=True, dxfattribs={"layer": "PANEL"})
    if rails > 0:
        doc.layers.add("RAILS", color=8)
        for ya, yb in ((y0 - rails, y0), (y1, y1 + rails)):
            msp.add_lwpolyline([(x0, ya), (x1, ya), (x1, yb), (x0, yb)], close=True, dxfattribs={"layer": "RAILS"})
    buf = io.StringIO()
    doc.write(buf)
    return buf.getvalue()


def placement_csv(sol: Solution) -> str:
    """item, copy, x, y, rotation (degrees CCW about the item's origin, then moved by x, y)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["item", "copy", "x", "y", "rotation"])
    seen: dict[str, int] = {}
    for p in sol.placements:
        seen[p["item"]] = seen.get(p["item"], 0) + 1
        w.writerow([p["item"], seen[p["item"]], f"{p['translation'][0]:.6f}", f"{p['translation'][1]:.6f}",
                    f"{p['rotation']:.6f}"])
    return buf.getvalue()


def export(sol: Solution, out: str | Path, rails: float = 0.0) -> Path:
    out = Path(out)
    ext = out.suffix.lower()
    if rails < 0:
        raise InputError("--rails: must be >= 0")
    if ext == ".dxf":
        data = layout_dxf(sol, rails)
    elif ext == ".svg":
        data = layout_svg(sol.instance, sol.layout, physical=True)
    elif ext == ".csv":
        data = placement_csv(sol)
    else:
        raise InputError(f"{out}: unknown export format {ext!r} (.dxf, .svg, .csv)")
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, data)
    return out
