"""Inference performance of a policy on held-out kits (seed §5.3): for every kit, `episodes`
episodes of `steps` steps from random constructive layouts, actions sampled from the policy;
a kit's score is the best occupancy reached. Also the mean gain of an episode (its peak minus
its start, over all episodes): the finer measure where a kit's best start is rarely passed. And
how far apart the policy holds the polygons of a layout (`polygon_spread`: the standard
deviation of h_i across a start layout's polygons, averaged): stage 1 cannot choose between
polygons it represents alike. All kits' episodes advance together (one forward pass per step for
the batch)."""

from __future__ import annotations

from pathlib import Path

import torch

from hybridnest.env import VecEnv
from hybridnest.instance import Instance

from .actor_critic import ActorCritic, load_policy, observation_batch
from .ppo import play


def polygon_spread(model: ActorCritic, observations: list) -> float:
    ob = observation_batch(observations, torch.device("cpu"))
    with torch.no_grad():
        h = model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
    return float(torch.stack([h[b][ob["mask"][b]].std(0).mean() for b in range(len(h))]).mean())


def evaluate(model: ActorCritic, kits: list[Instance], episodes: int = 4, steps: int = 80, seed: int = 0,
             env_workers: int = 2) -> dict:
    runs = [k for k in kits for _ in range(episodes)]
    envs = VecEnv(len(runs), env_workers, steps)
    try:
        gen = torch.Generator().manual_seed(seed)
        _, stats = play(model, envs, runs, [[seed, i] for i in range(len(runs))], steps, gen,
                        torch.device("cpu"), False)
    finally:
        envs.close()
    best = stats["peaks"].reshape(len(kits), episodes).max(axis=1)
    return {"mean_best_occupancy": float(best.mean()), "start_occupancy": stats["start_occupancy"],
            "mean_episode_gain": stats["peak_occupancy"] - stats["start_occupancy"],
            "polygon_spread": polygon_spread(model, stats["start_observations"]),
            "per_kit": best.tolist()}


def evaluate_file(path: str | Path, kits: list[Instance], **kw) -> dict:
    model, ckpt = load_policy(path)
    out = evaluate(model, kits, **kw)
    out.update(update=ckpt.get("update"), env_steps=ckpt.get("env_steps"), checkpoint=str(path))
    return out
