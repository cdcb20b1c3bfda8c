"""The library entry point: `from hybridnest import load_instance, solve`."""

from __future__ import annotations

import os
import tempfile
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable

from .errors import InputError
from .instance import Instance, load_instance
from .solution import Solution, load_solution, write_atomic


# With the default worker count, budgets below these search in the calling process alone. Where
# the workers must start as fresh processes (search.workers.can_fork), that start (about a
# second) costs more than a second worker gains (3 s budgets: one in-process worker ahead on 4 of
# 4 kit x seed runs of pcb8 / land8; 4 s: behind on 3 of 4). Forked workers start in milliseconds
# (P8's first 8 kits x 2 seeds, 2 forked workers against one in the process: 3 s +1.34 pp, 10/6;
# 1.5 s +0.18 pp, 7/6, both at their first layouts), but on 2 cores each sets up its collision
# shapes and first layout at about 2/3 of one worker's speed: 20,000-vertex boards (bench_budget's
# dense20k) at 2 s took 2.6 s in the process and 3.3 s forked, at 3 s 2.6 and 3.4 s (targets 3, 4 s).
IN_PROCESS_BELOW_S = 4.0
IN_PROCESS_FORKED_BELOW_S = 3.0


def resolve_policy(inst: Instance, policy: str | Path) -> str | None:
    """The checkpoint a `--policy` value names (None: heuristic only): a path, "none", "auto" (the
    shipped checkpoint for the kit's size where its record says it helps) or "shipped" (that
    checkpoint regardless)."""
    if str(policy) == "none":
        return None
    if str(policy) in ("auto", "shipped"):
        from hybridnest.search.policy_proposals import shipped_checkpoint

        path = shipped_checkpoint(inst, only_if_better=str(policy) == "auto")
        if path is None and str(policy) == "shipped":
            raise InputError(f"--policy shipped: no checkpoint is shipped for {len(inst.copies)}-copy kits")
        return None if path is None else str(path)
    if not Path(policy).exists():
        raise InputError(f"--policy: {policy}: no such checkpoint (a path, auto, shipped or none)")
    return str(policy)


def solve(instance: Instance | str | Path | dict, budget: float = 60.0, seed: int = 0,
          workers: int | None = None, moves: int | None = None,
          warm_start: Solution | str | Path | None = None, config=None,
          out: str | Path | None = None,
          on_progress: Callable[[float, int], None] | None = None,
          stop: threading.Event | None = None, policy: str | Path | None = None,
          started: float | None = None, on_status: Callable[[str], None] | None = None) -> Solution:
    """Nest the instance; returns a verified `Solution`.

    budget: wall-clock seconds from `started` (a `time.monotonic()` value; default: this call)
    until the solution is returned, the worker processes' start and the final verification
    included; a fresh install's one-time kernel compile is not counted (it runs first, and
    `on_status` hears that it does; default: a warning on stderr). `moves` given: the budget is
    ignored, each worker makes exactly that many moves and the result is deterministic for seed
    and worker count. workers: processes (default: all cores; the calling process alone below
    IN_PROCESS_FORKED_BELOW_S seconds of budget, or IN_PROCESS_BELOW_S where worker processes
    cannot be forked). out: anytime JSON (+ .svg) rewritten whenever the best layout improves.
    on_progress(best_occupancy, moves) is called about twice a second; setting `stop` ends the
    search within a move and still returns the best layout. policy: a checkpoint path, "auto"
    (the shipped checkpoint for the kit size when it is known to help, else none) or
    "none"/None (heuristic proposals only); overrides `config.policy`. warm_start: a valid layout
    of this kit (a `Solution` or its JSON file) the search starts from and never ends below; one
    with overlaps, a breach of spacing or panel, or a rotation an item does not allow raises
    InputError.
    """
    from hybridnest.search.config import SearchConfig
    from hybridnest.search.warmup import ensure_compiled
    from hybridnest.search.workers import Shared, can_fork, finished_solution, run_parallel

    started = (time.monotonic() if started is None else started) + ensure_compiled(on_status)
    inst = instance if isinstance(instance, Instance) else load_instance(instance)
    if warm_start is not None:
        where = "warm start"
        if isinstance(warm_start, (str, Path)):
            where, warm_start = str(warm_start), load_solution(inst, warm_start)
        _check_warm_start(inst, warm_start, where)
    cfg = config if isinstance(config, SearchConfig) else SearchConfig.from_dict(config or {})
    if policy is not None:
        cfg = replace(cfg, policy=resolve_policy(inst, policy))
    if workers is None:
        alone_below = IN_PROCESS_FORKED_BELOW_S if can_fork() else IN_PROCESS_BELOW_S
        workers = 1 if moves is None and budget < alone_below else os.cpu_count() or 1
    workers = max(1, workers)
    stats = {"budget_s": None if moves is not None else budget, "seed": seed, "workers": workers,
             "policy": cfg.policy}
    left = None if moves is not None else budget - (time.monotonic() - started)
    with tempfile.TemporaryDirectory(prefix="hybridnest-") as folder:
        shared = Shared(Path(folder), Path(out) if out else None, share=moves is None)
        results = run_parallel(inst, seed, workers, left, moves, cfg,
                               warm_start.layout if warm_start is not None else None, shared, stats,
                               on_progress, stop)
    best = max(results, key=lambda r: r.occupancy)  # first worker wins ties: deterministic
    stats.update(wall_s=round(time.monotonic() - started, 3), time_to_best_s=round(best.time_to_best_s, 3),
                 moves=sum(r.moves for r in results), moves_best_worker=best.moves,
                 episodes=sum(r.episodes for r in results), nfps_computed=sum(r.nfps for r in results),
                 policy_model_s=round(sum(r.model_s for r in results), 3))
    stats["history"] = _history(results, time.time() - (time.monotonic() - started))
    sol = finished_solution(inst, best.layout, stats)
    problems = sol.problems()
    if problems:  # never hand out an invalid layout
        raise RuntimeError(f"internal error: the search produced an invalid layout: {problems[0]}")
    if out is not None:
        write_atomic(out, sol.to_json())
        write_atomic(Path(out).with_suffix(".svg"), sol.to_svg())
    return sol


def _check_warm_start(inst: Instance, warm: Solution, where: str) -> None:
    """A warm start is a valid layout of this kit, or an InputError saying what is wrong with it:
    the search keeps it as its first best layout."""
    from .verify import layout_problems

    if len(warm.layout.rotation) != len(inst.copies):
        raise InputError(f"{where}: {len(warm.layout.rotation)} placements, the kit has {len(inst.copies)} copies")
    problems = layout_problems(inst, warm.layout)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise InputError(f"{where}: not a valid layout of this kit: {problems[0]}{more}")


def _history(results: list, started_at: float) -> list[list[float]]:
    """[seconds since the budget's start, occupancy] whenever any worker found a new best."""
    out: list[list[float]] = []
    for t, occ in sorted(h for r in results for h in r.history):
        if not out or occ > out[-1][1]:
            out.append([round(t - started_at, 3), round(occ, 6)])
    return out
