"""The same search, timed against a reference checkout: a fixed-move run of one worker (the
same seed, the same moves) in this tree and in `--ref`, alternately, each in a fresh
interpreter. For an engine change that must not change what the search does: it prints each
kit's seconds in both trees, their ratio, and whether both ended at the very same layout.

    git clone -q /work/main /tmp/ref && git -C /tmp/ref checkout -q REF_COMMIT
    python scripts/bench_fixed_moves.py KIT.json... --ref /tmp/ref [--moves 3000] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# run in a fresh interpreter inside a tree: a warm-up run (numba's caches), then the timed one
RUN = """
import hashlib, json, sys, time
sys.path.insert(0, ".")
from hybridnest.instance import load_instance
from hybridnest.search.config import SearchConfig
from hybridnest.search.driver import run_worker
inst = load_instance(sys.argv[1])
run_worker(inst, 0, 0, None, 300, SearchConfig())
t0 = time.perf_counter()
res = run_worker(inst, int(sys.argv[3]), 0, None, int(sys.argv[2]), SearchConfig())
seconds = time.perf_counter() - t0
digest = hashlib.sha1(res.layout.translation.tobytes() + res.layout.rotation.tobytes()).hexdigest()
print(json.dumps({"s": seconds, "occupancy": res.occupancy, "layout": digest}))
"""


def timed(tree: Path, kit: str, moves: int, seed: int) -> dict:
    out = subprocess.run([sys.executable, "-c", RUN, str(Path(kit).resolve()), str(moves), str(seed)],
                         cwd=tree, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kits", nargs="+")
    ap.add_argument("--ref", required=True, help="a checkout of the reference commit")
    ap.add_argument("--moves", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=2, help="runs per tree and kit, alternating")
    args = ap.parse_args()
    print(f"{'kit':<16} {'ref s':>8} {'this s':>8} {'ratio':>6}  same layout  occupancy")
    ratios = []
    for kit in args.kits:
        runs = {"ref": [], "this": []}
        for _ in range(args.repeats):
            runs["ref"].append(timed(Path(args.ref), kit, args.moves, args.seed))
            runs["this"].append(timed(ROOT, kit, args.moves, args.seed))
        ref_s = statistics.median(r["s"] for r in runs["ref"])
        this_s = statistics.median(r["s"] for r in runs["this"])
        same = {r["layout"] for r in runs["ref"]} == {r["layout"] for r in runs["this"]}
        ratios.append(ref_s / this_s)
        print(f"{Path(kit).stem:<16} {ref_s:8.2f} {this_s:8.2f} {ref_s / this_s:6.2f}  {str(same):<11}  "
              f"{100 * runs['ref'][0]['occupancy']:.2f} / {100 * runs['this'][0]['occupancy']:.2f} %")
    print(f"speed-up, geometric mean over {len(ratios)} kits: "
          f"{statistics.geometric_mean(ratios):.2f}x")


if __name__ == "__main__":
    main()
