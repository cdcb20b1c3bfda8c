"""How long the exact verifier (`hybridnest.verify.layout_problems`) takes on panel orders of n
copies of one 50 x 30 board at 2 mm spacing, in shelves. A solve verifies every anytime layout
it writes and its final one, so this is paid again and again on large orders.

    python scripts/bench_verify.py [--copies 100,400,1600,6400]
    PYTHONPATH=OTHER_CHECKOUT python scripts/bench_verify.py   # the same at another commit
"""

from __future__ import annotations

import argparse
import time

from hybridnest.instance import instance_from_dict
from hybridnest.lattice import shelf_layout
from hybridnest.verify import layout_problems


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", default="100,400,1600,6400")
    args = ap.parse_args()
    print("| copies | layout_problems | problems |\n|---:|---:|---:|")
    for n in map(int, args.copies.split(",")):
        inst = instance_from_dict({"spacing": 2.0, "items": [
            {"id": "board", "outline": [[0, 0], [50, 0], [50, 30], [0, 30]], "quantity": n}]})
        layout = shelf_layout(inst)
        layout_problems(inst, layout)   # the kernels' first call compiles
        t0 = time.perf_counter()
        problems = layout_problems(inst, layout)
        print(f"| {n} | {time.perf_counter() - t0:.3f} s | {len(problems)} |")


if __name__ == "__main__":
    main()
