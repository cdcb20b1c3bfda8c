"""Is there room for a learned ranking of the relocation's draws? (issue 20, "measure before building")

The priors raced so far rank the heuristic's own draws: a relocation draws `prior_moves` (copy,
rotation) pairs, or `prior_copies` copies and `prior_rotations` rotations, and takes the one a
checkpoint scores best (hybridnest/search/policy_proposals.py). No ranker can do better than an
oracle that places every draw and takes the least cost, and none can cost less than nothing.
So, per kit, the same search at the same number of moves (a fixed-move run: its placements and
the oracle's extra ones cost no budget), once as it is and once with every relocation the best
of --draws draws by their exact least-cost placement (ties: the first drawn). Its gap is what a
perfect, free ranker of relocation draws would add; where it is below issue 20's +0.3 pp, no
learned ranking of them can reach the target at any cost. Beside it the seconds each run took:
what the oracle's placements would cost were they paid for.

    python scripts/ranking_headroom.py benchmarks/p4 benchmarks/p8 [--moves 20000] [--draws 4] [--seed 0]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest import load_instance  # noqa: E402
from hybridnest.layout import copy_boxes  # noqa: E402
from hybridnest.search import proposals  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402
from hybridnest.search.driver import run_worker  # noqa: E402

PLAIN_RELOCATE = proposals.relocate


def oracle_relocate(draws: int):
    """`proposals.relocate` with its (copy, rotation) the best of `draws` heuristic draws, each
    placed exactly; the same acceptance (not worse than the layout's cost)."""
    def relocate(inst, cache, rotations, layout, cost, cfg, rng, prior=None):
        boxes = copy_boxes(inst, layout)
        best = None
        for _ in range(draws):
            c, rot = proposals.draw_move(inst, rotations, layout, cfg, rng, boxes)
            p = proposals.place_move(inst, cache, layout, c, rot, cfg, rng, boxes)
            if p is not None and (best is None or p.cost < best[2].cost):
                best = c, rot, p
        if best is None or not proposals.not_worse(best[2].cost, cost):
            return None
        c, rot, p = best
        return layout.moved(c, rot, p.translation), p.cost
    return relocate


def solve(inst, seed: int, moves: int, cfg: SearchConfig, relocate) -> tuple[float, float]:
    """(occupancy, seconds) of one worker's fixed-move search with `relocate` as its relocation."""
    proposals.relocate = relocate
    try:
        t0 = time.perf_counter()
        res = run_worker(inst, seed, 0, None, moves, cfg)
        return 100 * res.occupancy, time.perf_counter() - t0
    finally:
        proposals.relocate = PLAIN_RELOCATE


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", help="folders of instance JSON files (one tier each)")
    ap.add_argument("--moves", type=int, default=20000)
    ap.add_argument("--draws", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    opts = ap.parse_args()
    cfg = SearchConfig()
    print(f"| kit | as it is | best of {opts.draws} draws | gap (pp) | seconds: as it is, oracle |")
    print("|---|---:|---:|---:|---:|")
    for folder in opts.folders:
        gaps = []
        for path in sorted(Path(folder).glob("*.json")):
            inst = load_instance(path)
            plain, plain_s = solve(inst, opts.seed, opts.moves, cfg, PLAIN_RELOCATE)
            oracle, oracle_s = solve(inst, opts.seed, opts.moves, cfg, oracle_relocate(opts.draws))
            gaps.append(oracle - plain)
            print(f"| {path.stem} | {plain:.2f} % | {oracle:.2f} % | {gaps[-1]:+.2f} | {plain_s:.1f}, {oracle_s:.1f} |",
                  flush=True)
        se = statistics.stdev(gaps) / len(gaps) ** 0.5 if len(gaps) > 1 else float("nan")
        print(f"| **{Path(folder).name}** ({len(gaps)} kits) | | | **{statistics.mean(gaps):+.2f} ± {se:.2f}** "
              f"| better on {sum(g > 0 for g in gaps)}, worse on {sum(g < 0 for g in gaps)} |", flush=True)


if __name__ == "__main__":
    main()
