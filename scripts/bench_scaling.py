"""The cost curve: how a search's work grows with the number of copies (issue 21).

For 8, 24, 48, 96, 200 and 400 copies of the same two boards (a rounded rectangle and a round
board, 3:1, 2 mm spacing), one `hybridnest solve --budget B` each, one at a time: moves per
second per worker, NFPs computed, the largest resident memory of any of its processes, the
final occupancy and the time its anytime history (solution stats) first came within 1 % of it.
The last column is the reference: a move's cost at n copies against that at 24.

    python scripts/bench_scaling.py [--budget 30] [--workers 2] [--copies 8,24,48,96,200,400] [--config C]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
from make_examples import circle, rounded_rect  # noqa: E402


# runs a command and prints the largest resident memory of it and its processes (kB): a
# wrapper of its own, since RUSAGE_CHILDREN keeps the largest of all children ever waited for
MEASURED = ("import resource, subprocess, sys; code = subprocess.run(sys.argv[1:]).returncode; "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(code)")


def kit(copies: int) -> dict:
    rounds = max(1, copies // 4)
    return {"name": f"boards{copies}", "units": "mm", "spacing": 2.0, "items": [
        {"id": "board", "outline": rounded_rect(50.0, 30.0, 3.0), "quantity": copies - rounds},
        {"id": "round", "outline": circle(30.0), "quantity": rounds}]}


def run(copies: int, budget: float, workers: int, folder: Path, config: str | None = None) -> dict:
    path = folder / f"boards{copies}.json"
    path.write_text(json.dumps(kit(copies)))
    out = folder / f"boards{copies}.solution.json"
    solve = [sys.executable, "-m", "hybridnest", "solve", str(path), "--budget", f"{budget:g}",
             "--workers", str(workers), "--out", str(out), "--quiet"] + (["--config", config] if config else [])
    p = subprocess.run([sys.executable, "-c", MEASURED, *solve], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"{copies} copies: {p.stderr.strip()[-400:]}")
    rss_mb = int(p.stdout.split()[-1]) / 1024
    sol = json.loads(out.read_text())
    stats, final = sol["stats"], sol["occupancy"]
    within = next((t for t, occ in stats["history"] if occ >= 0.99 * final), float("nan"))
    return {"copies": copies, "moves_s": stats["moves"] / stats["wall_s"] / workers, "nfps": stats["nfps_computed"],
            "rss_mb": rss_mb, "occupancy": final, "within_1pc_s": within}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=30.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--copies", default="8,24,48,96,200,400")
    ap.add_argument("--config", help="search options as JSON, passed to every solve")
    opts = ap.parse_args()
    rows = []
    print("| copies | moves/s per worker | NFPs computed | max RSS | occupancy | within 1 % of it | move cost vs 24 |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as d:
        for n in (int(c) for c in opts.copies.split(",")):
            r = run(n, opts.budget, opts.workers, Path(d), opts.config)
            rows.append(r)
            ref = next((x["moves_s"] for x in rows if x["copies"] == 24), None)
            ratio = f"x{ref / r['moves_s']:.2f}" if ref else ""
            print(f"| {n} | {r['moves_s']:.0f} | {r['nfps']} | {r['rss_mb']:.0f} MB | {r['occupancy']:.2%} "
                  f"| {r['within_1pc_s']:.1f} s | {ratio} |", flush=True)


if __name__ == "__main__":
    main()
