"""A layout: one pose (rotation in degrees, translation) per copy of the instance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import BOX_MEMO
from .geometry import convex_hull, min_area_rect_angle, rotate, rotation_matrix
from .instance import Instance
from .panel import panel_cost, panel_size


@dataclass
class Layout:
    rotation: np.ndarray      # (n,) degrees, CCW about the input origin
    translation: np.ndarray   # (n, 2), applied after the rotation

    def copy(self) -> "Layout":
        return Layout(self.rotation.copy(), self.translation.copy())

    def moved(self, c: int, rotation: float, translation: np.ndarray) -> "Layout":
        """A copy of the layout with copy c at the given pose."""
        out = self.copy()
        out.rotation[c], out.translation[c] = rotation, translation
        return out

    def key(self) -> bytes:
        return np.round(np.concatenate([self.rotation, self.translation.ravel()]), 9).tobytes()


def placed_rings(inst: Instance, layout: Layout, c: int) -> list[np.ndarray]:
    """The rings of copy c as placed (true outline, not the collision shape)."""
    it = inst.items[inst.copies[c]]
    return [rotate(r, float(layout.rotation[c])) + layout.translation[c] for r in it.rings]


def rotated_box(inst: Instance, k: int, rotation: float) -> np.ndarray:
    """[xmin, ymin, xmax, ymax] of item k's outline turned by `rotation`, untranslated
    (read-only: memoized, every layout's box is made of these)."""
    memo = inst.box_memo
    box = memo.get((k, rotation))
    if box is None:
        if len(memo) >= BOX_MEMO:
            memo.clear()
        r = rotate(inst.items[k].outline, rotation)
        box = memo[(k, rotation)] = np.array([*r.min(0), *r.max(0)])
        box.flags.writeable = False
    return box


def copy_boxes(inst: Instance, layout: Layout) -> np.ndarray:
    """(n, 4) boxes [xmin, ymin, xmax, ymax] of the placed outlines."""
    boxes = np.array([rotated_box(inst, k, float(r)) for k, r in zip(inst.copies, layout.rotation)])
    boxes[:, :2] += layout.translation
    boxes[:, 2:] += layout.translation
    return boxes


def bounding_box(inst: Instance, layout: Layout) -> np.ndarray:
    b = copy_boxes(inst, layout)
    return np.array([b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()])


def panel_dims(inst: Instance, layout: Layout) -> tuple[float, float]:
    """The panel around the layout (hybridnest.panel): its box grown by the margin, padded to
    the minimum sizes; in strip mode the fixed height."""
    x0, y0, x1, y1 = bounding_box(inst, layout)
    pw, ph = panel_size(inst.panel, inst.margin, x1 - x0, y1 - y0)
    return float(pw), float(ph)


def layout_cost(inst: Instance, layout: Layout) -> float:
    """What the search minimizes: the panel area (inf when the layout does not fit the panel)."""
    x0, y0, x1, y1 = bounding_box(inst, layout)
    return float(panel_cost(inst.panel, inst.margin, x1 - x0, y1 - y0, inst.length_scale))


def occupancy(inst: Instance, layout: Layout) -> float:
    pw, ph = panel_dims(inst, layout)
    return inst.total_area / max(pw * ph, 1e-300)


def rotated_whole(inst: Instance, layout: Layout, degrees: float) -> Layout:
    """The layout turned as a rigid body about the origin."""
    m = rotation_matrix(degrees)
    return Layout((layout.rotation + degrees) % 360.0, layout.translation @ m.T)


def layout_hull(inst: Instance, layout: Layout) -> np.ndarray:
    """The convex hull of the placed outlines: every copy's item hull turned and moved at once
    (vectorized per item, for 100,000 copies as for 4)."""
    pts = []
    for k, hull in enumerate(inst.item_hulls):
        cs = np.flatnonzero(inst.copies_array == k)
        turn = np.radians(layout.rotation[cs])[:, None]
        cos, sin = np.cos(turn), np.sin(turn)
        x = cos * hull[:, 0] - sin * hull[:, 1] + layout.translation[cs, :1]
        y = sin * hull[:, 0] + cos * hull[:, 1] + layout.translation[cs, 1:]
        pts.append(np.column_stack([x.ravel(), y.ravel()]))
    return convex_hull(np.vstack(pts))


def best_whole_rotation(inst: Instance, layout: Layout) -> Layout:
    """Turn the whole layout to (near) its minimum-area enclosing rectangle (rotating calipers on
    the hull of all outlines), snapped to the rotation grid, when every item rotates freely.
    Returns the input when no grid angle improves it. A turn's cost is read off the turned hull:
    its box is the turned layout's."""
    if not inst.free_rotation() or inst.panel.height is not None:   # strip mode: never turned
        return layout
    hull = layout_hull(inst, layout)

    def turned_cost(degrees: float) -> float:
        w, h = np.ptp(rotate(hull, degrees), axis=0)
        return float(panel_cost(inst.panel, inst.margin, w, h, inst.length_scale))

    step = 360.0 / inst.rotation_bins
    target = min_area_rect_angle(hull)
    best, best_cost = 0.0, turned_cost(0.0)
    for quarter in (0.0, 90.0, 180.0, 270.0):
        base = round((target + quarter) / step) * step
        for d in (-step, 0.0, step):
            cost = turned_cost(base + d)
            if cost < best_cost * (1 - 1e-12):
                best, best_cost = base + d, cost
    return layout if best == 0.0 else rotated_whole(inst, layout, best)


def normalized(inst: Instance, layout: Layout) -> Layout:
    """The same layout translated so its bounding box starts at (0, 0)."""
    x0, y0, _, _ = bounding_box(inst, layout)
    return Layout(layout.rotation.copy(), layout.translation - np.array([x0, y0]))
