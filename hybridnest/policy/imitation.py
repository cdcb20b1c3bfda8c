"""Imitation warm start: before PPO, the policy learns a teacher's choices.

The seed trains from scratch for 10^10 steps on 8 GPUs; on 2 CPU cores the max-reward is too
sparse for a random policy to find (almost every random move worsens a greedy constructive
layout). So a fresh run first clones a teacher: the copy it moved, the relative rotation bin and
the ∂F point nearest to where it went. The teacher is handed to `ppo.train` as a sampler (the
search's heuristic is hybridnest/search/teacher.py), so the arrows run one way: search -> policy
-> core. Then PPO improves on that prior with the seed's MDP unchanged; optionally the same
cross-entropy stays in PPO's loss (`Args.imitation_coef`), so the prior is not washed out while
the sparse max-reward is still being found. Samples drawn ahead of training (`hybridnest teach`,
hybridnest/search/teacher.py's `store_samples`) are read back by `stored_samples`.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import torch

from hybridnest.env import PATCH
from hybridnest.errors import InputError

from .actor_critic import ActorCritic, boundary_batch, observation_batch


def imitation_batch(samples: list[dict]) -> dict:
    """The heuristic's states and choices as one padded batch (the input of `model.evaluate`)."""
    assert all(s["place"] < len(s["bound"].points) and s["place"] // PATCH < len(s["bound"].valid) for s in samples)
    data = {**observation_batch([s["obs"] for s in samples]), **boundary_batch([s["bound"] for s in samples])}
    for key in ("item", "rotation", "place"):
        data[key] = torch.tensor([s[key] for s in samples])
    return data


def stored_samples(folder: str | Path, count: int) -> list[dict]:
    """The first `count` samples stored in `folder` (its shards in order, as `hybridnest teach`
    wrote them)."""
    out: list[dict] = []
    for shard in sorted(Path(folder).glob("shard_*.pkl")):
        if len(out) >= count:
            break
        out += pickle.loads(shard.read_bytes())
    if len(out) < count:
        raise InputError(f"{folder}: {len(out)} samples stored, {count} asked (run `hybridnest teach` further)")
    return out[:count]


def imitation_loss(out: dict) -> torch.Tensor:
    """Cross-entropy of the heuristic's three choices, from `model.evaluate`'s output."""
    return -out["logp"].float().mean()


def imitate(model: ActorCritic, data: dict, epochs: int, lr: float, minibatch: int, seed: int,
            log=print) -> list[float]:
    """Clone the heuristic on an `imitation_batch`; returns the mean loss of every epoch."""
    size = len(data["item"])
    opt = torch.optim.Adam(model.parameters(), lr=lr, eps=1e-5)
    gen = torch.Generator().manual_seed(seed)
    losses = []
    model.train()
    for epoch in range(epochs):
        order = torch.randperm(size, generator=gen)
        total = 0.0
        for start in range(0, size, minibatch):
            idx = order[start:start + minibatch]
            loss = imitation_loss(model.evaluate({k: v[idx] for k, v in data.items()}))
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 0.5)
            opt.step()
            total += loss.item() * len(idx)
        losses.append(total / size)
        log(f"imitation epoch {epoch + 1}/{epochs}: loss {losses[-1]:.3f}")
    return losses
