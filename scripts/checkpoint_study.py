"""Checkpoints along training vs inference performance on the validation split (seed §5.3).

    python scripts/checkpoint_study.py CKPT.u*.pt --tier p4 --kits 16 --episodes 4 --out study.csv
    python scripts/checkpoint_study.py CKPT.u*.pt --instances KIT.json ... --episodes 32 --out study.csv

Kits: drawn from the dataset's validation split (data/polygons.npz), the same for every
checkpoint, or the given instances (a run trained on them: does PPO learn at all?). Also
evaluates an untrained policy (update 0) as the reference.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest.dataset import PolygonDataset  # noqa: E402
from hybridnest.instance import load_instance  # noqa: E402
from hybridnest.policy.actor_critic import ActorCritic  # noqa: E402
from hybridnest.policy.evaluate import evaluate, evaluate_file  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--tier", default="p4", choices=["p4", "p8"])
    ap.add_argument("--kits", type=int, default=16)
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--dataset", default=str(ROOT / "data" / "polygons.npz"))
    ap.add_argument("--instances", nargs="+", help="evaluate on these kits instead of the validation split")
    ap.add_argument("--out", default="checkpoint_study.csv")
    args = ap.parse_args()
    if args.instances:
        kits = [load_instance(p) for p in args.instances]
    else:
        d = PolygonDataset(args.dataset)
        rng = np.random.default_rng(123)
        kits = [d.sample_kit(rng, "validation", {"p4": 4, "p8": 8}[args.tier], name=f"val{k}")
                for k in range(args.kits)]
    torch.manual_seed(0)
    rows = [{"update": 0, "env_steps": 0, "checkpoint": "untrained",
             **evaluate(ActorCritic(), kits, episodes=args.episodes)}]
    for path in sorted(args.checkpoints):
        rows.append(evaluate_file(path, kits, episodes=args.episodes))
    with open(args.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["update", "env_steps", "checkpoint", "mean_best_occupancy", "start_occupancy",
                                           "mean_episode_gain", "polygon_spread"])
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in w.fieldnames})
            print(f"{r['checkpoint']}: update {r['update']}, mean best occupancy {r['mean_best_occupancy']:.4%} "
                  f"(constructive start {r['start_occupancy']:.4%}, mean episode gain {r['mean_episode_gain']:+.4%}, "
                  f"polygon spread {r['polygon_spread']:.4f})")


if __name__ == "__main__":
    main()
