"""One search worker: population search by learning-to-improve episodes (DESIGN §6).

Each episode starts from the elite buffer (the seed: 30 % of starts) or from a random
constructive layout, then applies relocate and ruin-and-recreate moves, accepting those that do
not enlarge the bounding box. Episode results feed the elite buffer. Stops at the deadline, after a fixed number
of moves (deterministic runs), or when told to.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from hybridnest.constants import DEBUG_CHECKS
from hybridnest.construct import construct
from hybridnest.instance import Instance
from hybridnest.layout import Layout, layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import layout_problems

from .config import SearchConfig
from .elite_buffer import EliteBuffer
from .proposals import RotationProposal, relocate, ruin_and_recreate


@dataclass
class WorkerResult:
    occupancy: float
    layout: Layout
    moves: int = 0
    episodes: int = 0
    nfps: int = 0
    time_to_best_s: float = 0.0
    wall_s: float = 0.0
    elites: list = field(default_factory=list)


@dataclass
class Hooks:
    """How a worker talks to the world: `should_stop()` polled every move; `on_tick(result)`
    called about every `SearchConfig.share_every_s`, returning elites from other workers."""
    should_stop: Callable[[], bool] = lambda: False
    on_tick: Callable[[WorkerResult], list] = lambda r: []


def run_worker(inst: Instance, seed: int, worker: int, budget_s: float | None, moves: int | None,
               cfg: SearchConfig, warm: Layout | None = None, hooks: Hooks | None = None) -> WorkerResult:
    hooks = hooks or Hooks()
    t0 = time.perf_counter()
    deadline = None if budget_s is None else t0 + budget_s
    rng = np.random.default_rng([seed, worker])
    cache = NFPCache(inst)
    rotations = RotationProposal(inst, cfg)
    elite = EliteBuffer(cfg.elite_fraction, cfg.elite_min)
    total = inst.total_area
    res = WorkerResult(0.0, None)  # type: ignore[arg-type]
    if warm is not None:
        for c, k in enumerate(inst.copies):
            if float(warm.rotation[c]) not in rotations.used[k]:
                rotations.used[k].append(float(warm.rotation[c]))
        elite.add(total / layout_cost(inst, warm), warm)
        res.occupancy, res.layout = total / layout_cost(inst, warm), warm.copy()
    next_tick = t0 + cfg.share_every_s

    def out_of_budget() -> bool:
        if moves is not None and res.moves >= moves:
            return True
        return (deadline is not None and time.perf_counter() >= deadline) or hooks.should_stop()

    while not out_of_budget():
        if len(elite) and rng.random() < cfg.elite_rate or (res.episodes == 0 and len(elite)):
            layout = elite.sample(rng)
        else:
            layout = construct(inst, cache, rotations.draw, rng)
        cost = layout_cost(inst, layout)
        best_cost, best_layout = cost, layout
        for _ in range(cfg.episode_moves):
            if out_of_budget():
                break
            if moves is None:  # time-based runs only: a fixed move count must not depend on timing
                rotations.explore = cache.compute_s <= cfg.nfp_time_share * (time.perf_counter() - t0)
            move = ruin_and_recreate if rng.random() < cfg.ruin_rate else relocate
            step = move(inst, cache, rotations, layout, cost, cfg, rng)
            res.moves += 1
            if step is not None:
                layout, cost = step
                if DEBUG_CHECKS:
                    problems = layout_problems(inst, layout)
                    assert not problems, f"{move.__name__} made an invalid layout: {problems[0]}"
                    assert abs(cost - layout_cost(inst, layout)) <= 1e-9 * cost, "stale panel cost"
                if cost < best_cost * (1 - 1e-12):
                    best_cost, best_layout = cost, layout
            if total / best_cost > res.occupancy * (1 + 1e-12):
                res.occupancy, res.layout = total / best_cost, best_layout.copy()
                res.time_to_best_s = time.perf_counter() - t0
            now = time.perf_counter()
            if now >= next_tick:
                next_tick = now + cfg.share_every_s
                res.nfps, res.wall_s, res.elites = cache.computed, now - t0, elite.entries()[:4]
                for occ, lay in hooks.on_tick(res):
                    elite.add(occ, lay)
        res.episodes += 1
        elite.add(total / best_cost, best_layout)
    if res.layout is None:  # stopped before any move: a constructive layout still answers
        res.layout = construct(inst, cache, rotations.draw, rng)
        res.occupancy = total / layout_cost(inst, res.layout)
    res.nfps, res.wall_s, res.elites = cache.computed, time.perf_counter() - t0, elite.entries()[:4]
    return res
