"""Anytime curves (issue 21): occupancy at 10 s, 60 s, 300 s, 1200 s and 3600 s of one long run.

For each kit, one `hybridnest solve --budget B` and one Sparrow-grid run at the same budget and
cores, one at a time; each solution's stats carry the history of its bests ([seconds since the
start, occupancy]: hybridnest's anytime record, Sparrow-grid's at each finished spyrrow run), and
the occupancy at a checkpoint is the last best found by then (blank before the first). Sparrow-grid
spreads its height grid over the whole budget, so at a checkpoint short of B it holds the bests
of the heights it has finished, not what a run given that budget would reach. Rows go to a CSV
(`--out`) as each run ends and its solution to the folder named after the CSV
(`anytime/<kit>.<solver>.json`); a run found in the CSV is not repeated, so an interrupted study
goes on where it stopped. Defaults: one P8 kit, one Q kit and a panel order of 96 copies.

    python scripts/bench_anytime.py [--budget 3600] [--workers 2] [--kits K1.json,K2.json,...]
        [--checkpoints 10,60,300,1200,3600] [--solvers hybridnest,sparrow-grid]
        [--out benchmarks/results/anytime.csv]
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
KITS = ["benchmarks/p8/p8_00.json", "benchmarks/q/q_00.json", "benchmarks/orders/order_02_96.json"]
CHECKPOINTS = "10,60,300,1200,3600"
SOLVERS = {
    "hybridnest": lambda kit, budget, workers, out: [sys.executable, "-m", "hybridnest", "solve", kit, "--budget",
                                                     f"{budget:g}", "--workers", str(workers), "--out", out, "--quiet"],
    "sparrow-grid": lambda kit, budget, workers, out: [sys.executable, "-m", "hybridnest.sparrow_grid", kit, "--budget",
                                                       f"{budget:g}", "--cores", str(workers), "--out", out],
}


def at(history: list, t: float) -> float | None:
    """The best occupancy found by `t` seconds (None before the first)."""
    found = [occ for s, occ in history if s <= t]
    return max(found) if found else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=3600.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--kits", default=",".join(KITS))
    ap.add_argument("--checkpoints", default=CHECKPOINTS, help="seconds, comma-separated")
    ap.add_argument("--solvers", default=",".join(SOLVERS))
    ap.add_argument("--out", default="benchmarks/results/anytime.csv")
    opts = ap.parse_args()
    checkpoints = [float(t) for t in opts.checkpoints.split(",") if float(t) <= opts.budget]
    out = Path(opts.out)
    fields = ["kit", "solver", "budget_s", "final"] + [f"at_{t:g}s" for t in checkpoints]
    done = {(r["kit"], r["solver"], float(r["budget_s"])): r for r in csv.DictReader(out.open())} if out.exists() else {}
    solutions = out.with_suffix("")   # each run's solution, to look at and verify
    solutions.mkdir(parents=True, exist_ok=True)
    if not out.exists():
        with out.open("w", newline="") as f:
            csv.DictWriter(f, fieldnames=fields).writeheader()
    print("| kit | solver | " + " | ".join(f"{t:g} s" for t in checkpoints) + " |")
    print("|---|---|" + "---:|" * len(checkpoints))
    for kit in opts.kits.split(","):
        name = Path(kit).stem
        for solver in opts.solvers.split(","):
            command = SOLVERS[solver]
            row = done.get((name, solver, opts.budget))
            if row is None:
                sol_path = solutions / f"{name}.{solver}.json"
                p = subprocess.run(command(str(ROOT / kit), opts.budget, opts.workers, str(sol_path)),
                                   capture_output=True, text=True)
                if p.returncode != 0:
                    raise SystemExit(f"{name} {solver}: {p.stderr.strip()[-400:]}")
                sol = json.loads(sol_path.read_text())
                history = sol["stats"]["history"]
                # at the budget itself the run's answer: its last best may carry a time a little
                # past it (a worker finishing its move)
                row = {"kit": name, "solver": solver, "budget_s": opts.budget, "final": sol["occupancy"],
                       **{f"at_{t:g}s": at(history, t) if t < opts.budget else sol["occupancy"] for t in checkpoints}}
                with out.open("a", newline="") as f:
                    csv.DictWriter(f, fieldnames=fields).writerow(row)
            cells = [row.get(f"at_{t:g}s") for t in checkpoints]
            print(f"| {name} | {solver} | " + " | ".join(f"{100 * float(c):.2f}" if c not in (None, "") else ""
                                                         for c in cells) + " |", flush=True)


if __name__ == "__main__":
    main()
