"""Imitation warm start: before PPO, the policy learns the geometric heuristic's choices.

The seed trains from scratch for 10^10 steps on 8 GPUs; on 2 CPU cores the max-reward is too
sparse for a random policy to find (almost every random move worsens a greedy constructive
layout). So a fresh run first clones the search's own proposal (hybridnest/search/proposals.py): the copy
it picks (biased to the bounding box's edge), the rotation it draws (keep, nudge, the item's axes
or fresh), and, on the resampled ∂F, the point nearest to the exact least-cost placement. The
samples come from heuristic trajectories (moves kept when not worse), so states look like those
of a real search. Then PPO improves on that prior with the seed's MDP unchanged; optionally the
same cross-entropy stays in PPO's loss (`Args.imitation_coef`), so the prior is not washed out
while the sparse max-reward is still being found.
"""

from __future__ import annotations

import numpy as np
import torch

from hybridnest.construct import construct
from hybridnest.env import PATCH, ROTATION_BINS, KitSource, LayoutView
from hybridnest.forbidden import best_placement
from hybridnest.layout import layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.search.config import SearchConfig
from hybridnest.search.proposals import RotationProposal, pick_copy

from .actor_critic import ActorCritic, boundary_batch, observation_batch


def rotation_bin(current: float, target: float) -> int:
    """The relative rotation bin that turns `current` into `target` (env.relative_rotation)."""
    delta = (target - current + 180.0) % 360.0 - 180.0
    return int(round((delta + 180.0) * ROTATION_BINS / 360.0)) % ROTATION_BINS


def heuristic_samples(kits: KitSource, count: int, seed: int, episode_moves: int = 40,
                      improving_only: bool = False) -> list[dict]:
    """`count` (observation, ∂F tokens, copy, rotation bin, ∂F point) of the heuristic. With
    `improving_only`, only the moves that lowered the layout's cost are kept (expert iteration's
    filter: the clone then prefers the heuristic's successful draws over its proposal as a whole)."""
    rng = np.random.default_rng([seed, 99])
    cfg = SearchConfig()
    out: list[dict] = []
    while len(out) < count:
        inst = kits.draw(rng)
        cache, view, rotations = NFPCache(inst), LayoutView(inst), RotationProposal(inst, cfg)
        layout = construct(inst, cache, rotations.draw, rng)
        cost = best_cost = layout_cost(inst, layout)
        for t in range(episode_moves):
            c = pick_copy(inst, layout, cfg, rng)
            current = float(layout.rotation[c])
            k = rotation_bin(current, rotations.draw(inst.copies[c], current, rng))
            rot = view.target_rotation(layout, c, k)
            p = best_placement(inst, cache, layout, c, rot, rng)
            if p is None:
                continue
            if not improving_only or p.cost < cost * (1 - 1e-9):
                tokens, pts = view.boundary(cache, layout, c, rot)
                nearest = int(np.argmin(np.hypot(*(pts - p.translation).T)))
                out.append({"obs": view.observe(layout, t / episode_moves, inst.total_area / best_cost),
                            "bound": tokens, "item": c, "rotation": k, "place": nearest})
            if p.cost <= cost * (1 + 1e-12):
                layout = layout.copy()
                layout.rotation[c], layout.translation[c], cost = rot, p.translation, p.cost
                best_cost = min(best_cost, cost)
            if len(out) >= count:
                break
    return out


def imitation_batch(samples: list[dict]) -> dict:
    """The heuristic's states and choices as one padded batch (the input of `model.evaluate`)."""
    assert all(s["place"] < len(s["bound"].points) and s["place"] // PATCH < len(s["bound"].valid) for s in samples)
    data = {**observation_batch([s["obs"] for s in samples]), **boundary_batch([s["bound"] for s in samples])}
    for key in ("item", "rotation", "place"):
        data[key] = torch.tensor([s[key] for s in samples])
    return data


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
