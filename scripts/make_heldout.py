"""Write the held-out tier benchmarks/heldout/ (deterministic, seed 2031): kits of the kinds a
user sends that no benchmark tier holds and nothing was tuned on. Read it to check that a
change holds beyond the tiers it was measured on; never tune on it.

- boards: 48 and 96 copies of 1-3 board types, some of kinds no other tier has (T boards,
  chamfered corners, hexagons, boards with a tab), 1-3 mm spacing;
- natural: 48 and 96 copies of 2-4 dataset test-split outlines not in any P4, P8 or Q kit, with
  spacing;
- mixed: 4-8 distinct test-split outlines in 1-3 copies each, with spacing.

    hybridnest dataset build --out data/polygons.npz
    python scripts/make_heldout.py data/polygons.npz [--out benchmarks/heldout] [--seed 2031]

Another --seed draws another set of such kits (a fresh check nothing was tuned on either).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))
from hybridnest.dataset import PolygonDataset  # noqa: E402
from make_orders import board, board_size, few_copies_kit, split_copies, write_kit  # noqa: E402

SEED = 2031
BOARD_COPIES = (48, 96, 96)
NATURAL_COPIES = (48, 96, 96)
MIXED_DISTINCT = (4, 6, 8)
BOARD_SPACINGS = (1.0, 2.0, 3.0)
NATURAL_SPACINGS = (0.1, 0.25, 0.5)
SIZE = 10.0
MIN_VERTICES = 12
NEW_KINDS = ("t", "chamfered", "hexagon", "tab")
OLD_KINDS = ("rounded", "round", "l", "u", "notched", "cutout")


def new_board(kind: str, rng: np.random.Generator) -> dict:
    """A board of a kind the order tier does not draw, lower-left near the origin, in mm."""
    w, h, t = board_size(rng, 25, 70)
    if kind == "t":     # a wide top bar on a narrow stem
        a, b = round((w - t) / 2, 1), round((w + t) / 2, 1)
        outline = [[a, 0], [b, 0], [b, h - t], [w, h - t], [w, h], [0, h], [0, h - t], [a, h - t]]
    elif kind == "chamfered":   # two corners cut at 45 degrees
        c = round(0.3 * h, 1)
        outline = [[c, 0], [w, 0], [w, h - c], [w - c, h], [0, h], [0, c]]
    elif kind == "hexagon":
        r = h / 2
        outline = [[round(r + r * math.cos(k * math.pi / 3), 4), round(r + r * math.sin(k * math.pi / 3), 4)]
                   for k in range(6)]
    else:               # a rectangle with a connector tab on one short side
        d = round(0.4 * h, 1)
        y0 = round((h - d) / 2, 1)
        outline = [[0, 0], [w, 0], [w, y0], [w + t, y0], [w + t, y0 + d], [w, y0 + d], [w, h], [0, h]]
    return {"outline": outline}


def boards(copies: int, rng: np.random.Generator, index: int) -> dict:
    types = int(rng.integers(1, 4))
    kinds = [str(rng.choice(NEW_KINDS))] + [str(k) for k in rng.choice(NEW_KINDS + OLD_KINDS, size=types - 1)]
    counts = split_copies(copies, types, rng)
    items = [{"id": f"{kind}{k}", **(new_board(kind, rng) if kind in NEW_KINDS else board(kind, rng)),
              "quantity": int(n)} for k, (kind, n) in enumerate(zip(kinds, counts))]
    return {"name": f"boards_{index:02d}_{copies}", "units": "mm",
            "spacing": float(rng.choice(BOARD_SPACINGS)), "items": items}


def used_outlines() -> set:
    """Every outline of the committed P4, P8 and Q kits, as a hashable key."""
    return {json.dumps(it["outline"]) for tier in ("p4", "p8", "q")
            for kit in (ROOT / "benchmarks" / tier).glob("*.json") for it in json.loads(kit.read_text())["items"]}


def fresh_kit(d: PolygonDataset, rng: np.random.Generator, n: int, used: set, name: str):
    while True:
        inst = d.sample_kit(rng, "test", n, min_vertices=MIN_VERTICES, size=SIZE, name=name)
        if not any(json.dumps(it.outline.tolist()) in used for it in inst.items):
            return inst


def natural(d: PolygonDataset, copies: int, rng: np.random.Generator, index: int, used: set) -> dict:
    name = f"natural_{index:02d}_{copies}"
    inst = fresh_kit(d, rng, int(rng.integers(2, 5)), used, name)
    counts = split_copies(copies, len(inst.items), rng)
    return {"name": name, "units": "", "spacing": float(rng.choice(NATURAL_SPACINGS)),
            "items": [{"id": it.id, "outline": it.outline.tolist(), "quantity": int(q)}
                      for it, q in zip(inst.items, counts)]}


def mixed(d: PolygonDataset, distinct: int, rng: np.random.Generator, index: int, used: set) -> dict:
    name = f"mixed_{index:02d}_{distinct}"
    return few_copies_kit(name, fresh_kit(d, rng, distinct, used, name), NATURAL_SPACINGS, rng)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("npz")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "heldout"))
    ap.add_argument("--seed", type=int, default=SEED)
    args = ap.parse_args()
    write_kits(args.npz, Path(args.out), args.seed)


def write_kits(npz: str, out: Path, seed: int = SEED) -> None:
    """The tier's nine kits, drawn from the dataset at `npz` with `seed`, as instance JSON in `out`."""
    d, used = PolygonDataset(npz), used_outlines()
    rng = np.random.default_rng(seed)
    kits = ([boards(c, rng, i) for i, c in enumerate(BOARD_COPIES)]
            + [natural(d, c, rng, i, used) for i, c in enumerate(NATURAL_COPIES)]
            + [mixed(d, n, rng, i, used) for i, n in enumerate(MIXED_DISTINCT)])
    for kit in kits:
        write_kit(out, kit)
        print(kit["name"], kit["spacing"], [(it["id"], it.get("quantity", 1)) for it in kit["items"]])


if __name__ == "__main__":
    main()
