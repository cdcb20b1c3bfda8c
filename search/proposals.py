"""Geometric proposals: constructive starts and relocate moves on ∂F (DESIGN §6).

A relocate move is one learning-to-improve action (seed §CORL): pick a copy, pick a rotation,
put the copy at the point of ∂F(i, θ) with the least bounding-box area.
"""

from __future__ import annotations

import numpy as np

from hybridnest.forbidden import best_placement
from hybridnest.instance import Instance
from hybridnest.layout import Layout, copy_boxes
from hybridnest.nfp_cache import NFPCache

from .config import SearchConfig


class RotationProposal:
    """Draws rotations for an item, preferring angles whose NFPs are already cached: a cold angle
    costs one NFP per other item, a warm one nothing."""

    def __init__(self, inst: Instance, cfg: SearchConfig):
        self.inst, self.cfg = inst, cfg
        self.allowed = [inst.allowed_rotations(k) for k in range(len(inst.items))]
        self.used: list[list[float]] = [[] for _ in inst.items]

    def draw(self, k: int, current: float | None, rng: np.random.Generator) -> float:
        allowed, cfg = self.allowed[k], self.cfg
        u = rng.random()
        if current is not None and u < cfg.keep_rotation:
            return current
        u -= cfg.keep_rotation
        if current is not None and u < cfg.nudge_rotation and len(allowed) > 1:
            i = int(np.argmin(np.abs((allowed - current + 180.0) % 360.0 - 180.0)))
            step = int(rng.integers(1, cfg.nudge_bins + 1)) * (1 if rng.random() < 0.5 else -1)
            return float(allowed[(i + step) % len(allowed)])
        u -= cfg.nudge_rotation
        if self.used[k] and u < cfg.cached_rotation:
            return self.used[k][int(rng.integers(len(self.used[k])))]
        return self.fresh(k, rng)

    def fresh(self, k: int, rng: np.random.Generator) -> float:
        a = float(self.allowed[k][int(rng.integers(len(self.allowed[k])))])
        if a not in self.used[k]:
            self.used[k].append(a)
        return a


def construct(inst: Instance, cache: NFPCache, rotations: RotationProposal,
              rng: np.random.Generator) -> Layout:
    """Random order and rotations; each copy goes to the least-box point of ∂F."""
    n = len(inst.copies)
    layout = Layout(np.zeros(n), np.zeros((n, 2)))
    present = np.zeros(n, bool)
    for c in rng.permutation(n):
        k = inst.copies[c]
        for _ in range(8):
            rot = rotations.draw(k, None, rng)
            p = best_placement(inst, cache, layout, int(c), rot, rng, present)
            if p is not None:
                break
        layout.rotation[c], layout.translation[c] = rot, p.translation
        present[c] = True
    return layout


def pick_copy(inst: Instance, layout: Layout, cfg: SearchConfig, rng: np.random.Generator) -> int:
    """A random copy, biased to those defining the bounding box: moving them can shrink it."""
    n = len(inst.copies)
    if rng.random() < cfg.boundary_pick:
        b = copy_boxes(inst, layout)
        edge = np.flatnonzero((b[:, 0] <= b[:, 0].min() + 1e-12) | (b[:, 1] <= b[:, 1].min() + 1e-12) |
                              (b[:, 2] >= b[:, 2].max() - 1e-12) | (b[:, 3] >= b[:, 3].max() - 1e-12))
        return int(edge[rng.integers(len(edge))])
    return int(rng.integers(n))


def relocate(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
             area: float, cfg: SearchConfig, rng: np.random.Generator) -> tuple[Layout, float] | None:
    """One move; returns the new layout and its box area when it is not worse, else None."""
    c = pick_copy(inst, layout, cfg, rng)
    rot = rotations.draw(inst.copies[c], float(layout.rotation[c]), rng)
    p = best_placement(inst, cache, layout, c, rot, rng)
    if p is None or p.area > area * (1 + 1e-12):
        return None
    out = layout.copy()
    out.rotation[c], out.translation[c] = rot, p.translation
    return out, p.area
