"""Write the P4 and P8 benchmark kits (seed §3): 15 kits each, polygons drawn from the dataset's
test split only, free rotation, no spacing; the Q kits (ours, not the seed's): 10 kits of 2-5
polygons in quantities of 10-24 copies in all, with spacing, as panel orders come; and the M
kits, to tune on where a few copies of several outlines come (the held-out tier's mixed kits are
their check): 8 kits of 4-8 polygons of the training split, 1-3 copies each, with spacing.

    hybridnest dataset build --out data/polygons.npz
    python scripts/make_benchmark.py data/polygons.npz --out benchmarks
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from hybridnest.dataset import PolygonDataset  # noqa: E402
from make_orders import few_copies_kit, split_copies, write_kit  # noqa: E402

TIERS = {"p4": 4, "p8": 8}
KITS = 15
SEED = 2026
MIN_VERTICES = 12      # the benchmark's outlines are the dataset's less trivial ones
SIZE = 10.0            # linear scale of a unit-area-factor polygon
Q_KITS, Q_SEED = 10, 2027
Q_DISTINCT = (2, 5)    # distinct polygons in a Q kit ...
Q_COPIES = (10, 24)    # ... and copies in all
Q_SPACINGS = (0.1, 0.25, 0.5)
M_KITS, M_SEED = 8, 2028
M_DISTINCT = (4, 8)     # distinct polygons in an M kit, 1-3 copies each (make_orders.few_copies_kit)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("npz")
    ap.add_argument("--out", default="benchmarks")
    args = ap.parse_args()
    write_kits(args.npz, Path(args.out))


def write_kits(npz: str, out: Path) -> None:
    """Every tier's kits, drawn from the dataset at `npz`, as instance JSON under `out`."""
    d = PolygonDataset(npz)
    rng = np.random.default_rng(SEED)
    for tier, n in TIERS.items():
        for k in range(KITS):
            name = f"{tier}_{k:02d}"
            inst = d.sample_kit(rng, "test", n, min_vertices=MIN_VERTICES, size=SIZE, name=name)
            doc = {"name": name, "units": "", "spacing": 0.0,
                   "items": [{"id": it.id, "outline": it.outline.tolist()} for it in inst.items]}
            write_kit(out / tier, doc)
    rng = np.random.default_rng(Q_SEED)   # its own stream: the P4 / P8 kits stay as they were
    for k in range(Q_KITS):
        name = f"q_{k:02d}"
        inst = d.sample_kit(rng, "test", int(rng.integers(Q_DISTINCT[0], Q_DISTINCT[1] + 1)),
                            min_vertices=MIN_VERTICES, size=SIZE, name=name)
        total = int(rng.integers(Q_COPIES[0], Q_COPIES[1] + 1))
        counts = split_copies(total, len(inst.items), rng, least=1)
        doc = {"name": name, "units": "", "spacing": float(rng.choice(Q_SPACINGS)),
               "items": [{"id": it.id, "outline": it.outline.tolist(), "quantity": int(q)}
                         for it, q in zip(inst.items, counts)]}
        write_kit(out / "q", doc)
    rng = np.random.default_rng(M_SEED)
    for k in range(M_KITS):
        name = f"m_{k:02d}"
        inst = d.sample_kit(rng, "train", int(rng.integers(M_DISTINCT[0], M_DISTINCT[1] + 1)),
                            min_vertices=MIN_VERTICES, size=SIZE, name=name)
        write_kit(out / "m", few_copies_kit(name, inst, Q_SPACINGS, rng))
    print(f"wrote {KITS} kits per tier {list(TIERS)}, {Q_KITS} Q kits and {M_KITS} M kits under {out}/ from "
          f"{npz} (checksum {d.checksum[:16]}, seeds {SEED}, {Q_SEED}, {M_SEED})")


if __name__ == "__main__":
    main()
