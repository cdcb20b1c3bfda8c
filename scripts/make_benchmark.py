"""Write the P4 and P8 benchmark kits (seed §3): 15 kits each, polygons drawn from the dataset's
test split only, free rotation, no spacing; and the Q kits (ours, not the seed's): 10 kits of 2-5
polygons in quantities of 10-24 copies in all, with spacing, as panel orders come.

    hybridnest dataset build --out data/polygons.npz
    python scripts/make_benchmark.py data/polygons.npz --out benchmarks
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from hybridnest.dataset import PolygonDataset  # noqa: E402
from make_orders import split_copies  # noqa: E402

TIERS = {"p4": 4, "p8": 8}
KITS = 15
SEED = 2026
MIN_VERTICES = 12      # the benchmark's outlines are the dataset's less trivial ones
SIZE = 10.0            # linear scale of a unit-area-factor polygon
Q_KITS, Q_SEED = 10, 2027
Q_DISTINCT = (2, 5)    # distinct polygons in a Q kit ...
Q_COPIES = (10, 24)    # ... and copies in all
Q_SPACINGS = (0.1, 0.25, 0.5)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("npz")
    ap.add_argument("--out", default="benchmarks")
    args = ap.parse_args()
    d = PolygonDataset(args.npz)
    rng = np.random.default_rng(SEED)
    for tier, n in TIERS.items():
        folder = Path(args.out) / tier
        folder.mkdir(parents=True, exist_ok=True)
        for k in range(KITS):
            name = f"{tier}_{k:02d}"
            inst = d.sample_kit(rng, "test", n, min_vertices=MIN_VERTICES, size=SIZE, name=name)
            doc = {"name": name, "units": "", "spacing": 0.0,
                   "items": [{"id": it.id, "outline": it.outline.tolist()} for it in inst.items]}
            (folder / f"{name}.json").write_text(json.dumps(doc) + "\n")
    rng = np.random.default_rng(Q_SEED)   # its own stream: the P4 / P8 kits stay as they were
    folder = Path(args.out) / "q"
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(Q_KITS):
        name = f"q_{k:02d}"
        inst = d.sample_kit(rng, "test", int(rng.integers(Q_DISTINCT[0], Q_DISTINCT[1] + 1)),
                            min_vertices=MIN_VERTICES, size=SIZE, name=name)
        total = int(rng.integers(Q_COPIES[0], Q_COPIES[1] + 1))
        counts = split_copies(total, len(inst.items), rng, least=1)
        doc = {"name": name, "units": "", "spacing": float(rng.choice(Q_SPACINGS)),
               "items": [{"id": it.id, "outline": it.outline.tolist(), "quantity": int(q)}
                         for it, q in zip(inst.items, counts)]}
        (folder / f"{name}.json").write_text(json.dumps(doc) + "\n")
    print(f"wrote {KITS} kits per tier {list(TIERS)} and {Q_KITS} Q kits under {args.out}/ from {args.npz} "
          f"(checksum {d.checksum[:16]}, seeds {SEED}, {Q_SEED})")


if __name__ == "__main__":
    main()
