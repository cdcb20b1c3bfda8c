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
what the oracle's placements would cost were they paid for. The runs are appended to --out as
rows of a `hybridnest bench` CSV (columns `hybridnest` and `oracle:best-of-N`), so seeds add up
and scripts/prior_ablation.py tables them: per kit on the seeds' mean, the gap ± its standard
error and the kits better and worse.

    python scripts/ranking_headroom.py benchmarks/p4 --out benchmarks/results/ranking_headroom_p4.csv \
        [--moves 20000] [--draws 4] [--seed 0]
    python scripts/prior_ablation.py benchmarks/results/ranking_headroom_p4.csv
"""

from __future__ import annotations

import argparse
import csv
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
        return res.occupancy, time.perf_counter() - t0
    finally:
        proposals.relocate = PLAIN_RELOCATE


COLUMNS = ["tier", "kit", "seed", "solver", "moves", "workers", "occupancy", "wall_s", "valid", "solution"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", help="folders of instance JSON files (one tier each)")
    ap.add_argument("--out", type=Path, required=True, help="CSV the runs are appended to")
    ap.add_argument("--moves", type=int, default=20000)
    ap.add_argument("--draws", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    opts = ap.parse_args()
    cfg = SearchConfig()
    columns = {"hybridnest": PLAIN_RELOCATE, f"oracle:best-of-{opts.draws}": oracle_relocate(opts.draws)}
    new = not opts.out.exists()
    with opts.out.open("a", newline="") as f:
        rows = csv.DictWriter(f, COLUMNS)
        if new:
            rows.writeheader()
        for folder in opts.folders:
            for path in sorted(Path(folder).glob("*.json")):
                inst = load_instance(path)
                for solver, relocate in columns.items():
                    occupancy, seconds = solve(inst, opts.seed, opts.moves, cfg, relocate)
                    rows.writerow({"tier": Path(folder).name, "kit": path.stem, "seed": opts.seed, "solver": solver,
                                   "moves": opts.moves, "workers": 1, "occupancy": f"{occupancy:.6f}",
                                   "wall_s": f"{seconds:.1f}", "valid": 1, "solution": ""})
                    print(f"{path.stem} seed {opts.seed} {solver}: {100 * occupancy:.2f} % in {seconds:.1f} s",
                          flush=True)
                f.flush()


if __name__ == "__main__":
    main()
