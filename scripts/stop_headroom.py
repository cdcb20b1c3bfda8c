"""Can a compression that will fail be told early? (issue 20, "measure before building")

A compression shrinks an episode's box by a slice and separates the overlaps it made until
none are left, or until sparrow's strikes run out (SEPARATE_STRIKES strikes of SEPARATE_ROUNDS
rounds without progress: hybridnest/search/separator.py). Failures run to the last strike, so
they take most of the compression moves; a perfect early stop (`scripts/ranking_headroom.py
--decisions abort`) would give them back. A learned stop can only take that room if a failure
shows early. So: the plain search on training-split kits of the dataset (one worker, --moves
moves), every compression's overlap after each round of its separation recorded, then

- the caps: a compression given up after k copy moves per copy (`compress_moves` k), what
  share of the successes and of the compression moves it keeps;
- the predictor: at the first round past k copy moves per copy, a logistic regression on what
  the separator knows there (its overlap against the start's and against the least so far, the
  share of copies colliding, the rounds since the least, the last three rounds' trend, the
  slice's ratio and the copies), trained leaving each kit out in turn: its AUC on the left-out
  kit's compressions (0.5: no better than chance), and what stopping below a few predicted
  chances of success would keep.

    python scripts/stop_headroom.py data/polygons.npz --tier 8 --kits 6 [--moves 20000] [--checks 1,3,5]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest.dataset import PolygonDataset  # noqa: E402
from hybridnest.search import driver, separator  # noqa: E402
from hybridnest.search.compress_gate import CompressionGate, auc  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402

CAPS = (1, 2, 5, 10, 20)         # copy moves per copy
THRESHOLDS = (0.1, 0.2, 0.3)     # stop when the predicted chance of success is below this
TREND = 3                        # rounds back the trend feature looks


def record(inst, seed: int, moves: int) -> list[tuple[bool, float, np.ndarray]]:
    """(separated, slice ratio, rounds: (copy moves, total overlap, colliding copies) per row) of
    every compression of one worker's fixed-move search."""
    runs, rounds = [], []
    plain_least, plain_compress = separator.least_overlap, driver.compress

    def least_overlap(*args, **kwargs):
        return plain_least(*args, **kwargs, on_round=lambda *row: rounds.append(row))

    def compress(inst, cache, rotations, layout, cost, ratio, *args):
        rounds.clear()
        step, made = plain_compress(inst, cache, rotations, layout, cost, ratio, *args)
        if len(rounds) > 1:   # it had overlaps to separate
            runs.append((step is not None, ratio, np.array(rounds, float)))
        return step, made

    separator.least_overlap, driver.compress = least_overlap, compress
    try:
        driver.run_worker(inst, seed, 0, None, moves, SearchConfig())
    finally:
        separator.least_overlap, driver.compress = plain_least, plain_compress
    return runs


def features(rounds: np.ndarray, at: int, ratio: float, copies: int) -> list[float]:
    start, now = rounds[0, 1], rounds[at, 1]
    least = rounds[:at + 1, 1].min()
    since = at - int(np.argmin(rounds[:at + 1, 1]))
    back = rounds[max(at - TREND, 0), 1]
    tiny = 1e-12 * start
    return [np.log((now + tiny) / start), np.log((least + tiny) / start), rounds[at, 2] / copies, since,
            np.log((now + tiny) / (back + tiny)), np.log(ratio), np.log(copies)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path, help="the dataset (hybridnest dataset build)")
    ap.add_argument("--tier", type=int, default=8, help="outlines per kit")
    ap.add_argument("--kits", type=int, default=6)
    ap.add_argument("--moves", type=int, default=20000)
    ap.add_argument("--checks", default="1,3,5", help="copy moves per copy at which the predictor reads")
    opts = ap.parse_args()
    data = PolygonDataset(opts.dataset)
    comps = []   # (kit, copies, separated, ratio, rounds)
    for kit in range(opts.kits):
        inst = data.sample_kit(np.random.default_rng([opts.tier, kit, 777]), "train", opts.tier)
        runs = record(inst, 0, opts.moves)
        comps += [(kit, len(inst.copies), *run) for run in runs]
        print(f"kit {kit}: {len(runs)} compressions, {sum(r[0] for r in runs)} separated", flush=True)
    ok = np.array([c[2] for c in comps])
    made = np.array([c[4][-1, 0] for c in comps])
    copies = np.array([c[1] for c in comps])
    print(f"\n{len(comps)} compressions with overlaps to separate, {ok.mean():.1%} separated; the failures take "
          f"{made[~ok].sum() / made.sum():.1%} of the copy moves (median per copy: failures "
          f"{np.median(made[~ok] / copies[~ok]):.1f}, successes {np.median(made[ok] / copies[ok]):.1f})\n")
    print("| compress_moves | successes kept | copy moves kept |\n|---:|---:|---:|")
    for cap in CAPS:
        print(f"| {cap} | {(ok & (made <= cap * copies)).sum() / ok.sum():.1%} | "
              f"{np.minimum(made, cap * copies).sum() / made.sum():.1%} |")
    print("\n| read at (copy moves per copy) | compressions still going | separated of them | AUC, kit left out | "
          + " | ".join(f"stop below {t}: successes lost, moves saved" for t in THRESHOLDS) + " |")
    print("|---:|---:|---:|---:|" + "---:|" * len(THRESHOLDS))
    for check in map(float, opts.checks.split(",")):
        rows = []
        for kit, n, sep, ratio, rounds in comps:
            past = np.nonzero(rounds[:, 0] >= check * n)[0]
            if len(past) and past[0] < len(rounds) - 1:   # still separating after that round
                at = int(past[0])
                rows.append((kit, sep, features(rounds, at, ratio, n), rounds[-1, 0] - rounds[at, 0]))
        kits = np.array([r[0] for r in rows])
        y = np.array([r[1] for r in rows], float)
        x = np.array([r[2] for r in rows])
        rest = np.array([r[3] for r in rows])
        p = np.zeros(len(rows))
        for kit in np.unique(kits):
            p[kits == kit] = CompressionGate.fit(x[kits != kit], y[kits != kit]).chance(x[kits == kit])
        cells = [f"{((p < t) & (y == 1)).sum() / ok.sum():.1%}, {rest[p < t].sum() / made.sum():.1%}"
                 for t in THRESHOLDS]
        print(f"| {check:g} | {len(rows)} | {y.mean():.1%} | {auc(p, y):.2f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
