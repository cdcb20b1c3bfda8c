"""The budget as the user's wall clock: how long `hybridnest solve --budget B` takes end to end.

Each run is the command a user types, timed from before its process starts to after it exits
(imports, reading the kit, worker start, the final verification and the written files included),
against its reference, the budget: the target is at most B + 0.5 s for B >= 5 s, B + 1 s below.
The kits: two shipped examples and four written here: dense outlines (flattened curves,
2,500-3,000 vertices each; and 20,000 each, on which a 10 s solve took 15-16 s, with no move made,
before the outline checks and the simplifier read only the edges near each other:
hybridnest/edge_grid.py); gears (100 and 150 deep teeth, whose no-fit polygons with themselves
took 11 and 72 s before their collision shapes were simplified for it: NFP_CROSSINGS); and 150
distinct random outlines in 225 copies (whose first lattice start took 640 s before it gave up
after a quarter of the budget: search/driver.py LATTICE_SHARE). Runs go one at a time.

`--copies N,...` times instead panel orders of N copies of one 50 x 30 board at 2 mm spacing
(written here): thousands of copies, beyond the orders tier, where the budget must still hold.

`--first-run` measures a fresh install's first solve against a second, warm one: it deletes the
kernels' numba cache, runs `hybridnest solve examples/pcb4.json --budget 30s` twice and prints
both occupancies, their wall times and the first run's progress lines (target: within 1 pp).

    python scripts/bench_budget.py [--budgets 2,5,10] [--workers N] [--copies N,...] [--first-run]
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def dense_kit(path: Path, vertices: tuple[int, int, int] = (3000, 2500, 3000)) -> Path:
    """Three wavy round boards flattened to `vertices`, two copies each, 1 mm apart."""
    items = []
    for k, (radius, n) in enumerate(zip((30.0, 22.0, 15.0), vertices)):
        t = [2 * math.pi * i / n for i in range(n)]
        r = [radius * (1 + 0.15 * math.sin(5 * a)) for a in t]
        items.append({"id": f"wavy{k}", "quantity": 2,
                      "outline": [[ri * math.cos(a), ri * math.sin(a)] for ri, a in zip(r, t)]})
    path.write_text(json.dumps({"name": path.stem, "units": "mm", "spacing": 1.0, "items": items}))
    return path


def gear_kit(path: Path) -> Path:
    """Spur-like gears of 100 and 150 sharp teeth half their radius deep, 3 and 2 copies, 0.5 mm apart."""
    items = []
    for k, (radius, teeth, copies) in enumerate([(10.0, 100, 3), (15.0, 150, 2)]):
        t = [math.pi * i / teeth for i in range(2 * teeth)]
        r = [radius * (1.0 if i % 2 == 0 else 0.5) for i in range(2 * teeth)]
        items.append({"id": f"gear{teeth}", "quantity": copies,
                      "outline": [[ri * math.cos(a), ri * math.sin(a)] for ri, a in zip(r, t)]})
    path.write_text(json.dumps({"name": "gears", "units": "mm", "spacing": 0.5, "items": items}))
    return path


def many_kit(path: Path, name: str = "many") -> Path:
    """150 distinct random star-shaped outlines of 6-39 vertices and 5-20 mm, 1-2 copies each,
    0.3 mm apart."""
    rng = random.Random(3)
    items = []
    for k in range(150):
        n, size = rng.randrange(6, 40), rng.uniform(5.0, 20.0)
        t = [(i + rng.uniform(0.0, 0.4)) * 2 * math.pi / n for i in range(n)]
        r = [rng.uniform(0.35, 1.0) * size for _ in range(n)]
        items.append({"id": f"s{k}", "quantity": rng.randrange(1, 3),
                      "outline": [[ri * math.cos(a), ri * math.sin(a)] for ri, a in zip(r, t)]})
    path.write_text(json.dumps({"name": name, "units": "mm", "spacing": 0.3, "items": items}))
    return path


def board_order(path: Path, copies: int) -> Path:
    """`copies` copies of one 50 x 30 board, 2 mm apart."""
    path.write_text(json.dumps({"name": f"board{copies}", "units": "mm", "spacing": 2.0, "items": [
        {"id": "board", "outline": [[0, 0], [50, 0], [50, 30], [0, 30]], "quantity": copies}]}))
    return path


def timed_solve(kit: Path, budget: str, workers: int | None, out: Path) -> tuple[float, float, str]:
    """(wall seconds, occupancy, stderr) of one `hybridnest solve` process."""
    cmd = [sys.executable, "-m", "hybridnest", "solve", str(kit), "--budget", budget, "--out", str(out)]
    cmd += [] if workers is None else ["--workers", str(workers)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {p.stderr.strip()[-500:]}")
    return wall, json.loads(out.read_text())["occupancy"], p.stderr


def clear_kernel_cache() -> int:
    """Delete the numba cache files of hybridnest's kernels; returns how many."""
    from hybridnest.search.warmup import kernels

    files = {f for k in kernels() for f in glob.glob(os.path.join(k._cache._cache_path, "*.nb[ic]"))}
    for f in files:
        os.remove(f)
    return len(files)


def budget_table(budgets: list[float], workers: int | None, folder: Path, copies: list[int]) -> None:
    kits = [board_order(folder / f"board{n}.json", n) for n in copies] or \
        [ROOT / "examples" / "pcb4.json", ROOT / "examples" / "pcb8.json", dense_kit(folder / "dense.json"),
         dense_kit(folder / "dense20k.json", (20000, 20000, 20000)),
         gear_kit(folder / "gears.json"), many_kit(folder / "many.json")]
    timed_solve(ROOT / "examples" / "pcb4.json", "1", workers, folder / "warm.json")   # a warm kernel cache for every row
    print("| kit | budget | wall (process start to exit) | over budget | target | occupancy |")
    print("|---|---:|---:|---:|---:|---:|")
    worst = -math.inf
    for kit in kits:
        for b in budgets:
            wall, occ, _ = timed_solve(kit, f"{b:g}", workers, folder / f"{kit.stem}.solution.json")
            target = 0.5 if b >= 5 else 1.0
            worst = max(worst, wall - b - target)
            print(f"| {kit.stem} | {b:g} s | {wall:.2f} s | {wall - b:+.2f} s | +{target:g} s | {occ:.2%} |", flush=True)
    print(f"\nworst margin to target: {worst:+.2f} s ({'met' if worst <= 0 else 'MISSED'})")


def first_run(workers: int | None, folder: Path) -> None:
    kit = ROOT / "examples" / "pcb4.json"
    print(f"deleted {clear_kernel_cache()} cached kernel files")
    runs = [timed_solve(kit, "30s", workers, folder / f"run{k}.json") for k in range(2)]
    for name, (wall, occ, err) in zip(("first (cold cache)", "second (warm)"), runs):
        print(f"{name}: {occ:.2%} in {wall:.1f} s")
    print("first run's progress lines:\n  " + "\n  ".join(runs[0][2].strip().splitlines()))
    gap = 100 * (runs[0][1] - runs[1][1])
    print(f"first - warm: {gap:+.2f} pp ({'within' if abs(gap) <= 1 else 'NOT within'} 1 pp)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budgets", default="2,5,10", help="comma-separated seconds")
    ap.add_argument("--workers", type=int, default=None, help="default: the command's own default")
    ap.add_argument("--copies", default="", help="comma-separated copy counts of one board instead of the kits")
    ap.add_argument("--first-run", action="store_true", help="a cold first solve against a warm one")
    opts = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        if opts.first_run:
            first_run(opts.workers, Path(d))
        else:
            budget_table([float(b) for b in opts.budgets.split(",")], opts.workers, Path(d),
                         [int(n) for n in opts.copies.split(",") if n])


if __name__ == "__main__":
    main()
