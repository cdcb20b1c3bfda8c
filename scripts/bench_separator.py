"""What a separation costs as the number of copies grows (hybridnest/search/separator.py), on
the cost curve's two boards (scripts/bench_scaling.py's kit: 50 x 30 rounded rectangles and
30 mm rounds, 3:1, 2 mm spacing) in rows about as wide as they are tall. Per number of copies:
the set-up of a separation (`Overlaps`: every pair's loss, read for the pairs whose boxes meet),
median of --repeats; then --repeats compressions of a 2 % slice from that layout (seeds 0, 1,
...), each cut off after --cap seconds: copy moves per second over all of them, and the largest
resident memory so far.

    python scripts/bench_separator.py [--copies 24,96,400,1600,3200,12800] [--repeats 5] [--cap 5]
    cp scripts/bench_separator.py OTHER_CHECKOUT/scripts/ && cd OTHER_CHECKOUT && python scripts/bench_separator.py

With --kits, the same on each kit's own layout instead (one worker's first --layout-moves moves,
seed 0: a deterministic run, so a checkout whose moves are the same separates the same layouts
and makes the same copy moves; run both checkouts at once, one core each, to compare speeds):

    python scripts/bench_separator.py --kits ../shared/esicup/shapes1.json,benchmarks/p8/p8_03.json --repeats 12

(another commit: run the copy inside its checkout, whose root scripts/make_examples.py puts first
on sys.path; PYTHONPATH alone would still import this one)
"""

from __future__ import annotations

import argparse
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_scaling import kit  # noqa: E402

from hybridnest.instance import Instance, instance_from_dict, load_instance  # noqa: E402
from hybridnest.layout import Layout, layout_cost, rotated_box  # noqa: E402
from hybridnest.nfp_cache import NFPCache  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402
from hybridnest.search.driver import run_worker  # noqa: E402
from hybridnest.search.proposals import RotationProposal  # noqa: E402
from hybridnest.search.separator import Overlaps, compress  # noqa: E402
from hybridnest.verify import layout_problems  # noqa: E402

RATIO = 0.02


def square_rows(inst: Instance) -> Layout:
    """Every copy unturned in rows of their boxes, the spacing and 0.05 mm apart, rows as wide
    as the square of the boxes' total area."""
    gap = inst.spacing + 0.05
    boxes = [rotated_box(inst, int(k), 0.0) for k in inst.copies]
    width = sum((b[2] - b[0] + gap) * (b[3] - b[1] + gap) for b in boxes) ** 0.5
    out = Layout(np.zeros(len(boxes)), np.zeros((len(boxes), 2)))
    x = y = tallest = 0.0
    for c, b in enumerate(boxes):
        if x > 0 and x + b[2] - b[0] > width:
            x, y, tallest = 0.0, y + tallest + gap, 0.0
        out.translation[c] = (x - b[0], y - b[1])
        x, tallest = x + b[2] - b[0] + gap, max(tallest, b[3] - b[1])
    return out


def time_compressions(inst: Instance, layout: Layout, repeats: int, cap: float) -> str:
    """A table row's cells: the set-up's median, the compressions' time, copy moves, moves/s, max RSS."""
    cache, rotations = NFPCache(inst), RotationProposal(inst, SearchConfig())
    assert not layout_problems(inst, layout)
    cost = layout_cost(inst, layout)
    compress(inst, cache, rotations, layout, cost, RATIO, np.random.default_rng(10**6), lambda: True)  # NFPs, compile
    setups = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        Overlaps(inst, cache, layout)
        setups.append(time.perf_counter() - t0)
    spent, moves = 0.0, 0
    for seed in range(repeats):
        t0 = time.perf_counter()
        _, made = compress(inst, cache, rotations, layout, cost, RATIO, np.random.default_rng(seed),
                           lambda: time.perf_counter() > t0 + cap)
        spent, moves = spent + time.perf_counter() - t0, moves + made
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return f"{statistics.median(setups):.3f} s | {spent:.1f} s | {moves} | {moves / spent:.0f} | {rss:.0f} MB"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", default="24,96,400,1600,3200,12800")
    ap.add_argument("--kits", help="comma-separated kit files, each separated on its own layout (instead of --copies)")
    ap.add_argument("--layout-moves", type=int, default=3000, help="with --kits: the moves of the run making the layout")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cap", type=float, default=5.0, help="seconds at most per compression")
    args = ap.parse_args()
    print(f"| {'kit' if args.kits else 'copies'} | set-up | compressions | copy moves | moves/s | max RSS |")
    print("|---|---:|---:|---:|---:|---:|", flush=True)
    if args.kits:
        for path in args.kits.split(","):
            inst = load_instance(path)
            layout = run_worker(inst, 0, 0, None, args.layout_moves, SearchConfig()).layout
            print(f"| {Path(path).stem} | {time_compressions(inst, layout, args.repeats, args.cap)} |", flush=True)
        return
    for n in map(int, args.copies.split(",")):
        inst = instance_from_dict(kit(n))
        print(f"| {n} | {time_compressions(inst, square_rows(inst), args.repeats, args.cap)} |", flush=True)


if __name__ == "__main__":
    main()
