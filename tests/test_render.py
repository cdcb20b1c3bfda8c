"""The layout preview SVG: the title stays inside the drawing, however narrow the layout."""

import re

import numpy as np
import pytest

from hybridnest import load_instance
from hybridnest.layout import Layout
from hybridnest.render import layout_svg

GLYPH_EM = 0.62   # the widest average glyph of the sans-serif fonts the title meets


@pytest.mark.parametrize("copies,step", [(6, (0.0, 12.0)), (6, (12.0, 0.0))])
def test_title_fits_the_drawing(copies, step):
    inst = load_instance({"name": "column", "units": "mm",
                          "items": [{"outline": [[0, 0], [10, 0], [10, 10], [0, 10]], "quantity": copies}]})
    layout = Layout(np.zeros(copies), np.arange(copies)[:, None] * np.array(step))
    svg = layout_svg(inst, layout)
    x, _, width, _ = map(float, re.search(r'viewBox="([^"]+)"', svg).group(1).split())
    text = re.search(r'<text x="([^"]+)"[^>]*font-size="([^"]+)"[^>]*>([^<]+)</text>', svg)
    left, font, title = float(text.group(1)), float(text.group(2)), text.group(3)
    assert left + GLYPH_EM * font * len(title) <= x + width * (1 + 1e-5)   # the font size has 6 digits
    assert font > 0.01 * width   # still legible
