"""Sparrow given the height in hindsight: for each hybridnest row of a `hybridnest bench` CSV,
Sparrow (spyrrow) runs once for the whole budget on all cores at a strip height taken from
hybridnest's own layout, its box's height and, in a second run, its width (the layout turned a
quarter). No user knows that height before solving; the seed's grid (`sparrow-grid`) spends the
same budget finding one. A stronger Sparrow than the grid, to say how far ahead hybridnest is of
Sparrow itself and not only of the protocol around it. With `--solvers sparrow,strip`, hybridnest's
own strip mode (`hybridnest solve --strip-height`) runs at the same height in the same run, for
the same budget on the same cores: the two strip optimizers side by side.

Writes a CSV in `hybridnest bench`'s columns: the hybridnest rows read, then the new ones (solvers
`sparrow-at-height`, `sparrow-at-width`, `strip-at-height`, `strip-at-width`; every layout
verified and scored by its own bounding box), so `scripts/prior_ablation.py` tables one against
the other.

    python scripts/sparrow_at_height.py benchmarks/results/RUN.csv --budget 60s --cores 2 \
        --out benchmarks/results/RUN_sparrow_at_height.csv [--resume] [--kits DIR...] [--tiers p8] [--seeds 1] \
        [--sides height] [--solvers sparrow,strip] [--rows SOLVER]
    python scripts/prior_ablation.py benchmarks/results/RUN_sparrow_at_height.csv --reference sparrow-at-height
"""

from __future__ import annotations

import argparse
import csv
import itertools
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from hybridnest.bench import FIELDS, git_commit, machine_line, read_rows  # noqa: E402
from hybridnest.api import solve  # noqa: E402
from hybridnest.budget import parse_budget  # noqa: E402
from hybridnest.instance import Instance, load_instance, with_panel  # noqa: E402
from hybridnest.panel import Panel  # noqa: E402
from hybridnest.solution import make_solution  # noqa: E402
from hybridnest.sparrow_grid import run_sparrow  # noqa: E402

# a hair above hybridnest's own extent: Sparrow must fit every item at that height
HEIGHT_ROOM = 1e-6


def kit_path(row: dict, kits: list[Path]) -> Path:
    for d in kits:
        p = d / row["tier"] / f"{row['kit']}.json"
        if p.exists():
            return p
    raise SystemExit(f"sparrow_at_height: error: no kit file for {row['tier']}/{row['kit']} under {kits}")


def at_height(solver: str, inst: Instance, height: float, budget: int, seed: int, cores: int):
    """The layout `solver` (sparrow, or hybridnest's strip mode) finds at strip height `height`."""
    if solver == "sparrow":
        return run_sparrow(inst, height, budget, seed, cores)
    strip = with_panel(inst, Panel(height=height + 2 * inst.margin))
    return solve(strip, budget=budget, seed=seed, workers=cores).layout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="a `hybridnest bench` CSV with hybridnest rows")
    ap.add_argument("--budget", default="60s")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--kits", nargs="*", type=Path, default=[ROOT / "benchmarks"],
                    help="folders holding TIER/KIT.json (default: benchmarks/)")
    ap.add_argument("--tiers", default=None, help="only these tiers, comma-separated (default: every one)")
    ap.add_argument("--seeds", type=int, default=None, help="only the rows of seeds below this (default: every one)")
    ap.add_argument("--sides", default="height,width", help="which of the layout's sides to give Sparrow")
    ap.add_argument("--solvers", default="sparrow", help="sparrow, strip (hybridnest's strip mode) or both")
    ap.add_argument("--rows", default="hybridnest", help="which solver's rows of RESULTS give the heights")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--resume", action="store_true", help="keep the rows --out already has")
    args = ap.parse_args()
    sides = args.sides.split(",")
    if not set(sides) <= {"height", "width"}:
        raise SystemExit("sparrow_at_height: error: --sides: height, width or both")
    solvers = args.solvers.split(",")
    if not set(solvers) <= {"sparrow", "strip"}:
        raise SystemExit("sparrow_at_height: error: --solvers: sparrow, strip or both")
    tiers = None if args.tiers is None else set(args.tiers.split(","))
    budget = int(parse_budget(args.budget))
    commit = git_commit()
    with open(args.results, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["solver"] == args.rows and r["valid"] == "1"
                and (tiers is None or r["tier"] in tiers) and (args.seeds is None or int(r["seed"]) < args.seeds)]
    done = {(r["tier"], r["kit"], r["seed"], r["solver"]) for r in read_rows(args.out)} if args.resume else set()
    new = not args.out.exists() or not args.resume
    with open(args.out, "w" if new else "a", newline="") as f:
        out = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            out.writeheader()
            out.writerows(rows)
        for row in rows:
            inst = load_instance(str(kit_path(row, args.kits)))
            for side, name in itertools.product(sides, solvers):
                solver = f"{name}-at-{side}"
                if (row["tier"], row["kit"], row["seed"], solver) in done:
                    continue
                t0 = time.perf_counter()
                sol = make_solution(inst, at_height(name, inst, float(row[side]) * (1 + HEIGHT_ROOM), budget,
                                                    int(row["seed"]), args.cores))
                wall = time.perf_counter() - t0
                problems = sol.problems()
                out.writerow({**row, "solver": solver, "budget_s": budget, "workers": args.cores,
                              "occupancy": round(sol.occupancy, 6), "width": round(sol.width, 6),
                              "height": round(sol.height, 6),
                              "wall_s": round(wall, 3), "process_s": "", "valid": int(not problems),
                              "problem": "; ".join(problems)[:200], "commit": commit, "solution": ""})
                f.flush()
                print(f"{row['tier']}/{row['kit']} seed {row['seed']} {solver}: {sol.occupancy:.4%} "
                      f"({args.rows} {float(row['occupancy']):.4%})", flush=True)
    print(machine_line())


if __name__ == "__main__":
    main()
