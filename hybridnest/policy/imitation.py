"""Imitation warm start: before PPO, the policy learns a teacher's choices.

The seed trains from scratch for 10^10 steps on 8 GPUs; on 2 CPU cores the max-reward is too
sparse for a random policy to find (almost every random move worsens a greedy constructive
layout). So a fresh run first clones a teacher: the copy it moved, the relative rotation bin and
the ∂F point nearest to where it went. The teacher is handed to `ppo.train` as a sampler (the
search's heuristic is hybridnest/search/teacher.py), so the arrows run one way: search -> policy
-> core. Then PPO improves on that prior with the seed's MDP unchanged; optionally the same
cross-entropy stays in PPO's loss (`Args.imitation_coef`), so the prior is not washed out while
the sparse max-reward is still being found. Samples drawn ahead of training (`hybridnest teach`,
hybridnest/search/teacher.py's `store_samples`) are read back by `stored_samples`. A teacher of
candidates (the `ranking` teacher: several relocations per state, each with the gain it would
make) trains the stage-1 heads to score which of them pays (a listwise loss, `imitation_loss`);
a teacher of options (the `elites` teacher: several layouts an episode could start from, the
best marked) trains V to rank them by the same loss, and the `slices` teacher (a layout's
candidate compression slices, each with the share of its compressions that separated) the
slice head.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import torch

from hybridnest.env import PATCH
from hybridnest.errors import InputError

from .actor_critic import ActorCritic, boundary_batch, observation_batch


def imitation_batch(samples: list[dict]) -> dict:
    """A teacher's states and choices as one padded batch: the moves it made (`item`, `rotation`,
    `place`: the input of `model.evaluate`), or for the `ranking` teacher each state's candidate
    moves and the share of the target each gets (`candidates`, `target`: of
    `model.candidate_scores`; the target is spread evenly over the best ones)."""
    if "options" in samples[0]:
        return option_batch(samples)
    if "slices" in samples[0]:
        return slice_batch(samples)
    data = observation_batch([s["obs"] for s in samples])
    if "candidates" in samples[0]:
        best = np.stack([s["best"] for s in samples])
        data["candidates"] = torch.from_numpy(np.stack([s["candidates"] for s in samples]).astype(np.int64))
        data["target"] = torch.from_numpy(best / best.sum(axis=1, keepdims=True)).float()
        return data
    assert all(s["place"] < len(s["bound"].points) and s["place"] // PATCH < len(s["bound"].valid) for s in samples)
    data.update(boundary_batch([s["bound"] for s in samples]))
    for key in ("item", "rotation", "place"):
        data[key] = torch.tensor([s[key] for s in samples])
    return data


def option_batch(samples: list[dict]) -> dict:
    """The `elites` teacher's choices as one batch: each sample's options as observations (B, K,
    ...), padded to the most options by repeats of its first, `option_mask` (B, K) marking the
    real ones, and `target` spread evenly over its best ones."""
    k = max(len(s["options"]) for s in samples)
    padded = [s["options"] + [s["options"][0]] * (k - len(s["options"])) for s in samples]
    flat = observation_batch([o for options in padded for o in options])
    data = {name: t.reshape(len(samples), k, *t.shape[1:]) for name, t in flat.items()}
    best = np.zeros((len(samples), k))
    for b, s in enumerate(samples):
        best[b, :len(s["best"])] = s["best"]
    data["option_mask"] = torch.from_numpy(np.arange(k)[None, :] < np.array([len(s["options"]) for s in samples])[:, None])
    data["target"] = torch.from_numpy(best / best.sum(axis=1, keepdims=True)).float()
    return data


def slice_batch(samples: list[dict]) -> dict:
    """The `slices` teacher's layouts as one batch: observations, each layout's candidate slices
    (`slices` (B, K, N, F), padded by repeats of its first, `slice_mask` marking the real ones)
    and `target`, the share of each slice's compressions that separated, normalized over its
    layout's slices."""
    data = observation_batch([s["obs"] for s in samples])
    k, n = max(len(s["separated"]) for s in samples), data["mask"].shape[1]
    slices = np.zeros((len(samples), k, n, samples[0]["slices"].shape[-1]), np.float32)
    target = np.zeros((len(samples), k))
    for b, s in enumerate(samples):
        m, copies = s["slices"].shape[:2]
        slices[b, :, :copies] = s["slices"][np.where(np.arange(k) < m, np.arange(k), 0)]
        target[b, :m] = s["separated"]
    data["slices"] = torch.from_numpy(slices)
    real = np.array([len(s["separated"]) for s in samples])
    data["slice_mask"] = torch.from_numpy(np.arange(k)[None, :] < real[:, None])
    data["target"] = torch.from_numpy(target / target.sum(axis=1, keepdims=True)).float()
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


def imitation_loss(out: dict, batch: dict) -> torch.Tensor:
    """From the model's output on an `imitation_batch`: the cross-entropy of the teacher's three
    choices, or for candidate moves the listwise (ListNet top-1) cross-entropy of the target
    against the softmax of the candidates' scores."""
    if "score" in out:
        return -(batch["target"] * torch.log_softmax(out["score"], dim=-1)).sum(-1).mean()
    return -out["logp"].float().mean()


def forward(model: ActorCritic, batch: dict) -> dict:
    """The model's output an `imitation_batch` is scored on."""
    if "option_mask" in batch:
        return model.option_scores(batch)
    if "slice_mask" in batch:
        return model.slice_scores(batch)
    return model.candidate_scores(batch) if "candidates" in batch else model.evaluate(batch)


def imitate(model: ActorCritic, data: dict, epochs: int, lr: float, minibatch: int, seed: int,
            log=print) -> list[float]:
    """Learn a teacher's `imitation_batch`; returns the mean loss of every epoch."""
    size = len(data["mask"])
    opt = torch.optim.Adam(model.parameters(), lr=lr, eps=1e-5)
    gen = torch.Generator().manual_seed(seed)
    losses = []
    model.train()
    for epoch in range(epochs):
        order = torch.randperm(size, generator=gen)
        total = 0.0
        for start in range(0, size, minibatch):
            idx = order[start:start + minibatch]
            batch = {k: v[idx] for k, v in data.items()}
            loss = imitation_loss(forward(model, batch), batch)
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 0.5)
            opt.step()
            total += loss.item() * len(idx)
        losses.append(total / size)
        log(f"imitation epoch {epoch + 1}/{epochs}: loss {losses[-1]:.3f}")
    return losses
