"""Sparrow-grid: Sparrow (PyPI `spyrrow`, the `[baseline]` extra) wrapped in the seed's two-stage
grid search over the strip height (seed appendix C, DESIGN §7), scaled to a wall-clock budget
and a core count. Writes a solution JSON in hybridnest's format.

Heights: the sweep starts above the largest item's minimal rotated height (Sparrow panics when
an item cannot fit) and ends at the seed's upper bound, the sum of the item diameters. Stage 1
spends COARSE_SHARE of the budget on COARSE_HEIGHTS heights; stage 2 sweeps FINE_HEIGHTS heights
within one coarse step around the best. Runs go CORES at a time (one process and one Sparrow thread each); every
run's wall time counts against the budget, which includes Python's overhead. Sparrow takes whole seconds and
each run ends RUN_OVERHEAD_S past them, so a sweep keeps only the rounds of runs that fit its share and
spreads the whole seconds that fit over them (`plan`): the full grid at 1 s a run took 12.4 s at a 10 s
budget (median over P8), past the budget Sparrow is measured at. On large kits a run overruns by more
(verifying 228 copies, Sparrow's own set-up), so the fine sweep plans with the coarse sweep's measured
overrun: at 60 s the wide kits took 64-66 s before.

    python -m hybridnest.sparrow_grid INSTANCE --budget 60s [--cores 2] [--seed 0] [--out FILE.json]

(also `python scripts/sparrow_grid.py ...`; `hybridnest bench` runs it as the solver `sparrow-grid`)
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from .budget import parse_budget
from .errors import InputError
from .geometry import diameter, min_area_rect_angle, rotate
from .instance import Instance, load_instance
from .layout import Layout
from .solution import Solution, make_solution, write_atomic

COARSE_HEIGHTS = 12
FINE_HEIGHTS = 6
COARSE_SHARE = 0.5
MIN_RUN_S = 1   # spyrrow takes whole seconds
RUN_OVERHEAD_S = 0.5   # a run's wall time past its seconds (measured on p8_00: 1 s -> 1.40 s, 2 -> 2.56, 4 -> 4.34)


def plan(heights: int, cores: int, share_s: float, overhead_s: float = RUN_OVERHEAD_S) -> list[int]:
    """Seconds for each run of a sweep of `heights` runs, `cores` at a time, within `share_s` (a
    round of runs takes its seconds plus `overhead_s`): as many rounds of at least MIN_RUN_S as
    fit (at least one), the whole seconds that fit spread over them (one round's runs take the
    same, and rounds differ by at most one); runs of the rounds that do not fit are left out."""
    rounds = min(math.ceil(heights / cores), max(1, int(share_s // (MIN_RUN_S + overhead_s))))
    total = max(rounds * MIN_RUN_S, int(share_s - rounds * overhead_s))
    per_round = [total // rounds + (r < total % rounds) for r in range(rounds)]
    return [per_round[k // cores] for k in range(min(heights, rounds * cores))]


def min_feasible_height(inst: Instance) -> float:
    """The largest over items of the least height the item can take (within its rotations)."""
    worst = 0.0
    for it in inst.items:
        if it.rotations is None:
            angles = [min_area_rect_angle(it.outline) + q for q in (0.0, 90.0)]
            angles += list(np.arange(0.0, 180.0, 360.0 / inst.rotation_bins))
        else:
            angles = list(it.rotations)
        worst = max(worst, min(float(np.ptp(rotate(it.outline, a)[:, 1])) for a in angles))
    return worst


def sparrow_items(inst: Instance):
    import spyrrow

    items = []
    for it in inst.items:
        if it.rotations is not None:
            orient = list(it.rotations)
        else:
            orient = list(np.arange(inst.rotation_bins) * (360.0 / inst.rotation_bins))
        items.append(spyrrow.Item(it.id, [tuple(p) for p in it.outline.tolist()], it.quantity, orient))
    return items


def run_sparrow(inst: Instance, height: float, seconds: int, seed: int, threads: int = 1):
    import spyrrow

    sp = spyrrow.StripPackingInstance(inst.name, float(height), sparrow_items(inst))
    cfg = spyrrow.StripPackingConfig(early_termination=False, total_computation_time=int(seconds),
                                     num_workers=int(threads), seed=int(seed),
                                     min_items_separation=inst.spacing or None)
    sol = sp.solve(cfg)
    by_id: dict[str, list] = {}
    for p in sol.placed_items:
        by_id.setdefault(p.id, []).append((p.rotation, p.translation))
    rows = [by_id[inst.items[k].id].pop() for k in inst.copies]
    return Layout(np.array([r for r, _ in rows], float) % 360.0, np.array([t for _, t in rows], float))


def _attempt(inst: Instance, height: float, seconds: int, seed: int) -> Layout | None:
    """One Sparrow run in a worker process; a height Sparrow cannot handle gives None."""
    try:
        return run_sparrow(inst, height, seconds, seed)
    except BaseException:
        return None


def strip_run(inst: Instance, budget_s: float, cores: int, seed: int) -> tuple[Solution, dict]:
    """Strip mode (a fixed panel height): one Sparrow run at that height on all cores."""
    t0 = time.perf_counter()
    layout = run_sparrow(inst, inst.panel.height - 2 * inst.margin, max(MIN_RUN_S, int(budget_s)), seed, cores)
    sol = make_solution(inst, layout)
    wall = round(time.perf_counter() - t0, 3)
    sol.stats = {"solver": "sparrow-strip", "budget_s": budget_s, "wall_s": wall,
                 "cores": cores, "seed": seed, "runs": 1, "history": [[wall, round(sol.occupancy, 6)]]}
    return sol, sol.stats


def grid_search(inst: Instance, budget_s: float, cores: int, seed: int) -> tuple[Solution, dict]:
    """Strip mode runs Sparrow once at the fixed height; otherwise the seed's height grid. The
    stats' `history` holds [seconds since the start, occupancy] at each new best (as a
    hybridnest solution's anytime record)."""
    if inst.panel.height is not None:
        return strip_run(inst, budget_s, cores, seed)
    if inst.panel.bounded or inst.margin:
        raise InputError("sparrow-grid supports free panels and strip mode, not panel bounds or margins")
    t0 = time.perf_counter()
    lo = (min_feasible_height(inst) + 2 * inst.spacing) * (1 + 1e-6) + 1e-9
    hi = max(sum(diameter(it.outline) * it.quantity for it in inst.items), lo * 1.01)
    best: list = [None, 0.0]
    runs = [0]
    history: list[list[float]] = []   # [seconds since the start, occupancy] at each new best

    def sweep(lo_h: float, hi_h: float, heights: int, share_s: float,
              overhead_s: float = RUN_OVERHEAD_S) -> tuple[np.ndarray, np.ndarray, float]:
        """Sparrow at up to `heights` heights evenly from lo_h to hi_h within `share_s` (`plan`);
        returns the heights run, the occupancy at each (0: none found) and the rounds' wall time
        past their seconds, per round."""
        started = time.perf_counter()
        seconds = plan(heights, cores, share_s, overhead_s)
        n = len(seconds)
        grid = np.linspace(lo_h, hi_h, n)
        occ = np.zeros(n)
        with ProcessPoolExecutor(cores) as pool:
            runs_at = {pool.submit(_attempt, inst, float(h), seconds[k], seed * 1000 + k): k for k, h in enumerate(grid)}
            for done in as_completed(runs_at):
                layout = done.result()
                if layout is None:
                    continue
                sol = make_solution(inst, layout)
                runs[0] += 1
                occ[runs_at[done]] = sol.occupancy
                if sol.occupancy > best[1] and not sol.problems():
                    best[0], best[1] = sol, sol.occupancy
                    history.append([round(time.perf_counter() - t0, 3), round(sol.occupancy, 6)])
        rounds = seconds[::cores]
        return grid, occ, (time.perf_counter() - started - sum(rounds)) / len(rounds)

    coarse, occ, overhead_s = sweep(lo, hi, COARSE_HEIGHTS, COARSE_SHARE * budget_s)
    h_star = coarse[int(np.argmax(occ))]
    step = (hi - lo) / max(len(coarse) - 1, 1)
    left = budget_s - (time.perf_counter() - t0)
    overhead_s = max(RUN_OVERHEAD_S, overhead_s)   # a large kit's runs overrun more: the fine sweep plans with what the coarse one took
    if left >= MIN_RUN_S + overhead_s:
        sweep(max(lo, h_star - step), h_star + step, FINE_HEIGHTS, left, overhead_s)
    wall = time.perf_counter() - t0
    if best[0] is None:
        raise RuntimeError("Sparrow found no layout at any height")
    sol = best[0]
    sol.stats = {"solver": "sparrow-grid", "budget_s": budget_s, "wall_s": round(wall, 3), "cores": cores,
                 "seed": seed, "runs": runs[0], "height_range": [lo, hi], "best_coarse_height": h_star,
                 "history": history}
    return sol, sol.stats


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="sparrow_grid", description=__doc__.splitlines()[0])
    ap.add_argument("instance")
    ap.add_argument("--budget", default="60s")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    try:
        import spyrrow  # noqa: F401
    except ImportError:
        print("sparrow_grid: error: spyrrow is not installed (pip install 'hybridnest[baseline]')", file=sys.stderr)
        return 2
    try:
        inst = load_instance(args.instance)
        budget = parse_budget(args.budget)
    except InputError as e:
        print(f"sparrow_grid: error: {e}", file=sys.stderr)
        return 2
    sol, stats = grid_search(inst, budget, args.cores, args.seed)
    out = Path(args.out or f"{inst.name}.sparrow.json")
    write_atomic(out, sol.to_json())
    print(f"{inst.name}: sparrow-grid occupancy {sol.occupancy:.4%} in {stats['wall_s']:.1f}s "
          f"({stats['runs']} runs) -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
