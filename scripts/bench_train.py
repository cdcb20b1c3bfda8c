"""Training throughput (issue: learned prior, target >= 200 env steps/s on P4 kits with 2 cores).

Runs ROLLOUTS rollouts of the PPO trainer's own `rollout` (the current policy acting, geometry
in --env-workers processes) and one PPO update on what they collected, and reports:
  env steps/s (all steps, warm-up included), the share of rollout time spent in geometry (the
  environment processes) vs the model (the learner's forward passes), and learner samples/s
  (minibatch samples through forward + backward per second).

    python scripts/bench_train.py [--tier p4] [--envs 16] [--env-workers 2] [--rollouts 3]

Kits: 4- (8-) item kits drawn from the dataset's train split when data/polygons.npz exists,
else the benchmark's kits. Ends with one JSON object on its last line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest import load_instance  # noqa: E402
from hybridnest.env import KitSource, VecEnv  # noqa: E402
from hybridnest.policy.actor_critic import ActorCritic  # noqa: E402
from hybridnest.policy.ppo import Args, _bf16, _Evaluate, advantages, flatten, ppo_update, rollout  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tier", default="p4", choices=["p4", "p8"])
    ap.add_argument("--envs", type=int, default=16)
    ap.add_argument("--env-workers", type=int, default=2)
    ap.add_argument("--rollouts", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None, help="torch threads of the learner (default: torch's)")
    ap.add_argument("--dataset", default=str(ROOT / "data" / "polygons.npz"))
    opts = ap.parse_args()
    if opts.threads:
        torch.set_num_threads(opts.threads)
    n_items = {"p4": 4, "p8": 8}[opts.tier]
    if Path(opts.dataset).exists():
        from hybridnest.dataset import PolygonDataset

        kits = KitSource(dataset=PolygonDataset(opts.dataset), split="train", n_items=n_items)
        source = f"dataset train split ({opts.dataset})"
    else:
        kits = KitSource([load_instance(p) for p in sorted((ROOT / "benchmarks" / opts.tier).glob("*.json"))])
        source = f"benchmarks/{opts.tier}"
    args = Args(num_envs=opts.envs, env_workers=opts.env_workers)
    device = torch.device("cpu")
    torch.manual_seed(0)
    model = ActorCritic()
    envs = VecEnv(args.num_envs, args.env_workers, args.episode_steps)
    bf16 = _bf16(args, device)
    try:
        rollout(model, envs, kits, args, 0, 0, device, bf16)   # warm-up: spawn, numba caches
        t0 = time.perf_counter()
        geometry = 0.0
        collected = []
        for u in range(opts.rollouts):
            steps, stats = rollout(model, envs, kits, args, 1 + u, 0, device, bf16)
            geometry += stats["geometry_s"]
            collected.append(steps)
        roll_s = time.perf_counter() - t0
    finally:
        envs.close()
    env_steps = opts.rollouts * args.steps_per_update
    adv, ret = advantages(collected[-1], args)
    data = flatten(collected[-1], adv, ret)
    optimizer = torch.optim.Adam(model.parameters(), lr=args.learning_rate, eps=args.adam_eps)
    learn_args = Args(**{**args.__dict__, "update_epochs": 1, "adv_filter": 0.0, "target_kl": 1e9})
    t1 = time.perf_counter()
    ppo_update(_Evaluate(model), optimizer, data, learn_args, 0, device, bf16)
    learn_s = time.perf_counter() - t1
    samples = len(data["advantage"])
    result = {"tier": opts.tier, "kits": source, "envs": opts.envs, "env_workers": opts.env_workers,
              "torch_threads": torch.get_num_threads(), "env_steps": env_steps,
              "env_steps_per_s": round(env_steps / roll_s, 1),
              "geometry_share": round(geometry / roll_s, 3), "model_share": round(1 - geometry / roll_s, 3),
              "learner_samples_per_s": round(samples / learn_s, 1), "learner_samples": samples}
    print(f"{env_steps} env steps in {roll_s:.1f}s: {result['env_steps_per_s']} steps/s "
          f"(geometry {result['geometry_share']:.0%}, model {result['model_share']:.0%}); "
          f"learner {result['learner_samples_per_s']} samples/s")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
