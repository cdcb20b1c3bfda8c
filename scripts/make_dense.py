"""Write the dense-outline tier benchmarks/dense/ (deterministic, seed 2033): kits whose outlines
carry hundreds of vertices, as a full-resolution coastline or a CAD export with finely flattened
arcs does. Every other tier's outlines have at most 200 vertices; this one shows what a solve
costs per vertex (DESIGN §4: collision shapes of dense outlines are simplified).

- natural: GSHHS high-resolution land rings of the training split (the dataset keeps at most
  200 vertices, so these come from the rings themselves), simplified to 400-1200 vertices: 2-3
  outlines in 48 copies, and 6 distinct ones in 1-2 copies each, with spacing;
- boards: rounded boards whose arcs (corners, round mounting holes) are flattened to chords
  within 5 um, as a CAD export does: 48 + 24 copies, 2 mm spacing.

    python scripts/make_dense.py [--out benchmarks/dense]     # needs the [data] extra
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))
from hybridnest.dataset import SPLITS, split_of, unit_area  # noqa: E402
from hybridnest.geometry import oriented  # noqa: E402
from hybridnest.gshhs import land_rings, simplified  # noqa: E402
from make_examples import circle, rounded_rect  # noqa: E402
from make_orders import split_copies, write_kit  # noqa: E402

SEED = 2033
DENSE_VERTICES = (400, 1200)
SIZE = 10.0         # the linear scale of a unit-area outline, as the dataset's kits
SIZE_RATIO = 4.0    # largest / smallest area in a kit
NATURAL_SPACINGS = (0.1, 0.25)
CHORD_MM = 0.005    # a CAD export's arc flattening tolerance


def dense_pool() -> dict[int, np.ndarray]:
    """Training-split high-resolution land rings simplified to DENSE_VERTICES, at unit area, by
    their line in the GSHHS meta file."""
    pool = {}
    for ring in land_rings("h", min_points=DENSE_VERTICES[1]):
        if split_of(ring.lon, ring.lat) != SPLITS.index("train"):
            continue
        pts = simplified(ring.points, max_vertices=DENSE_VERTICES[1])
        if pts is None or len(pts) < DENSE_VERTICES[0]:
            continue
        pts = unit_area(oriented(pts, ccw=True))
        # a ring that pinches (meets itself at a vertex) is not simple: Sparrow refuses it
        if len(np.unique(np.round(pts * SIZE, 4), axis=0)) == len(pts):
            pool[ring.index] = pts
    return pool


def outlines(pool: dict[int, np.ndarray], rng: np.random.Generator, n: int) -> list[tuple[str, list]]:
    """n distinct outlines of the pool, at areas within SIZE_RATIO of each other."""
    picks = rng.choice(sorted(pool), size=n, replace=False)
    scales = SIZE * np.sqrt(rng.uniform(1, SIZE_RATIO, n))
    return [(f"h{int(k)}", np.round(pool[int(k)] * s, 4).tolist()) for k, s in zip(picks, scales)]


def natural_copies(pool: dict[int, np.ndarray], rng: np.random.Generator, copies: int) -> dict:
    picked = outlines(pool, rng, int(rng.integers(2, 4)))
    counts = split_copies(copies, len(picked), rng)
    return {"name": f"dense_natural_{copies}", "units": "", "spacing": float(rng.choice(NATURAL_SPACINGS)),
            "items": [{"id": k, "outline": o, "quantity": int(q)} for (k, o), q in zip(picked, counts)]}


def natural_mixed(pool: dict[int, np.ndarray], rng: np.random.Generator, distinct: int) -> dict:
    return {"name": f"dense_mixed_{distinct}", "units": "", "spacing": float(rng.choice(NATURAL_SPACINGS)),
            "items": [{"id": k, "outline": o, "quantity": int(rng.integers(1, 3))}
                      for k, o in outlines(pool, rng, distinct)]}


def arc_segments(r: float, degrees: float) -> int:
    """Segments of an arc of radius r flattened to chords within CHORD_MM of it."""
    return max(1, math.ceil(math.radians(degrees) / (2 * math.acos(1 - CHORD_MM / r))))


def dense_board(w: float, h: float, r: float, hole: float | None = None) -> dict:
    """A w x h board with corners of radius r and, given a hole diameter, a mounting hole near
    each corner."""
    board = {"outline": rounded_rect(w, h, r, arc=arc_segments(r, 90))}
    if hole:
        board["holes"] = [[[x + p[0], y + p[1]] for p in circle(hole, arc_segments(hole / 2, 360))[::-1]]     # holes clockwise
                          for x in (2 * hole, w - 2 * hole) for y in (2 * hole, h - 2 * hole)]
    return board


def boards() -> dict:
    big, small = dense_board(50, 30, 4, 3.2), dense_board(30, 20, 3)
    return {"name": "dense_boards_72", "units": "mm", "spacing": 2.0,
            "items": [{"id": "big", **big, "quantity": 48}, {"id": "small", **small, "quantity": 24}]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "dense"))
    args = ap.parse_args()
    pool, rng = dense_pool(), np.random.default_rng(SEED)
    kits = [natural_copies(pool, rng, 48), natural_mixed(pool, rng, 6), boards()]
    for kit in kits:
        write_kit(Path(args.out), kit)
        print(kit["name"], kit["spacing"], [(it["id"], len(it["outline"]), it.get("quantity", 1)) for it in kit["items"]])


if __name__ == "__main__":
    main()
