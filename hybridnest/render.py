"""SVG of a layout: items filled, the bounding box, W x H and occupancy in the title."""

from __future__ import annotations

import colorsys
from html import escape

from .instance import Instance
from .layout import Layout, bounding_box, occupancy, placed_rings


def _colour(k: int) -> str:
    r, g, b = colorsys.hls_to_rgb((k * 0.618034) % 1.0, 0.62, 0.55)
    return f"#{int(r * 255):02x}{int(g * 255):02x}{int(b * 255):02x}"


PHYSICAL_UNITS = {"mm", "cm", "in"}   # SVG length units a CAD tool reads as real sizes
TITLE_EM = 0.62   # the title's glyphs average up to about this many em in the usual sans-serif fonts


def layout_svg(inst: Instance, layout: Layout, px: float = 800.0, physical: bool = False) -> str:
    """`physical`: size the drawing in the instance's units (mm, cm, in) instead of pixels."""
    x0, y0, x1, y1 = bounding_box(inst, layout)
    w, h = x1 - x0, y1 - y0
    pad = 0.03 * max(w, h)
    if physical and inst.units in PHYSICAL_UNITS:
        size = f'width="{w + 2 * pad:.12g}{inst.units}" height="{h + 2 * pad:.12g}{inst.units}"'
    else:
        size = f'width="{px:.0f}" height="{px * (h + 2 * pad) / (w + 2 * pad):.0f}"'

    title = f"{inst.name}: {w:.4g} x {h:.4g} {inst.units}".rstrip() + f", occupancy {occupancy(inst, layout):.2%}"
    sw = max(w, h) / 500
    font = min(pad * 0.6, (w + pad) / (TITLE_EM * len(title)))   # a narrow layout's title stays inside it
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" {size} '
           f'viewBox="{x0 - pad} {-(y1 + pad)} {w + 2 * pad} {h + 2 * pad}">',
           f"<title>{escape(title)}</title>",
           f'<text x="{x0}" y="{-(y1 + pad * 0.3)}" font-size="{font:.6g}" font-family="sans-serif">{escape(title)}</text>',
           f'<rect x="{x0}" y="{-y1}" width="{w}" height="{h}" fill="none" stroke="#444" stroke-width="{sw}" stroke-dasharray="{4 * sw}"/>']
    for c, k in enumerate(inst.copies):
        d = " ".join("M " + " L ".join(f"{x:.9g} {-y:.9g}" for x, y in ring.tolist()) + " Z"
                     for ring in placed_rings(inst, layout, c))
        out.append(f'<path d="{d}" fill="{_colour(k)}" fill-rule="evenodd" stroke="#222" '
                   f'stroke-width="{sw}"><title>{escape(inst.items[k].id)}</title></path>')
    out.append("</svg>")
    return "\n".join(out)
