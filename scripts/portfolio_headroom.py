"""How much a per-kit choice of search configuration could lift the search (issue 20's next design:
a prior that reads the kit once and picks how the budget is spent). Before anything learns the
choice, this measures whether there is one to learn.

Each drawn training-split kit is solved by every configuration of a small portfolio, at two seeds,
one worker each for the same wall-clock budget. Then, over the kits:

- each configuration's mean gap to the default (a configuration better everywhere is tuning, not
  a per-kit choice);
- the oracle: the configuration best on one seed, scored on the other seed against the default
  (both ways round). Scoring on the other seed removes the max-of-noise bias, so this is what a
  selector that knew each kit's preference exactly as well as one seed shows it could gain;
- how often the two seeds agree on the best configuration, against chance.

    python scripts/portfolio_headroom.py --tier 4 --kits 30 --budget 12 --out benchmarks/results/portfolio_p4.csv

It resumes: kits already in --out are not solved again.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

PORTFOLIO = {   # name -> SearchConfig overrides; "default" first
    "default": {},
    "compress": {"compress_share": 0.8},
    "relocate": {"compress_share": 0.2},
    "elites": {"elite_rate": 0.6, "final_share": 0.4},
}
SEEDS = (0, 1)
FIELDS = ["kit", "name", "config", "seed", "occupancy", "moves"]


def solve_kit(dataset: Path, tier: int, index: int, budget_s: float) -> list[dict]:
    """Kit `index` of the tier (drawn from its own seed) under every configuration and seed."""
    from hybridnest.dataset import PolygonDataset
    from hybridnest.search.config import SearchConfig
    from hybridnest.search.driver import run_worker

    inst = PolygonDataset(dataset).sample_kit(np.random.default_rng([tier, index, 95]), "train", tier)
    rows = []
    for name, overrides in PORTFOLIO.items():
        cfg = SearchConfig.from_dict(overrides)
        for seed in SEEDS:
            res = run_worker(inst, seed, 0, budget_s, None, cfg)
            rows.append({"kit": index, "name": "-".join(it.id for it in inst.items), "config": name, "seed": seed,
                         "occupancy": f"{res.occupancy:.6f}", "moves": res.moves})
    return rows


def headroom(path: Path) -> dict:
    """The numbers the module's note lists, over the kits of `path` solved by every configuration
    at every seed: `kits`, `mean` and `gap` (pp against default) and `better` / `worse` per
    configuration, `oracle` (pp), `oracle_better` / `oracle_worse` (of 2 x kits), `seed_sd` (pp,
    the default's seed 1 - seed 0 per kit) and `agree` (share of kits)."""
    occ: dict[int, dict[tuple[str, int], float]] = {}
    for row in csv.DictReader(path.open()):
        occ.setdefault(int(row["kit"]), {})[row["config"], int(row["seed"])] = float(row["occupancy"])
    kits = sorted(k for k, v in occ.items() if len(v) == len(PORTFOLIO) * len(SEEDS))
    names = list(PORTFOLIO)
    table = np.array([[[occ[k][n, s] for s in SEEDS] for n in names] for k in kits])   # kit, config, seed
    gap = 100 * (table - table[:, :1]).mean(axis=2)
    rows = np.arange(len(kits))
    oracle = np.concatenate([100 * (table[rows, table[:, :, a].argmax(axis=1), b] - table[:, 0, b])
                             for a, b in ((0, 1), (1, 0))])
    return {"kits": len(kits), "mean": dict(zip(names, 100 * table.mean(axis=(0, 2)))),
            "gap": dict(zip(names, gap.mean(axis=0))), "better": dict(zip(names, (gap > 0).sum(axis=0))),
            "worse": dict(zip(names, (gap < 0).sum(axis=0))), "oracle": float(oracle.mean()),
            "oracle_better": int((oracle > 0).sum()), "oracle_worse": int((oracle < 0).sum()),
            "seed_sd": float(100 * (table[:, 0, 1] - table[:, 0, 0]).std()),
            "agree": float((table[:, :, 0].argmax(axis=1) == table[:, :, 1].argmax(axis=1)).mean())}


def report(path: Path) -> None:
    h = headroom(path)
    print(f"{path}: {h['kits']} kits, {len(PORTFOLIO)} configurations x {len(SEEDS)} seeds")
    for n in PORTFOLIO:
        print(f"  {n:10s} mean {h['mean'][n]:.2f} %  gap to default {h['gap'][n]:+.2f} pp "
              f"(better/worse {h['better'][n]}/{h['worse'][n]})")
    print(f"  oracle (best on one seed, scored on the other): {h['oracle']:+.2f} pp against default "
          f"(better/worse {h['oracle_better']}/{h['oracle_worse']} of {2 * h['kits']})")
    print(f"  default seed 1 - seed 0 per kit: sd {h['seed_sd']:.2f} pp")
    print(f"  seeds agree on the best configuration on {h['agree']:.0%} of kits (chance {1 / len(PORTFOLIO):.0%})")


def main() -> None:
    from joblib import Parallel, delayed

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tier", type=int, default=4, help="distinct outlines per kit (the P4 / P8 tiers)")
    ap.add_argument("--kits", type=int, default=30)
    ap.add_argument("--budget", type=float, default=12.0, help="seconds per solve, one worker")
    ap.add_argument("--dataset", type=Path, default=Path("data/polygons.npz"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--report", action="store_true", help="only read --out")
    opts = ap.parse_args()
    if not opts.report:
        done = {int(r["kit"]) for r in csv.DictReader(opts.out.open())} if opts.out.exists() else set()
        todo = [k for k in range(opts.kits) if k not in done]
        fresh = not opts.out.exists()
        with opts.out.open("a", newline="") as f:
            w = csv.DictWriter(f, FIELDS)
            if fresh:
                w.writeheader()
            for rows in Parallel(n_jobs=opts.jobs, return_as="generator")(
                    delayed(solve_kit)(opts.dataset, opts.tier, k, opts.budget) for k in todo):
                w.writerows(rows)
                f.flush()
    report(opts.out)


if __name__ == "__main__":
    main()
