"""Is a seed's luck shared by the kits of a benchmark? (issue 20: why one-seed screens misled)

Reads one solver column of `hybridnest bench` CSVs (by default `hybridnest`) as a kits x seeds
table of occupancies and prints each seed's mean, each pair of seeds' gap per kit (± its standard
error over the kits; kits better / worse) and the seed effect: the spread of the seeds' means
once each kit's own mean is taken out, beside the spread independent per-kit luck would give
(the residuals' sd over the square root of the kits). Well above it, a seed's luck is common to
the kits, and a setting screened at that seed reads its luck, not its worth
(hybridnest/policy/checkpoints/README.md, "The seed, above all").

    python scripts/seed_effect.py benchmarks/results/seed_streams_p8_kit.csv [more.csv ...] [--solver hybridnest]
"""

from __future__ import annotations

import argparse
import csv
from itertools import combinations
from pathlib import Path

import numpy as np


def occupancy_table(paths: list[Path], solver: str) -> tuple[list[int], np.ndarray]:
    """The seeds and a kits x seeds table of occupancies (%), NaN where a kit lacks a seed; every
    kit and seed of the column's valid rows (a later row of the same kit and seed wins)."""
    occ: dict[tuple[str, int], float] = {}
    for path in paths:
        for row in csv.DictReader(path.open()):
            if row["solver"] == solver and row["valid"] == "1":
                occ[row["kit"], int(row["seed"])] = 100 * float(row["occupancy"])
    kits, seeds = sorted({k for k, _ in occ}), sorted({s for _, s in occ})
    table = np.array([[occ.get((k, s), np.nan) for s in seeds] for k in kits])
    return seeds, table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", type=Path, nargs="+")
    ap.add_argument("--solver", default="hybridnest", help="the solver column to read")
    args = ap.parse_args()
    seeds, table = occupancy_table(args.csv, args.solver)
    table = table[~np.isnan(table).any(axis=1)]   # the kits run at every seed
    n = len(table)
    if n < 2 or len(seeds) < 2:
        raise SystemExit("seed_effect: needs at least 2 kits run at 2 or more seeds each")
    print(f"{n} kits, seeds {seeds}: means " + ", ".join(f"{m:.2f} %" for m in table.mean(axis=0)))
    for a, b in combinations(range(len(seeds)), 2):
        gap = table[:, b] - table[:, a]
        print(f"  seed {seeds[b]} - seed {seeds[a]}: {gap.mean():+.2f} ± {gap.std(ddof=1) / np.sqrt(n):.2f} pp "
              f"({(gap > 0).sum()}/{(gap < 0).sum()})")
    residual = table - table.mean(axis=1, keepdims=True)
    shared, independent = residual.mean(axis=0).std(ddof=1), residual.std(ddof=1) / np.sqrt(n)
    print(f"seed effect: sd of the seeds' means {shared:.2f} pp, independent per-kit luck would give {independent:.2f} pp")


if __name__ == "__main__":
    main()
