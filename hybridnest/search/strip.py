"""Strip exploration: sparrow's exploration phase (Gardeyn & Wauters, arXiv 2509.13329,
Algorithm 12; `JeroenGar/sparrow` src/optimizer/explore.rs) as the compression step of strip
mode's episodes (DESIGN §6).

`compress` takes one slice out of the box and forgets a separation that fails. A strip explorer
keeps a trajectory instead: it separates its layout inside the strip of its target length; on
success the layout is the episode's new best and the target shrinks by SHRINK_STEP (the copies
beyond a random cut move in), doubled after each success in a row (SHRINK_DOUBLINGS; a doubled
cut that fails goes back to the last feasible layout for a plain one); on failure the layout of
least overlap joins a pool of infeasible ones (least overlap first), and the next attempt starts
from one drawn from the pool, better ones likelier (|N(0, POOL_STDDEV)| of the pool's length),
after two large copies swap places (the disruption). Each attempt is one step of the episode,
so relocations and the episode's patience still apply; an explorer restarts from the episode's
layout when a relocation beat it.
In the search's final phase the explorer compresses as sparrow's compression phase does: steps
shrinking from 0.05 % to 0.001 % of the length over the phase, and a failure goes back to the
last feasible layout for another cut instead of disrupting.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from hybridnest.instance import Instance
from hybridnest.layout import Layout, copy_boxes, layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import layout_problems

from .config import SearchConfig
from .proposals import RotationProposal
from .separator import least_overlap, swap_large

SHRINK_STEP = 0.001   # sparrow's exploration shrink step: the target length's share cut per success ...
SHRINK_DOUBLINGS = 5  # ... doubled after each success in a row, up to 2^this (a sparse start, a lattice's
                      # shelves or a greedy fill, climbs in tens of steps, not hundreds); a doubled cut that
                      # fails is taken back for a plain one, not pooled
COMPRESSION_STEPS = (5e-4, 1e-5)   # sparrow's compression phase: first and last shrink step
POOL_STDDEV = 0.25    # sparrow's: how strongly a restart favours the pool's least overlap


@dataclass
class StripExplorer:
    layout: Layout           # where the next attempt starts (it may overlap)
    length: float            # the strip's target length
    cost: float              # the panel cost of the last feasible layout it started from or found
    feasible: Layout         # that layout ...
    feasible_length: float   # ... and its length
    shrink: bool = True      # the next attempt first shrinks the target (after a success) ...
    streak: int = 0          # ... by SHRINK_STEP doubled this many times (the successes in a row before it)
    pool: list = field(default_factory=list)   # (overlap, n, layout), least overlap first

    @classmethod
    def starting(cls, inst: Instance, layout: Layout, cost: float) -> "StripExplorer":
        boxes = copy_boxes(inst, layout)
        length = float(boxes[:, 2].max() - boxes[:, 0].min())
        return cls(layout.copy(), length, cost, layout.copy(), length)


def compression_step(progress: float) -> float:
    """The shrink step `progress` (0 to 1) through the final phase: log-linear between the
    first and last of COMPRESSION_STEPS."""
    first, last = COMPRESSION_STEPS
    return first * (last / first) ** min(max(progress, 0.0), 1.0)


def explore_strip(inst: Instance, cache: NFPCache, rotations: RotationProposal, ex: StripExplorer,
                  rng: np.random.Generator, should_stop: Callable[[], bool],
                  rounds: int = SearchConfig.strip_rounds,
                  step: float = SHRINK_STEP, disrupt: bool = True) -> tuple[tuple[Layout, float] | None, int]:
    """One attempt of the explorer `ex` (updated in place), shrinking by `step` of the length
    after a success (while exploring, doubled after each success in a row), its separator
    striking after `rounds` rounds without progress (sparrow: 200, at Rust's speed); a failure
    is pooled and disrupted, or, after a doubled cut or with `disrupt` False (the compression
    phase), dropped for another cut from the last feasible layout. Returns ((layout,
    panel cost) when it separated at a length below its last feasible one, else None; copy moves
    made, 0 when a copy fits the strip at no rotation, so the explorer is done)."""
    layout = ex.layout.copy()
    boxes = copy_boxes(inst, layout)
    x0, y0 = boxes[:, 0].min(), boxes[:, 1].min()
    doublings = min(ex.streak, SHRINK_DOUBLINGS) if disrupt and ex.shrink else 0
    if ex.shrink:
        delta = step * ex.length * 2 ** doublings
        cut = x0 + rng.random() * ex.length
        layout.translation[(boxes[:, 0] + boxes[:, 2]) / 2 > cut, 0] -= delta
        ex.length -= delta
        ex.shrink = False
    strip = np.array([x0, y0, x0 + ex.length, y0 + inst.panel.room(inst.margin)[1]])
    least, overlap, moves = least_overlap(inst, cache, rotations, layout, strip, rng, should_stop, rounds)
    if least is None:
        return None, 0
    if overlap <= 0 and not layout_problems(inst, least):
        cost = layout_cost(inst, least)
        ex.layout, ex.pool, ex.shrink, ex.streak = least, [], True, ex.streak + 1
        ex.feasible, ex.feasible_length = least, ex.length
        if cost < ex.cost * (1 - 1e-12):
            ex.cost = cost
            return (least, cost), max(moves, 1)
        return None, max(moves, 1)
    ex.streak = 0
    if not disrupt or doublings:   # back to the last feasible layout, for a plain cut
        ex.layout, ex.length, ex.shrink = ex.feasible.copy(), ex.feasible_length, True
        return None, max(moves, 1)
    bisect.insort(ex.pool, (overlap, len(ex.pool), least))   # n: ties never compare layouts
    pick = int(min(abs(rng.normal(0.0, POOL_STDDEV)), 0.999) * len(ex.pool))
    ex.layout = ex.pool[pick][2].copy()
    swap_large(inst, ex.layout, copy_boxes(inst, ex.layout), rng)
    return None, max(moves, 1)
