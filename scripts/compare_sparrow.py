"""hybridnest vs Sparrow-grid on instance files, one run after another, same budget and cores;
every solution verified. Prints a Markdown table (per kit x seed occupancy, mean gap, win/loss).

    python scripts/compare_sparrow.py examples/*.json --budget 60s --seeds 3 --cores 2
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from hybridnest import load_instance, solve  # noqa: E402
from hybridnest.cli import parse_budget  # noqa: E402
from sparrow_grid import grid_search  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("instances", nargs="+")
    ap.add_argument("--budget", default="60s")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--cores", type=int, default=2)
    args = ap.parse_args()
    budget = parse_budget(args.budget)
    rows = []
    print("| kit | seed | hybridnest | sparrow-grid | gap (pp) |\n|---|---|---|---|---|", flush=True)
    for path in args.instances:
        inst = load_instance(path)
        for seed in range(args.seeds):
            ours = solve(inst, budget=budget, seed=seed, workers=args.cores)
            theirs, _ = grid_search(inst, budget, args.cores, seed)
            assert not ours.problems() and not theirs.problems()
            rows.append((inst.name, seed, ours.occupancy, theirs.occupancy))
            print(f"| {inst.name} | {seed} | {ours.occupancy:.2%} | {theirs.occupancy:.2%} | "
                  f"{100 * (ours.occupancy - theirs.occupancy):+.2f} |", flush=True)
    kits = sorted({r[0] for r in rows})
    means = {k: (np.mean([r[2] for r in rows if r[0] == k]), np.mean([r[3] for r in rows if r[0] == k]))
             for k in kits}
    wins = sum(a > b for a, b in means.values())
    gap = 100 * np.mean([a - b for a, b in means.values()])
    print(f"\nmean gap {gap:+.2f} pp over {len(kits)} kits; win/loss on the mean {wins}/{len(kits) - wins} "
          f"(budget {budget:.0f}s, {args.seeds} seeds, {args.cores} cores)")


if __name__ == "__main__":
    main()
