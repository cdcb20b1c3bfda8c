"""Is the teacher better than the student's own search? Expert iteration (issue 20) only pays if the
layouts a teacher learns from are better than what the search reaches at the race's budget.

For every kit of a benchmark folder: the full search of one worker for a fixed move count (the
searching teachers' SEARCH_TEACHER_MOVES by default), at a few seeds, against a solver
column of a `hybridnest bench` CSV on the same kits (heuristic-only at the protocol's budget).

    python scripts/teacher_quality.py benchmarks/p4 benchmarks/results/p4_now.csv --moves 4000 20000
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import numpy as np


def teacher_occupancy(kit: Path, moves: int, seed: int) -> tuple[str, int, float, float]:
    """The kit's name, `moves`, and the occupancy and seconds of one worker's full search."""
    from hybridnest.instance import load_instance
    from hybridnest.search.config import SearchConfig
    from hybridnest.search.driver import run_worker

    inst = load_instance(kit)
    t0 = time.perf_counter()
    res = run_worker(inst, seed, 0, None, moves, SearchConfig())
    return kit.stem, moves, res.occupancy, time.perf_counter() - t0


def main() -> None:
    from joblib import Parallel, delayed

    from hybridnest.bench import read_rows
    from hybridnest.search.teacher import SEARCH_TEACHER_MOVES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kits", type=Path, help="a benchmark folder of instance files")
    ap.add_argument("bench", type=Path, help="a `hybridnest bench` CSV on those kits")
    ap.add_argument("--solver", default="hybridnest", help="its column to compare with")
    ap.add_argument("--moves", type=int, nargs="+", default=[SEARCH_TEACHER_MOVES])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    opts = ap.parse_args()
    race: dict[str, list[float]] = defaultdict(list)
    budget = set()
    for row in read_rows(opts.bench):
        if row["solver"] == opts.solver and row["valid"] == "1":
            race[row["kit"]].append(float(row["occupancy"]))
            budget.add(f"{float(row['budget_s']):g} s x {row['workers']} workers")
    kits = sorted(k for k in opts.kits.glob("*.json") if k.stem in race)
    runs = Parallel(n_jobs=opts.jobs)(delayed(teacher_occupancy)(k, m, s)
                                      for k in kits for m in opts.moves for s in range(opts.seeds))
    ref = np.array([np.mean(race[k.stem]) for k in kits])
    print(f"{len(kits)} kits; {opts.solver} at {', '.join(sorted(budget))}: {100 * ref.mean():.2f} %")
    for m in opts.moves:
        mine = np.array([np.mean([o for name, mm, o, _ in runs if name == k.stem and mm == m]) for k in kits])
        secs = np.mean([t for _, mm, _, t in runs if mm == m])
        gap = 100 * (mine - ref)
        print(f"  teacher of {m} moves (one worker, {secs:.1f} s, {opts.seeds} seeds): {100 * mine.mean():.2f} %, "
              f"{gap.mean():+.2f} pp against it, better/worse {int((gap > 0).sum())}/{int((gap < 0).sum())}")


if __name__ == "__main__":
    main()
