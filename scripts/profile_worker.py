"""Where one search worker's time goes: run `run_worker` on a kit under cProfile and print each
hybridnest function's share of the wall time, inclusive (with what it calls) and its own.
Numba kernels show as the Python function that calls them. Read it before making the search
faster: the moves per second at small kits are what decide the budget's yield there.

    python scripts/profile_worker.py benchmarks/p8/p8_03.json --budget 25 [--top 25]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import hybridnest  # noqa: E402
from hybridnest.instance import load_instance  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402
from hybridnest.search.driver import run_worker  # noqa: E402


PACKAGE = Path(hybridnest.__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kit")
    ap.add_argument("--budget", type=float, default=25.0, help="seconds of the one worker")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--top", type=int, default=25)
    args = ap.parse_args()
    inst = load_instance(args.kit)
    run_worker(inst, args.seed, 0, min(args.budget, 2.0), None, SearchConfig())   # numba's caches out of the reading
    profile = cProfile.Profile()
    t0 = time.perf_counter()
    profile.enable()
    res = run_worker(inst, args.seed, 0, args.budget, None, SearchConfig())
    profile.disable()
    wall = time.perf_counter() - t0
    print(f"{inst.name}: {res.moves} moves in {wall:.1f} s ({res.moves / wall:.0f}/s), "
          f"{res.nfps} NFPs computed, occupancy {100 * res.occupancy:.2f} %")
    stats = pstats.Stats(profile).stats   # (file, line, name) -> (calls, prim calls, own s, inclusive s, callers)
    ours = [(key, v) for key, v in stats.items() if Path(key[0]).resolve().is_relative_to(PACKAGE)]
    ours.sort(key=lambda kv: -kv[1][3])
    print(f"{'inclusive':>9} {'own':>6} {'calls':>9}  function")
    for (path, line, name), (_, calls, own, inclusive, _) in ours[:args.top]:
        where = Path(path).resolve().relative_to(PACKAGE)
        print(f"{100 * inclusive / wall:8.1f}% {100 * own / wall:5.1f}% {calls:9d}  {name} ({where}:{line})")


if __name__ == "__main__":
    main()
