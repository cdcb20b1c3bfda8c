"""The learned prior's ablation table (issue 20): for every solver column of a `hybridnest bench`
CSV, its mean occupancy, its gap to a reference column (heuristic-only by default) with the
kits it is better and worse on, its moves per second per worker and the model's share of the
workers' time, read from each run's solution stats (`moves`, `policy_model_s`, `wall_s`).

    python scripts/prior_ablation.py benchmarks/results/p4_prior_20s.csv [--reference hybridnest]

A gap averages per kit over the seeds, then over the kits (as `hybridnest bench`); a kit counts
as better or worse by that per-kit mean. A column run on fewer seeds than the reference is held
against the reference's runs of the same seeds. Its ± is the standard error of that mean over the kits,
the noise a race of this size carries (P8 at 60 s x 3: about 0.2 pp).
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np


def runs_by_solver(path: Path) -> dict[str, dict[str, list[dict]]]:
    """solver -> kit -> its valid rows, each with its solution's stats."""
    out: dict[str, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for row in csv.DictReader(path.open()):
        if row["valid"] != "1":
            continue
        sol = Path(row["solution"])
        row["stats"] = json.loads(sol.read_text())["stats"] if sol.is_file() else {}
        out[row["solver"]][row["kit"]].append(row)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", type=Path)
    ap.add_argument("--reference", default="hybridnest", help="the solver column gaps are taken against")
    opts = ap.parse_args()
    runs = runs_by_solver(opts.csv)
    if opts.reference not in runs:
        raise SystemExit(f"{opts.csv}: no valid runs of {opts.reference!r} (columns: {', '.join(runs)})")

    def paired(solver: str) -> dict[str, tuple[float, float, list[dict]]]:
        """kit -> (the solver's mean, the reference's mean, the solver's rows), over the seeds
        both ran on that kit: a column run on fewer seeds is held against the same ones."""
        out = {}
        for kit, rows in runs[solver].items():
            ref = {r["seed"]: float(r["occupancy"]) for r in runs[opts.reference].get(kit, [])}
            mine = [r for r in rows if r["seed"] in ref]
            if mine:
                out[kit] = (float(np.mean([float(r["occupancy"]) for r in mine])),
                            float(np.mean([ref[r["seed"]] for r in mine])), mine)
        return out

    print(f"| solver | kits | mean occupancy | gap to {opts.reference} | better/worse | moves/s per worker "
          "| model share |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for solver in runs:
        kits = paired(solver)
        gaps = np.array([100 * (mine - ref) for mine, ref, _ in kits.values()])
        error = gaps.std(ddof=1) / np.sqrt(len(kits)) if len(kits) > 1 else np.nan
        rows = [r for _, _, mine in kits.values() for r in mine]
        worker_s = [float(r["stats"].get("wall_s", r["wall_s"])) * int(r["workers"]) for r in rows]
        rate = np.mean([r["stats"].get("moves", np.nan) / s for r, s in zip(rows, worker_s)])
        share = np.mean([r["stats"].get("policy_model_s", 0.0) / s for r, s in zip(rows, worker_s)])
        print(f"| {solver} | {len(kits)} | {100 * np.mean([mine for mine, _, _ in kits.values()]):.2f} % "
              f"| {gaps.mean():+.2f} ± {error:.2f} pp "
              f"| {int((gaps > 0).sum())}/{int((gaps < 0).sum())} | {rate:.0f} | {100 * share:.1f} % |")


if __name__ == "__main__":
    main()
