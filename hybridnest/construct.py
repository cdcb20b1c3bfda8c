"""Constructive placement: copies put one by one at the least-bounding-box point of ∂F
(DESIGN §6). Shared by the search's starts and moves and by the learning environment's initial
layouts (seed §CORL: episodes start from random constructive layouts)."""

from __future__ import annotations

from typing import Callable, Iterable

import numpy as np

from .errors import InputError
from .forbidden import best_placement
from .instance import Instance
from .layout import Layout
from .nfp_cache import NFPCache

CONSTRUCT_ATTEMPTS = 50


class NoLayout(InputError):
    """The constructive heuristic found no layout that fits the panel."""


# draw_rotation(item, current rotation or None, rng) -> absolute rotation in degrees
RotationDraw = Callable[[int, float | None, np.random.Generator], float]


def insert_copies(inst: Instance, cache: NFPCache, draw_rotation: RotationDraw, layout: Layout,
                  order: Iterable[int], present: np.ndarray, rng: np.random.Generator, tries: int,
                  has_rotation: bool, aspect: tuple[float, float] | None = None,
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
              rng: np.random.Generator, aspect: tuple[float, float] | None = None,
              should_stop: Callable[[], bool] | None = None) -> Layout | None:
    """Random order and rotations; each copy goes to the least-cost point of ∂F. The plain
    least-area greedy grows strips once a kit has many copies (a copy added at the short end
    enlarges the box least), which no later move undoes; `aspect` (least, most) aims it at box
    shapes of aspect ratios in that range instead (`forbidden.evaluate`): (a, a) at one shape,
    (1, a) at any no longer than a : 1. None when `should_stop()` says so between two copies.
    Raises NoLayout when CONSTRUCT_ATTEMPTS orders all fail (only a tight panel bound can do
    that)."""
    n = len(inst.copies)
    layout = Layout(np.zeros(n), np.zeros((n, 2)))
    for _ in range(CONSTRUCT_ATTEMPTS):
        if insert_copies(inst, cache, draw_rotation, layout, rng.permutation(n), np.zeros(n, bool),
                         rng, 8, False, aspect, should_stop) is not None:
            return layout
        if should_stop is not None and should_stop():
            return None
    raise NoLayout(f"no layout of the kit within the panel bounds found in {CONSTRUCT_ATTEMPTS} attempts")
