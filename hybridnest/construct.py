"""Constructive placement: copies put one by one at the least-bounding-box point of ∂F
(DESIGN §6). Shared by the search's starts and moves and by the learning environment's initial
layouts (seed §CORL: episodes start from random constructive layouts)."""

from __future__ import annotations

import math
from typing import Callable, Iterable

import numpy as np

from .constants import COLLISION_MARGIN
from .errors import InputError
from .forbidden import best_placement
from .instance import Instance
from .layout import Layout, layout_cost, rotated_box
from .nfp_cache import NFPCache

CONSTRUCT_ATTEMPTS = 50
SHELF_WIDTHS = 24   # row widths a least-cost shelf layout tries, geometric from one column to one row


class NoLayout(InputError):
    """The constructive heuristic found no layout that fits the panel."""


# draw_rotation(item, current rotation or None, rng) -> absolute rotation in degrees
RotationDraw = Callable[[int, float | None, np.random.Generator], float]


def insert_copies(inst: Instance, cache: NFPCache, draw_rotation: RotationDraw, layout: Layout,
                  order: Iterable[int], present: np.ndarray, rng: np.random.Generator, tries: int,
                  has_rotation: bool, aspect: float | None = None,
                  should_stop: Callable[[], bool] | None = None,
                  window: Callable[[int, float], np.ndarray | None] | None = None) -> float | None:
    """Put the copies of `order` back one by one at their least-box point of ∂F (against the
    copies flagged in `present`, which grows); rotations are drawn from the copies' current ones
    when `has_rotation`; `aspect` as for `best_placement`. Returns the final cost of the last
    placement (the panel cost without `aspect`), None on failure or when `should_stop()` said so
    before a copy. `window(copy, rotation)`: where each may go (`best_placement`)."""
    cost = None
    for c in order:
        if should_stop is not None and should_stop():
            return None
        c = int(c)
        for _ in range(tries):
            rot = draw_rotation(inst.copies[c], float(layout.rotation[c]) if has_rotation else None, rng)
            p = best_placement(inst, cache, layout, c, rot, rng, present, aspect=aspect,
                               window=None if window is None else window(c, rot))
            if p is not None:
                break
        else:
            return None
        layout.rotation[c], layout.translation[c], cost = rot, p.translation, p.cost
        present[c] = True
    return cost


def construct(inst: Instance, cache: NFPCache, draw_rotation: RotationDraw,
              rng: np.random.Generator, aspect: float | None = None,
              should_stop: Callable[[], bool] | None = None) -> Layout | None:
    """Random order and rotations; each copy goes to the least-cost point of ∂F. The plain
    least-area greedy grows strips once a kit has many copies (a copy added at the short end
    enlarges the box least), which no later move undoes; `aspect` aims the greedy at a box of
    that shape instead. None when `should_stop()` says so between two copies. Raises NoLayout
    when CONSTRUCT_ATTEMPTS orders all fail (only a tight panel bound can do that)."""
    n = len(inst.copies)
    layout = Layout(np.zeros(n), np.zeros((n, 2)))
    for _ in range(CONSTRUCT_ATTEMPTS):
        if insert_copies(inst, cache, draw_rotation, layout, rng.permutation(n), np.zeros(n, bool),
                         rng, 8, False, aspect, should_stop) is not None:
            return layout
        if should_stop is not None and should_stop():
            return None
    raise NoLayout(f"no layout of the kit within the panel bounds found in {CONSTRUCT_ATTEMPTS} attempts")


def shelf_layout(inst: Instance, rotation: np.ndarray | None = None, aspect: float | None = None) -> Layout | None:
    """A valid layout without a single no-fit polygon: each copy at `rotation` (default: its
    item's first allowed angle), their boxes in rows (tallest first, so copies of one item share
    rows), `spacing` plus the collision margin apart. The rows are about `aspect` times as wide
    as the layout is tall, else as wide as the panel allows; with `aspect` None, of
    SHELF_WIDTHS row widths from one row to one column, the one of least panel cost (with
    spacing, a single row of same-height boards often has the least area). None where nothing
    fits the panel. As the search's lattice starts (many copies of a few boards: a person's
    rows and columns) and what a search hands out when its budget ends before its first
    constructive layout."""
    if rotation is None:
        rotation = np.array([float(inst.allowed_rotations(k)[0]) for k in inst.copies])
    rotation = np.array(rotation, dtype=np.float64)
    boxes = np.array([rotated_box(inst, k, float(r)) for k, r in zip(inst.copies, rotation)])
    size = boxes[:, 2:] - boxes[:, :2]
    gap = inst.spacing + COLLISION_MARGIN * inst.length_scale
    room_w = inst.panel.room(inst.margin)[0]
    widest, one_row = float(size[:, 0].max()), float((size[:, 0] + gap).sum())
    if aspect is None:
        widths = list(np.geomspace(widest, one_row, SHELF_WIDTHS))
    else:
        widths = [max(widest, math.sqrt(float((size + gap).prod(axis=1).sum()) * aspect)), one_row]
    order = np.argsort(-size[:, 1], kind="stable")
    best, best_cost = None, math.inf
    for row_width in widths:
        translation = np.zeros((len(boxes), 2))
        x = y = row_height = 0.0
        for c in order:
            if x > 0 and x + size[c, 0] > min(row_width, room_w) * (1 + 1e-12):
                x, y, row_height = 0.0, y + row_height + gap, 0.0
            translation[c] = (x - boxes[c, 0], y - boxes[c, 1])
            x, row_height = x + size[c, 0] + gap, max(row_height, size[c, 1])
        layout = Layout(rotation, translation)
        cost = layout_cost(inst, layout)
        if cost < best_cost:
            best, best_cost = layout, cost
            if aspect is not None:   # the aimed width when it fits, else the widest rows
                break
    return best
