"""Is there room for a learned ranking of the heuristic's draws? (issue 20, "measure before building")

The priors raced so far rank the heuristic's own draws: a relocation draws `prior_moves` (copy,
rotation) pairs, or `prior_copies` copies and `prior_rotations` rotations, and takes the one a
checkpoint scores best (hybridnest/search/policy_proposals.py); `prior_rotations` also ranks the
rotations of compression and of the constructive starts. No ranker can do better than an oracle
that tries every draw exactly and takes the best, and none can cost less than nothing. So, per
kit, the same search at the same number of moves (a fixed-move run: the oracle's extra tries
cost no budget), once as it is and once with one decision point taking the best of --draws
draws where the heuristic takes one:

- `relocate`: a relocation's (copy, rotation), each placed at its least-cost point of ∂F; the
  least cost wins (ties: the first drawn), kept when not worse, as a relocation is.
- `separate`: the other rotation a separator's copy move tries, on items of more than
  FEW_ROTATIONS angles, ROTATE_SHARE of its moves (separator._other_rotations): the search's own
  `separator_rotations` set to N, so each of N drawn rotations' pose search runs and the least
  weighted overlap wins, as the separator already chooses between its current and one other.
- `construct` and `recreate`: the rotation of each copy a constructive start, or a
  ruin-and-recreate move, puts back: each drawn one is placed, the least cost wins.
- `ruin`: a whole ruin-and-recreate move, which copies it lifts included: the search's own
  `ruin_draws` set to N, so N such moves are made from the same layout and the least cost of
  those not worse wins.
- `start`: a whole constructive start (its order and rotations): N are built, the least panel
  cost starts the episode (where the critic would rank fresh starts, as `prior_elites` ranks the
  elites an episode restarts from).
- `elites`: the elite an episode restarts from: the search's own `elite_tournament` set to N, the
  best of N uniform draws by occupancy (the no-model control of `prior_elites`).
- `abort`: whether a compression goes on separating: one that will fail is given up at once,
  at the cost of one move where it made its copy moves (the ceiling of a learned early stop; a
  compression fails after SEPARATE_STRIKES strikes of rounds without progress; column
  `oracle:abort`).
- `budget`: no decision, the yardstick: the plain search given N times the moves, what a search
  N times as fast would reach (column `oracle:budget:xN`).

With --configs, a setting of the search's runs as a column of its own at the same fixed moves
(a decision's no-model control, with no machine-speed noise; a timed race with `hybridnest
bench` decides; `--decisions ''` for the settings alone).

Its gap is what a perfect, free ranker of that decision's draws would add; where it is below
issue 20's +0.3 pp, no learned ranking of them can reach the target at any cost. Beside it the
seconds each run took: what the oracle's tries would cost were they paid for. The runs are
appended to --out as rows of a `hybridnest bench` CSV (columns `hybridnest` and
`oracle:DECISION:best-of-N`), skipping those already there, so seeds and decisions add up and
scripts/prior_ablation.py tables them: per kit on the seeds' mean, the gap ± its standard error
and the kits better and worse.

    python scripts/ranking_headroom.py benchmarks/p4 --out benchmarks/results/ranking_headroom_p4.csv \
        [--decisions relocate,separate,construct,recreate,ruin] [--configs A.json,B.json] [--moves 20000] \
        [--draws 4] [--seed 0]
    python scripts/prior_ablation.py benchmarks/results/ranking_headroom_p4.csv
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest import construct as constructive  # noqa: E402
from hybridnest import load_instance  # noqa: E402
from hybridnest.forbidden import best_placement  # noqa: E402
from hybridnest.layout import copy_boxes, layout_cost  # noqa: E402
from hybridnest.search import driver, proposals  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402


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


def oracle_insert_copies(draws: int):
    """`construct.insert_copies` with each copy's rotation the best of `draws` draws, each placed
    exactly (the least placement cost wins; a try is a round of draws none of which fits)."""
    def insert_copies(inst, cache, draw_rotation, layout, order, present, rng, tries, has_rotation, aspect=None,
                      should_stop=None, window=None):
        cost = None
        for c in map(int, order):
            if should_stop is not None and should_stop():
                return None
            best = None
            for _ in range(tries):
                for _ in range(draws):
                    rot = draw_rotation(inst.copies[c], float(layout.rotation[c]) if has_rotation else None, rng)
                    p = best_placement(inst, cache, layout, c, rot, rng, present, aspect=aspect,
                                       window=None if window is None else window(c, rot))
                    if p is not None and (best is None or p.cost < best[1].cost):
                        best = rot, p
                if best is not None:
                    break
            else:
                return None
            rot, p = best
            layout.rotation[c], layout.translation[c], cost = rot, p.translation, p.cost
            present[c] = True
        return cost
    return insert_copies


def oracle_construct(draws: int):
    """`construct.construct` made `draws` times, the layout of least panel cost returned (None
    when the budget ended first)."""
    def construct(inst, cache, draw_rotation, rng, aspect=None, should_stop=None):
        made = [constructive.construct(inst, cache, draw_rotation, rng, aspect, should_stop) for _ in range(draws)]
        if any(layout is None for layout in made):
            return None
        return min(made, key=lambda layout: layout_cost(inst, layout))
    return construct


def oracle_compress(draws: int):
    """`separator.compress` whose failures cost one move: the compression is given up before its
    copy moves, as a perfect early stop would (`draws` unused)."""
    plain = driver.compress

    def compress(*args, **kwargs):
        step, made = plain(*args, **kwargs)
        return step, (1 if step is None and made > 0 else made)
    return compress


# decision -> (module, name of the function the oracle stands in for, the oracle given draws);
# `separate`, `ruin` and `elites` need none: a setting of the search's is their best of N
PATCHES = {
    "relocate": (proposals, "relocate", oracle_relocate),
    "construct": (constructive, "insert_copies", oracle_insert_copies),
    "recreate": (proposals, "insert_copies", oracle_insert_copies),
    "start": (driver, "construct", oracle_construct),
    "abort": (driver, "compress", oracle_compress),
}
SETTINGS = {"separate": "separator_rotations", "ruin": "ruin_draws", "elites": "elite_tournament"}
DECISIONS = ["relocate", "separate", "construct", "recreate", "ruin", "start", "elites", "abort", "budget"]


@contextlib.contextmanager
def oracle(decision: str | None, draws: int, cfg: SearchConfig):
    """The search's config with `decision`'s draws ranked by the oracle (None: as it is); a
    stood-in function is put back after."""
    if decision not in PATCHES:
        yield cfg if decision in (None, "budget") else replace(cfg, **{SETTINGS[decision]: draws})
        return
    module, name, make = PATCHES[decision]
    plain = getattr(module, name)
    setattr(module, name, make(draws))
    try:
        yield cfg
    finally:
        setattr(module, name, plain)


def solve(inst, seed: int, moves: int, cfg: SearchConfig, decision: str | None, draws: int) -> tuple[float, float]:
    """(occupancy, seconds) of one worker's fixed-move search, `decision` ranked by the oracle
    (`budget`: `draws` times the moves)."""
    with oracle(decision, draws, cfg) as ranked:
        t0 = time.perf_counter()
        res = driver.run_worker(inst, seed, 0, None, moves * draws if decision == "budget" else moves, ranked)
        return res.occupancy, time.perf_counter() - t0


def column(decision: str, draws: int) -> str:
    """The solver column of a decision's runs."""
    if decision == "abort":
        return "oracle:abort"
    return f"oracle:{decision}:" + (f"x{draws}" if decision == "budget" else f"best-of-{draws}")


COLUMNS = ["tier", "kit", "seed", "solver", "moves", "workers", "occupancy", "wall_s", "valid", "solution"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", help="folders of instance JSON files (one tier each)")
    ap.add_argument("--out", type=Path, required=True, help="CSV the runs are appended to (those there are kept)")
    ap.add_argument("--decisions", default="relocate", help=f"comma-separated, of {', '.join(DECISIONS)}")
    ap.add_argument("--moves", type=int, default=20000)
    ap.add_argument("--draws", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--configs", default="", help="comma-separated search settings (JSON files), each run as a "
                    "column of its own beside the plain search, as `hybridnest bench --solvers hybridnest:FILE`")
    opts = ap.parse_args()
    decisions = [d for d in opts.decisions.split(",") if d]
    if unknown := set(decisions) - set(DECISIONS):
        ap.error(f"unknown decisions: {', '.join(sorted(unknown))} (known: {', '.join(DECISIONS)})")
    plain = SearchConfig()
    # solver column -> (decision the oracle ranks or None, the search's settings)
    columns = {"hybridnest": (None, plain)} | {column(d, opts.draws): (d, plain) for d in decisions} | {
        f"hybridnest:{path}": (None, SearchConfig.from_dict(json.loads(Path(path).read_text())))
        for path in opts.configs.split(",") if path}
    done = set()
    if opts.out.exists():
        done = {(r["kit"], r["seed"], r["solver"], r["moves"]) for r in csv.DictReader(opts.out.open())}
    with opts.out.open("a", newline="") as f:
        rows = csv.DictWriter(f, COLUMNS)
        if not done:
            rows.writeheader()
        for folder in opts.folders:
            for path in sorted(Path(folder).glob("*.json")):
                inst = load_instance(path)
                for solver, (decision, cfg) in columns.items():
                    if (path.stem, str(opts.seed), solver, str(opts.moves)) in done:
                        continue
                    occupancy, seconds = solve(inst, opts.seed, opts.moves, cfg, decision, opts.draws)
                    rows.writerow({"tier": Path(folder).name, "kit": path.stem, "seed": opts.seed, "solver": solver,
                                   "moves": opts.moves, "workers": 1, "occupancy": f"{occupancy:.6f}",
                                   "wall_s": f"{seconds:.1f}", "valid": 1, "solution": ""})
                    f.flush()
                    print(f"{path.stem} seed {opts.seed} {solver}: {100 * occupancy:.2f} % in {seconds:.1f} s",
                          flush=True)


if __name__ == "__main__":
    main()
