"""The panel a layout must fit, and what a layout costs (panelization constraints).

  - `Panel.min_* / max_*`: the conveyor range. The panel is the layout's bounding box grown by
    `margin` on every side (rails, frame), padded up to the minimum sizes; it must not exceed the
    maximum sizes. Width runs along x.
  - `Panel.height` (strip mode, ESICUP / sparrow): the panel height is fixed; only the width is
    minimized, and the layout is never turned as a whole.
The search minimizes the panel area (in strip mode: its width); occupancy = item area / panel
area. Without constraints the panel is the bounding box and the cost its area.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FIT_TOLERANCE = 1e-9   # relative slack on the maximum sizes (float round-off)


@dataclass(frozen=True)
class Panel:
    min_width: float = 0.0
    max_width: float = math.inf
    min_height: float = 0.0
    max_height: float = math.inf
    height: float | None = None        # strip mode

    @property
    def bounded(self) -> bool:
        return self.height is not None or math.isfinite(self.max_width) or math.isfinite(self.max_height)

    def room(self, margin: float) -> tuple[float, float]:
        """The largest layout bounding box (width, height) the panel admits."""
        if self.height is not None:
            return math.inf, self.height - 2 * margin
        return self.max_width - 2 * margin, self.max_height - 2 * margin


def panel_size(panel: Panel, margin: float, w, h):
    """Panel width and height for a layout box w x h (numbers or arrays)."""
    if panel.height is not None:
        return w + 2 * margin, np.full_like(np.asarray(w, dtype=float), panel.height) if np.ndim(w) else panel.height
    return np.maximum(w + 2 * margin, panel.min_width), np.maximum(h + 2 * margin, panel.min_height)


def fits(panel: Panel, margin: float, w, h, scale: float = 1.0):
    """Does a layout box w x h fit the panel? `scale`: the length scale of the slack."""
    rw, rh = panel.room(margin)
    slack = FIT_TOLERANCE * scale
    return (np.asarray(w) <= rw + slack) & (np.asarray(h) <= rh + slack)


def panel_cost(panel: Panel, margin: float, w, h, scale: float = 1.0):
    """What the search minimizes: the panel area, inf where the box does not fit."""
    pw, ph = panel_size(panel, margin, w, h)
    return np.where(fits(panel, margin, w, h, scale), pw * ph, np.inf)
