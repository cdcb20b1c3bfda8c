"""Write the panel-order benchmark tier benchmarks/orders/ (deterministic, seed 2028): what a
panelization user sends, a few board types in tens to hundreds of copies, 2 mm router spacing.

Each kit draws 1-4 board types (rounded rectangles, round boards, L and U boards, notched
boards, boards with a cut-out; sizes 15-80 mm) and splits its copies among them (every type at
least twice, the rest multinomial). Kits of 24, 48, 96, 96, 200 and 400 copies. Beside them,
kits of many copies of natural outlines (seed 2029, its own stream): 2-4 outlines drawn from the
committed P8 kits (the dataset's test split) in 48, 96 and 200 copies, spacing 0.25 or 0.5.

    python scripts/make_orders.py [--out benchmarks/orders]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))
from hybridnest.instance import Instance  # noqa: E402
from make_examples import circle, l_board, rounded_rect, u_board  # noqa: E402

SEED = 2028
COPIES = (24, 48, 96, 96, 200, 400)
SPACING = 2.0
NATURAL_SEED = 2029
NATURAL_COPIES = (48, 96, 200)
NATURAL_SPACINGS = (0.25, 0.5)
KINDS = ("rounded", "round", "l", "u", "notched", "cutout")


def board_size(rng: np.random.Generator, lo: float, hi: float) -> tuple[float, float, float]:
    """A board's width >= height, each drawn in [lo, hi] mm, and a strip width t for its arms,
    notches and frames (0.3-0.45 of the height), all to 0.1 mm."""
    w, h = (float(v) for v in np.round(rng.uniform(lo, hi, 2), 1))
    w, h = max(w, h), min(w, h)
    return w, h, round(float(rng.uniform(0.3, 0.45)) * h, 1)


def split_copies(copies: int, types: int, rng: np.random.Generator, least: int = 2) -> np.ndarray:
    """`copies` split among `types`: each at least `least`, the rest multinomial."""
    return least + rng.multinomial(copies - least * types, np.full(types, 1 / types))


def few_copies_kit(name: str, inst: Instance, spacings: tuple[float, ...], rng: np.random.Generator) -> dict:
    """A kit of the outlines of `inst` in 1-3 copies each, at a spacing drawn from `spacings`:
    what a user sends who needs a few of several parts (make_benchmark.py's M, make_heldout.py's mixed)."""
    return {"name": name, "units": "", "spacing": float(rng.choice(spacings)),
            "items": [{"id": it.id, "outline": it.outline.tolist(), "quantity": int(rng.integers(1, 4))}
                      for it in inst.items]}


def write_kit(folder: Path, kit: dict, indent: int | None = None) -> None:
    """`kit` as FOLDER/NAME.json."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{kit['name']}.json").write_text(json.dumps(kit, indent=indent) + "\n")


def board(kind: str, rng: np.random.Generator) -> dict:
    """One board type: outline (and holes) in mm, lower-left near the origin."""
    w, h, t = board_size(rng, 20, 80)
    if kind == "rounded":
        return {"outline": rounded_rect(w, h, round(float(rng.uniform(1, 4)), 1))}
    if kind == "round":
        return {"outline": circle(round(float(rng.uniform(15, 50)), 1))}
    if kind == "l":
        return {"outline": l_board(w, h, t)}
    if kind == "u":
        return {"outline": u_board(w, h, t)}
    if kind == "notched":   # a connector notch in the top edge
        a, b = round(0.35 * w, 1), round(0.65 * w, 1)
        return {"outline": [[0, 0], [w, 0], [w, h], [b, h], [b, h - t / 2], [a, h - t / 2], [a, h], [0, h]]}
    # a board with a rectangular cut-out (an enclosure window)
    return {"outline": rounded_rect(w, h, 2.0), "holes": [[[t, t], [t, h - t], [w - t, h - t], [w - t, t]]]}


def order(copies: int, rng: np.random.Generator, index: int) -> dict:
    types = int(rng.integers(1, 5))
    kinds = rng.choice(KINDS, size=types, replace=False)
    counts = split_copies(copies, types, rng)
    items = [{"id": f"{kind}{k}", **board(str(kind), rng), "quantity": int(n)}
             for k, (kind, n) in enumerate(zip(kinds, counts))]
    return {"name": f"order_{index:02d}_{copies}", "units": "mm", "spacing": SPACING, "items": items}


def natural(copies: int, rng: np.random.Generator, index: int) -> dict:
    outlines = [it["outline"] for kit in sorted((ROOT / "benchmarks" / "p8").glob("*.json"))
                for it in json.loads(kit.read_text())["items"]]
    types = int(rng.integers(2, 5))
    picked = rng.choice(len(outlines), size=types, replace=False)
    counts = split_copies(copies, types, rng)
    items = [{"id": f"natural{k}", "outline": outlines[int(i)], "quantity": int(n)}
             for k, (i, n) in enumerate(zip(picked, counts))]
    return {"name": f"natural_{index:02d}_{copies}", "units": "", "spacing": float(rng.choice(NATURAL_SPACINGS)),
            "items": items}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "orders"))
    out = Path(ap.parse_args().out)
    rng = np.random.default_rng(SEED)
    for index, copies in enumerate(COPIES):
        kit = order(copies, rng, index)
        write_kit(out, kit, indent=1)
        print(kit["name"], [(it["id"], it["quantity"]) for it in kit["items"]])
    rng = np.random.default_rng(NATURAL_SEED)
    for index, copies in enumerate(NATURAL_COPIES):
        kit = natural(copies, rng, index)
        write_kit(out, kit, indent=1)
        print(kit["name"], kit["spacing"], [(len(it["outline"]), it["quantity"]) for it in kit["items"]])


if __name__ == "__main__":
    main()
