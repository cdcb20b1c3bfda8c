"""Is there room for a learned proposal of the separator's poses? (issue 20, "measure before building")

The separator moves each colliding copy to the best of BOX_SAMPLES uniform and FOCUS_SAMPLES
focused sample poses, refined by coordinate descent (sparrow's Algorithm 6; hybridnest/search/
separator.py). A prior that proposes those samples can only pay if better samples make
separations succeed: so, per kit, the same compressions (the driver's slice ratios, seeds 0, 1,
...) of the full search's best layout after --moves moves of one worker, with the samples as
they are and --more times as many: how many separate (a smaller valid layout), the copy moves
they make and the seconds they take. If more samples raise the successes per copy move, a
proposal that puts the default's few samples where the many would find their best has room;
if not, the pose search is not where a prior can help.

With --cuts N, where the slice is taken instead: each kit's layout compressed with the slice at
N positions along each shrinkable axis (`compress(slice_at=...)`), each with --compressions
seeds (the driver's ratio draw, the same for every position), split in two halves. The position
that separates most often on the first half is scored on the second, against all positions'
mean there: if it separates more often, which slice to take is a choice a model could learn
from the layout; if not, where it succeeds is luck. Beside it the best axis on the first half
(how much of that is the axis alone) and two rules that read only the layout (the cut through
most gaps, the cut across fewest copies): what a learned choice has to beat.

    python scripts/separator_headroom.py benchmarks/p4 [--kits 15] [--compressions 20] [--moves 3000] [--more 4]
    python scripts/separator_headroom.py benchmarks/p4 --cuts 8 --compressions 6 [--checkpoint CKPT.pt]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import shapely

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest import load_instance  # noqa: E402
from hybridnest.layout import bounding_box, copy_boxes, layout_cost, placed_rings  # noqa: E402
from hybridnest.nfp_cache import NFPCache  # noqa: E402
from hybridnest.search import separator  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402
from hybridnest.search.driver import COMPRESS_RANGE, run_worker  # noqa: E402
from hybridnest.search.policy_proposals import PolicyProposer  # noqa: E402
from hybridnest.search.proposals import RotationProposal  # noqa: E402

PRIOR_SLICES = 8   # the head picks among this many random positions ...
HEAD_DRAWS = 200   # ... drawn this many times


def compressions(inst, layout, count: int, samples: tuple[int, int], cfg: SearchConfig) -> tuple[int, int, float]:
    """(successes, copy moves, seconds) of `count` compressions of `layout` with (uniform,
    focused) pose samples per copy move, seeds 0 .. count - 1, a fresh NFP cache warmed first."""
    default = separator.BOX_SAMPLES, separator.FOCUS_SAMPLES
    separator.BOX_SAMPLES, separator.FOCUS_SAMPLES = samples
    try:
        cache, rotations = NFPCache(inst), RotationProposal(inst, cfg)
        cost = layout_cost(inst, layout)
        separator.compress(inst, cache, rotations, layout, cost, cfg.compress_ratio, np.random.default_rng(10**6),
                           lambda: False)   # the layout's NFPs, outside the clock
        wins = moves = 0
        t0 = time.perf_counter()
        for seed in range(count):
            rng = np.random.default_rng(seed)
            ratio = cfg.compress_ratio * COMPRESS_RANGE ** -rng.random()
            step, made = separator.compress(inst, cache, rotations, layout, cost, ratio, rng, lambda: False)
            wins, moves = wins + (step is not None), moves + made
        return wins, moves, time.perf_counter() - t0
    finally:   # the next kit's search runs with the separator as it is
        separator.BOX_SAMPLES, separator.FOCUS_SAMPLES = default


def line_cover(inst, layout, cells: list[tuple[int, float]]) -> np.ndarray:
    """Per (axis, share) cell, the share of the cut line across the layout's box that runs
    inside copies: a slice through gaps shifts copies into room."""
    polys = shapely.union_all([shapely.Polygon(r[0], r[1:]) for c in range(len(inst.copies))
                               for r in [placed_rings(inst, layout, c)]])
    box = bounding_box(inst, layout)
    cover = []
    for axis, at in cells:
        v = box[axis] + at * (box[2 + axis] - box[axis])
        lo, hi = box[1 - axis], box[3 - axis]
        ends = [(v, lo), (v, hi)] if axis == 0 else [(lo, v), (hi, v)]
        cover.append(shapely.LineString(ends).intersection(polys).length / (hi - lo))
    return np.array(cover)


def cut_rows(paths: list[Path], cuts: int, seeds: int, moves: int, cfg: SearchConfig,
             checkpoint: str | None = None) -> None:
    """The --cuts measurement: per kit, separations per position on each half of the seeds, and
    on the second half those of the positions each rule picks (ties: their mean): the best
    position and the best axis on the first half, and two rules that read only the layout, the
    cut that runs least inside copies and the one that cuts the fewest copies' boxes. With a
    checkpoint, its slice head's pick among PRIOR_SLICES random positions (as `prior_slices`
    picks among its draws; the mean over HEAD_DRAWS draws), against those draws' mean."""
    half = seeds // 2
    rules = ("the first half's best position", "its best axis", "the emptiest cut", "the fewest copies cut")
    if checkpoint:
        rules += (f"the head's pick of {PRIOR_SLICES}",)
    totals = np.zeros(len(rules) + 2)
    print("| kit | positions | separated, first half | second half | " + " | ".join(rules) + " | hindsight |")
    print("|---|---:|---:|---:|" + "---:|" * (len(rules) + 1))
    for path in paths:
        inst = load_instance(path)
        layout = run_worker(inst, 0, 0, None, moves, cfg).layout
        cache, rotations = NFPCache(inst), RotationProposal(inst, cfg)
        cost = layout_cost(inst, layout)
        box = bounding_box(inst, layout)
        axes = separator.shrinkable_axes(inst, box)
        cells = [(axis, (i + 0.5) / cuts) for axis in axes for i in range(cuts)]
        wins = np.zeros((len(cells), 2 * half))
        for seed in range(2 * half):
            ratio = cfg.compress_ratio * COMPRESS_RANGE ** -np.random.default_rng([seed, 1]).random()
            for c, cell in enumerate(cells):
                step, _ = separator.compress(inst, cache, rotations, layout, cost, ratio, np.random.default_rng(seed),
                                             lambda: False, slice_at=cell)
                wins[c, seed] = step is not None
        first, second = wins[:, :half].mean(1), wins[:, half:].mean(1)
        axis = np.array([a for a, _ in cells])
        by_axis = np.array([first[axis == a].mean() for a in axis])
        boxes = copy_boxes(inst, layout)
        at = np.array([box[a] + share * (box[2 + a] - box[a]) for a, share in cells])
        spanned = np.array([((boxes[:, a] < v) & (boxes[:, 2 + a] > v)).sum() for (a, _), v in zip(cells, at)])
        cover = line_cover(inst, layout, cells)
        picks = [first == first.max(), by_axis == by_axis.max(), cover == cover.min(), spanned == spanned.min()]
        row = [second.mean()] + [second[p].mean() for p in picks]
        if checkpoint:
            # scored as `prior_slices` asks the head
            score = PolicyProposer(inst, checkpoint, cfg, 0).slice_scores(layout, cells)
            draws = np.random.default_rng(0)
            drawn = [draws.choice(len(cells), PRIOR_SLICES, replace=False) for _ in range(HEAD_DRAWS)]
            row.append(np.mean([second[d[np.argmax(score[d])]] for d in drawn]))
        row.append(second.max())
        totals += row
        print(f"| {path.stem} | {len(cells)} | {first.mean():.1%} | " + " | ".join(f"{v:.1%}" for v in row) + " |",
              flush=True)
    mean = totals / len(paths)
    print(f"\nsecond half, mean over kits: every position {mean[0]:.1%}; "
          + "; ".join(f"{r} {v:.1%}" for r, v in zip(rules, mean[1:])) + f"; hindsight {mean[-1]:.1%}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kits", help="a folder of instance JSON files")
    ap.add_argument("--kits", dest="count", type=int, default=15)
    ap.add_argument("--compressions", type=int, default=20)
    ap.add_argument("--moves", type=int, default=3000)
    ap.add_argument("--more", type=int, default=4)
    ap.add_argument("--cuts", type=int, default=0, help="measure the slice's position at this many per axis")
    ap.add_argument("--checkpoint", default=None, help="with --cuts: also score this checkpoint's slice head")
    opts = ap.parse_args()
    cfg = SearchConfig()
    if opts.cuts:
        cut_rows(sorted(Path(opts.kits).glob("*.json"))[:opts.count], opts.cuts, opts.compressions, opts.moves, cfg,
                 opts.checkpoint)
        return
    default = (separator.BOX_SAMPLES, separator.FOCUS_SAMPLES)
    settings = {"as they are": default, f"x{opts.more}": (default[0] * opts.more, default[1] * opts.more)}
    totals = {name: np.zeros(3) for name in settings}
    print("| kit | " + " | ".join(f"{n}: separated, copy moves, s" for n in settings) + " |")
    print("|---|" + "---:|" * len(settings))
    for path in sorted(Path(opts.kits).glob("*.json"))[:opts.count]:
        inst = load_instance(path)
        layout = run_worker(inst, 0, 0, None, opts.moves, cfg).layout
        cells = []
        for name, samples in settings.items():
            row = compressions(inst, layout, opts.compressions, samples, cfg)
            totals[name] += row
            cells.append(f"{row[0]}/{opts.compressions}, {row[1]}, {row[2]:.1f}")
        print(f"| {path.stem} | " + " | ".join(cells) + " |", flush=True)
    print("\n| pose samples | separated | copy moves | seconds | separated per 1000 copy moves | per minute |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, (wins, moves, seconds) in totals.items():
        print(f"| {name} | {wins:.0f} | {moves:.0f} | {seconds:.1f} | {1000 * wins / max(moves, 1):.2f} "
              f"| {60 * wins / max(seconds, 1e-9):.1f} |")


if __name__ == "__main__":
    main()
