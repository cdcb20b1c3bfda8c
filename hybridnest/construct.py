"""Constructive placement: copies put one by one at the least-bounding-box point of ∂F
(DESIGN §6). Shared by the search's starts and moves and by the learning environment's initial
layouts (seed §CORL: episodes start from random constructive layouts)."""

from __future__ import annotations

from typing import Callable, Iterable

import numpy as np

from .forbidden import best_placement
from .instance import Instance
from .layout import Layout
from .nfp_cache import NFPCache

# draw_rotation(item, current rotation or None, rng) -> absolute rotation in degrees
RotationDraw = Callable[[int, float | None, np.random.Generator], float]


def insert_copies(inst: Instance, cache: NFPCache, draw_rotation: RotationDraw, layout: Layout,
                  order: Iterable[int], present: np.ndarray, rng: np.random.Generator, tries: int,
                  has_rotation: bool) -> float | None:
    """Put the copies of `order` back one by one at their least-box point of ∂F (against the
    copies flagged in `present`, which grows); rotations are drawn from the copies' current ones
    when `has_rotation`. Returns the final box area, None on failure."""
    area = None
    for c in order:
        c = int(c)
        for _ in range(tries):
            rot = draw_rotation(inst.copies[c], float(layout.rotation[c]) if has_rotation else None, rng)
            p = best_placement(inst, cache, layout, c, rot, rng, present)
            if p is not None:
                break
        else:
            return None
        layout.rotation[c], layout.translation[c], area = rot, p.translation, p.area
        present[c] = True
    return area


def construct(inst: Instance, cache: NFPCache, draw_rotation: RotationDraw,
              rng: np.random.Generator) -> Layout:
    """Random order and rotations; each copy goes to the least-box point of ∂F."""
    n = len(inst.copies)
    layout = Layout(np.zeros(n), np.zeros((n, 2)))
    while insert_copies(inst, cache, draw_rotation, layout, rng.permutation(n), np.zeros(n, bool),
                        rng, 8, False) is None:
        pass
    return layout
