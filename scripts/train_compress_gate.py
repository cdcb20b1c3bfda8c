"""Fit the compression gate (hybridnest/search/compress_gate.py) on the search's own compressions.

The plain search (no gate) solves training-split kits of the dataset for --moves moves of one
worker each; every compression with overlaps to separate gives its gate features and whether it
separated. The gate is a logistic regression on them; the script reports how well it ranks the
compressions of a kit it was not fitted on (each kit left out in turn: AUC, and what skipping
the slices judged below a few chances would have cost and saved), then fits all the kits and
writes the gate (by default the shipped one).

    python scripts/train_compress_gate.py data/polygons.npz --kits 4x1,8x1,3x5 --per-spec 6 [--moves 20000] [--config C.json]

A kit spec ITEMSxCOPIES draws ITEMS distinct training-split outlines, each in COPIES copies.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest.dataset import PolygonDataset  # noqa: E402
from hybridnest.search import driver  # noqa: E402
from hybridnest.search.compress_gate import SHIPPED, CompressionGate, auc  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402

THRESHOLDS = (0.1, 0.2, 0.3)
KIT_SEED = 777   # the kits of scripts/stop_headroom.py for the specs Nx1


def kit(dataset: Path, items: int, copies: int, k: int):
    inst = PolygonDataset(dataset).sample_kit(np.random.default_rng([items, k, KIT_SEED]), "train", items)
    return replace(inst, items=tuple(replace(it, quantity=copies) for it in inst.items))


def compressions(dataset: Path, items: int, copies: int, k: int, moves: int, cfg: SearchConfig) -> list[tuple]:
    """(features, separated, copy moves) of each compression with overlaps to separate."""
    rows = []
    hooks = driver.Hooks(on_compression=lambda x, separated, made: rows.append((x, separated, made)))
    driver.run_worker(kit(dataset, items, copies, k), 0, 0, None, moves, cfg, hooks=hooks)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path, help="the dataset (hybridnest dataset build)")
    ap.add_argument("--kits", default="4x1,8x1,3x5", help="kit specs ITEMSxCOPIES, comma-separated")
    ap.add_argument("--per-spec", type=int, default=6, help="kits of each spec")
    ap.add_argument("--moves", type=int, default=20000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--config", type=Path, help="the search's settings (JSON) whose compressions are fitted")
    ap.add_argument("--out", type=Path, default=SHIPPED)
    opts = ap.parse_args()
    cfg = SearchConfig.from_dict(json.loads(opts.config.read_text())) if opts.config else SearchConfig()
    specs = [tuple(map(int, s.split("x"))) for s in opts.kits.split(",")]
    runs = [(items, copies, k) for items, copies in specs for k in range(opts.per_spec)]
    found = Parallel(n_jobs=opts.jobs)(delayed(compressions)(opts.dataset, *run, opts.moves, cfg) for run in runs)
    group = np.concatenate([[i] * len(rows) for i, rows in enumerate(found)]).astype(int)
    x = np.array([r[0] for rows in found for r in rows])
    y = np.array([r[1] for rows in found for r in rows])
    made = np.array([r[2] for rows in found for r in rows], float)
    held_out = np.zeros(len(y))
    for g in range(len(runs)):
        held_out[group == g] = CompressionGate.fit(x[group != g], y[group != g]).chance(x[group == g])
    print("| kits | compressions | separated | failures' share of the copy moves | AUC, kit left out | "
          + " | ".join(f"below {t}: successes lost, copy moves saved" for t in THRESHOLDS) + " |")
    print("|---|---:|---:|---:|---:|" + "---:|" * len(THRESHOLDS))
    for name, of in [(f"{i}x{c}", np.isin(group, [g for g, r in enumerate(runs) if r[:2] == (i, c)]))
                     for i, c in specs] + [("all", np.ones(len(y), bool))]:
        p, s, m = held_out[of], y[of], made[of]
        cells = [f"{(s & (p < t)).sum() / s.sum():.1%}, {m[p < t].sum() / m.sum():.1%}" for t in THRESHOLDS]
        print(f"| {name} | {len(s)} | {s.mean():.1%} | {m[~s].sum() / m.sum():.1%} | {auc(p, s):.2f} | "
              + " | ".join(cells) + " |")
    gate = CompressionGate.fit(x, y)
    gate.save(opts.out, {"kits": opts.kits, "per_spec": opts.per_spec, "moves": opts.moves,
                         "config": str(opts.config or "the defaults"),
                         "compressions": int(len(y)), "auc_kit_left_out": round(auc(held_out, y), 3)})
    print(f"\nwrote {opts.out}")


if __name__ == "__main__":
    main()
