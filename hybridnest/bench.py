"""`hybridnest bench`: every solver on every kit x seed, one run at a time, same budget and
cores; every solution verified independently; rows appended to a CSV as they finish (so a long
run resumes); the seed's tables (§6, appendix D) printed as Markdown.

Each run is a subprocess (`python -m hybridnest solve ...`, `python -m hybridnest.sparrow_grid
...`), so no solver inherits another's warm caches or memory. A row records the solver's own
wall time and the process's, and whether the solution passed `check_solution_file`. Gaps are
occupancy differences in percentage points against the reference solver (sparrow-grid when it
runs), as in the seed: positive means the solver beat the reference.
"""

from __future__ import annotations

import csv
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .budget import parse_budget
from .errors import InputError
from .instance import load_instance
from .solution import check_solution_file

FIELDS = ["tier", "kit", "seed", "solver", "budget_s", "workers", "occupancy", "width", "height",
          "wall_s", "process_s", "valid", "problem", "commit", "solution"]
REFERENCE = "sparrow-grid"
# hybridnest as users run it (--policy auto), heuristic proposals only, and with the shipped
# checkpoint for the kit's size whether or not `auto` picks it (the race of issue 5)
POLICY_FLAGS = {"hybridnest": [], "hybridnest-heuristic": ["--policy", "none"],
                "hybridnest-policy": ["--policy", "shipped"]}
SOLVERS = (*POLICY_FLAGS, "sparrow-grid")
GRACE_S = 120.0   # a run is killed after budget + this
# solves run from the checkout this module belongs to, so they use the code `git_commit` records
# (python -m puts the working folder first on the path)
CODE_ROOT = Path(__file__).resolve().parent.parent


def split_spec(spec: str, budget: float) -> tuple[str, float, Path | None]:
    """A --solvers entry: a solver name, optionally with a search config for hybridnest's solvers
    ("hybridnest-policy:mix.json", a SearchConfig JSON) and its own budget ("sparrow-grid@300s").
    The whole entry names the CSV column, so several configs can race side by side."""
    head, _, own = spec.partition("@")
    name, _, config = head.partition(":")
    return name, parse_budget(own) if own else budget, Path(config) if config else None


def solver_command(spec: str, kit: Path, budget: float, seed: int, workers: int, out: Path) -> list[str]:
    solver, budget, config = split_spec(spec, budget)
    if config is not None and (solver not in POLICY_FLAGS or not config.is_file()):
        raise InputError(f"--solvers {spec}: " + (f"{config}: no such file" if solver in POLICY_FLAGS
                                                  else "only hybridnest's solvers take a config"))
    if solver in POLICY_FLAGS:
        return [sys.executable, "-m", "hybridnest", "solve", str(kit.resolve()), "--budget", f"{budget:g}",
                "--seed", str(seed), "--workers", str(workers), "--out", str(out.resolve()), "--quiet",
                *POLICY_FLAGS[solver], *(["--config", str(config.resolve())] if config else [])]
    if solver == "sparrow-grid":
        return [sys.executable, "-m", "hybridnest.sparrow_grid", str(kit.resolve()), "--budget", f"{budget:g}",
                "--cores", str(workers), "--seed", str(seed), "--out", str(out.resolve())]
    raise InputError(f"--solvers: unknown solver {solver!r} (known: {', '.join(SOLVERS)}, "
                     "each optionally :CONFIG.json and @BUDGET)")


def kit_files(paths: list[str]) -> list[Path]:
    """Instance files under the given folders (recursively) or given directly, sorted."""
    kits: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            kits += sorted(q for q in p.rglob("*.json") if not q.name.endswith(".solution.json"))
        elif p.is_file():
            kits.append(p)
        else:
            raise InputError(f"{p}: no such file or folder")
    if not kits:
        raise InputError(f"{' '.join(paths)}: no instance files (*.json)")
    return kits


def git_commit() -> str:
    """The code a run uses: HEAD's short hash, "+dirty" when tracked files differ from it (the
    results under benchmarks/results/ do not count: a run appends to a committed CSV)."""
    here = Path(__file__).parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=here, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ":(top)",
                                ":(top,exclude)benchmarks/results"], capture_output=True,
                               text=True, cwd=here, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""
    return head + ("+dirty" if head and dirty else "")


def run_one(solver: str, kit: Path, budget: float, seed: int, workers: int, folder: Path) -> dict:
    inst = load_instance(kit)
    label = solver.replace("/", "_").replace(":", "_")
    out = folder / f"{inst.name}.{label}.s{seed}.json"
    cmd = solver_command(solver, kit, budget, seed, workers, out)
    budget = split_spec(solver, budget)[1]
    commit = git_commit()   # before the run: the code it starts with
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=budget + GRACE_S, cwd=CODE_ROOT)
        failure = (proc.stderr.strip().splitlines() or ["no output"])[-1] if proc.returncode else ""
    except subprocess.TimeoutExpired:
        failure = f"killed after {budget + GRACE_S:.0f}s"
    row = {"tier": kit.parent.name, "kit": inst.name, "seed": seed, "solver": solver, "budget_s": budget,
           "workers": workers, "process_s": round(time.perf_counter() - t0, 2), "commit": commit,
           "solution": str(out), "occupancy": "", "width": "", "height": "", "wall_s": "", "valid": 0,
           "problem": failure}
    if not failure and out.exists():
        sol, problems = check_solution_file(inst, out)
        row["problem"] = problems[0] if problems else ""
        if sol is not None:
            row.update(occupancy=round(sol.occupancy, 6), width=round(sol.width, 6),
                       height=round(sol.height, 6), wall_s=sol.stats.get("wall_s", ""),
                       valid=int(not problems))
    elif not failure:
        row["problem"] = "no solution file"
    return row


def read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def run_bench(paths: list[str], budget: float, seeds: int, solvers: list[str], workers: int,
              out: Path, resume: bool, log=print) -> list[dict]:
    kits = kit_files(paths)
    for s in solvers:
        solver_command(s, kits[0], budget, 0, workers, out)  # unknown names fail before any run
    if out.exists() and not resume:
        raise InputError(f"{out}: exists; pass --resume to continue it or choose another --out")
    rows = read_rows(out)
    done = {(r["kit"], int(r["seed"]), r["solver"]) for r in rows
            if _at_budget(r, budget) and int(r["workers"]) == workers and r["valid"] == "1"}
    folder = out.with_suffix("")
    folder.mkdir(parents=True, exist_ok=True)
    new_file = not out.exists()
    with out.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        if new_file:
            writer.writeheader()
        for kit in kits:
            name = load_instance(kit).name
            for seed in range(seeds):
                for solver in solvers:
                    if (name, seed, solver) in done:
                        continue
                    row = run_one(solver, kit, budget, seed, workers, folder)
                    writer.writerow(row)
                    f.flush()
                    rows.append({k: str(v) for k, v in row.items()})
                    log(f"{row['tier']}/{name} seed {seed} {solver}: "
                        + (f"{float(row['occupancy']):.4%}" if row["valid"] else f"FAILED ({row['problem']})"))
    return rows


@dataclass
class Cell:
    occupancies: dict[int, float]   # seed -> occupancy (valid runs only)

    @property
    def mean(self) -> float:
        return float(np.mean(list(self.occupancies.values()))) if self.occupancies else float("nan")

    @property
    def best(self) -> float:
        return max(self.occupancies.values()) if self.occupancies else float("nan")


def _at_budget(row: dict, budget: float) -> bool:
    """Was the row run at the budget its solver spec gets under `budget`?"""
    return float(row["budget_s"]) == split_spec(row["solver"], budget)[1]


def _cells(rows: list[dict], budget: float | None) -> dict[tuple[str, str, str], Cell]:
    cells: dict[tuple[str, str, str], Cell] = {}
    for r in rows:
        if budget is not None and not _at_budget(r, budget):
            continue
        c = cells.setdefault((r["tier"], r["kit"], r["solver"]), Cell({}))
        if r["valid"] == "1":
            c.occupancies[int(r["seed"])] = float(r["occupancy"])  # a resumed run replaces a failed one
    return cells


def tables(rows: list[dict], budget: float | None = None) -> str:
    """The summary (per tier: kits, avg mean gap, avg best gap, win/loss on the mean against the
    reference) and the per kit x seed occupancy table, as Markdown."""
    cells = _cells(rows, budget)
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    ref = REFERENCE if REFERENCE in solvers else solvers[-1]
    solvers = [s for s in solvers if s != ref] + [ref]      # the reference's columns come last
    seeds = sorted({int(r["seed"]) for r in rows})
    tiers = list(dict.fromkeys(t for t, _, _ in cells))
    out = [f"Gaps in percentage points of occupancy against {ref} (positive: better than {ref}).", "",
           "| tier | solver | kits | avg mean gap | avg best gap | win/loss (mean) | failed runs |",
           "|---|---|---:|---:|---:|---:|---:|"]
    for tier in tiers:
        kits = sorted({k for t, k, _ in cells if t == tier})
        for s in solvers:
            if s == ref:
                continue
            pairs = [(cells[(tier, k, s)], cells[(tier, k, ref)]) for k in kits
                     if (tier, k, s) in cells and (tier, k, ref) in cells]
            pairs = [(a, b) for a, b in pairs if a.occupancies and b.occupancies]
            failed = len({(r["kit"], r["seed"]) for r in rows if r["tier"] == tier and r["solver"] == s
                          and r["valid"] != "1" and int(r["seed"]) not in cells[(tier, r["kit"], s)].occupancies})
            if not pairs:
                continue
            mean_gap = 100 * np.mean([a.mean - b.mean for a, b in pairs])
            best_gap = 100 * np.mean([a.best - b.best for a, b in pairs])
            wins = sum(a.mean > b.mean for a, b in pairs)
            out.append(f"| {tier} | {s} | {len(pairs)} | {mean_gap:+.2f} | {best_gap:+.2f} | "
                       f"{wins}/{len(pairs) - wins} | {failed} |")
    out += ["", "| tier | kit | " + " | ".join(f"{s} s{k}" for s in solvers for k in seeds)
            + " | " + " | ".join(f"{s} mean" for s in solvers) + " |",
            "|---|---|" + "---:|" * (len(solvers) * (len(seeds) + 1))]
    for tier in tiers:
        for kit in sorted({k for t, k, _ in cells if t == tier}):
            vals = []
            for s in solvers:
                c = cells.get((tier, kit, s), Cell({}))
                vals += [f"{100 * c.occupancies[k]:.2f}" if k in c.occupancies else "—" for k in seeds]
            means = [cells.get((tier, kit, s), Cell({})).mean for s in solvers]
            vals += [f"{100 * m:.2f}" if m == m else "—" for m in means]
            out.append(f"| {tier} | {kit} | " + " | ".join(vals) + " |")
    return "\n".join(out)


def machine_line() -> str:
    import os
    import platform

    return (f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}, commit {git_commit()}")

