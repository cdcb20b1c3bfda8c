"""Moves proposed by the learned policy (seed §CORL "Inference Strategy", DESIGN §6), and the
policy as a prior ranking the heuristic's own draws.

Many episodes of a worker advance in lock-step, so one forward pass of the PoT serves all of
them: stage 1 (copy, relative rotation bin) comes from the policy for every episode that takes a
policy move; the placement then comes either from the policy's stage 2 over the ∂F patches
(`policy_stage2 = "policy"`) or from the exact least-cost point of ∂F (`"exact"`: the policy
chooses what to move and how to turn it, the geometry where). Sampling uses the policy's
logits divided by `policy_temperature`.

As a prior (issue 20, "rank, not sample"), one stage-1 pass on an episode's layout
(`PolicyProposer.prior`, when the layout changed, at most every `prior_every` moves) scores every
copy (item head) and every rotation the search allows an item (rotation head); a heuristic move
then draws `prior_copies` copies and `prior_rotations` rotations its own way and takes the
best-scored, or draws `prior_moves` whole relocations (copy and rotation) and takes the one both
heads score best: what a checkpoint trained on the `ranking` teacher (hybridnest/search/
teacher.py) learned to choose. With `prior_temperature`, it draws one of them by the scores'
weights instead (PriorReading). The search keeps its diversity and its cost: between two passes
a score is a lookup. An episode restarting from the elite buffer draws `prior_elites` elites and
starts from the one the critic values most (`PolicyProposer.best_start`: the improvement the
policy expects from there, one batched pass). As an angle prior (`PolicyProposer.angle_weights`,
`prior_angles`), one pass at the start of a solve gives every item a distribution over its
angles, which a share of the rotation proposals draws from: the kit's outlines do not change
during a solve, so it costs one forward pass per worker, whatever the budget.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridnest.env import KIT_VIEWS, LayoutView, rotation_bin
from hybridnest.forbidden import Placement, best_placement
from hybridnest.instance import Instance
from hybridnest.layout import Layout, layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import placement_problem

from .config import SearchConfig

CHECKPOINT_DIR = Path(__file__).resolve().parent.parent / "policy" / "checkpoints"


def shipped_checkpoint(inst: Instance, only_if_better: bool = True) -> Path | None:
    """The shipped checkpoint for the kit's size (p4 up to 4 copies, else p8), if it exists;
    with `only_if_better` (`--policy auto`) only where its record says it beat heuristic-only
    search (hybridnest/policy/checkpoints/README)."""
    import json

    tier = "p4" if len(inst.copies) <= 4 else "p8"
    path = CHECKPOINT_DIR / f"{tier}.pt"
    record = CHECKPOINT_DIR / f"{tier}.json"
    if not path.exists() or not record.exists():
        return None
    return path if not only_if_better or json.loads(record.read_text()).get("auto", False) else None


@dataclass
class PriorReading:
    """The prior's scores for one layout: plain data a move reads. Of a move's candidates (the
    heuristic's own draws) it takes the best-scored, or with a `temperature` one drawn with
    probability ∝ exp(score / temperature): the heuristic's draws resampled by the prior's
    weights (sampling-importance-resampling), which keeps their diversity where the prior is
    unsure; at temperature 1 a ranking checkpoint's scores give each candidate the probability
    it learned that it is the best."""
    copy_score: np.ndarray                   # (copies,) item-head log-probabilities
    move_score: list[dict[float, float]]     # per copy: allowed angle -> rotation-head log-probability
    rotation_score: list[dict[float, float]]  # per item: the same pooled over its copies
    temperature: float = 0.0                 # 0: the best-scored candidate (SearchConfig.prior_temperature)

    def _pick(self, scores: list[float], rng: np.random.Generator) -> int:
        scores = np.asarray(scores, float)
        if self.temperature <= 0 or not np.isfinite(scores.max()):
            return int(np.argmax(scores))
        weights = np.exp((scores - scores.max()) / self.temperature)
        return int(rng.choice(len(scores), p=weights / weights.sum()))

    def best_copy(self, candidates: list[int], rng: np.random.Generator) -> int:
        return candidates[self._pick([self.copy_score[c] for c in candidates], rng)]

    def best_rotation(self, k: int, candidates: list[float], rng: np.random.Generator) -> float:
        score = self.rotation_score[k]
        return candidates[self._pick([score.get(a, -np.inf) for a in candidates], rng)]

    def best_move(self, candidates: list[tuple[int, float]], rng: np.random.Generator) -> int:
        """The index of the chosen (copy, angle), scored log π_item(c) + log π_rot(angle | c)."""
        return self._pick([self.copy_score[c] + self.move_score[c].get(a, -np.inf) for c, a in candidates], rng)


class PolicyProposer:
    def __init__(self, inst: Instance, checkpoint: str | Path, cfg: SearchConfig, seed: int, server=None,
                 allowed: list[np.ndarray] | None = None):
        """`allowed[item]`: the rotations the search gives the item (RotationProposal.allowed:
        boards turn by quarter turns); the rotation head samples only bins that reach one."""
        import torch

        from hybridnest.policy.actor_critic import load_policy

        torch.set_num_threads(1)   # one core per search worker
        self.torch = torch
        self.model, _ = load_policy(checkpoint)
        self.model.eval()
        if len(inst.copies) > self.model.cfg.max_polygons:
            raise ValueError(f"the policy takes at most {self.model.cfg.max_polygons} copies")
        self.inst, self.cfg = inst, cfg
        self.critic_fits = len(inst.copies) <= self.model.cfg.critic_polygons   # best_start can value it
        self.has_slices = self.model.slice_head is not None   # best_slice can rank slices
        self.view = LayoutView(inst, allowed)
        # what `prior` pools and keys its scores by: each item's copies and allowed angles
        self.item_copies = [np.flatnonzero(np.asarray(inst.copies) == k) for k in range(len(inst.items))]
        self.allowed_angles = [np.asarray(a, float).tolist() for a in self.view.allowed]
        self.gen = torch.Generator().manual_seed(int(np.random.default_rng([seed, 17]).integers(2**62)))
        self.server = server  # an inference_server.Endpoint: stage 1 runs there, batched with other workers
        self.model_s = 0.0   # time in forward passes, or waiting for them (the rest is geometry)

    def _sample(self, logits):
        probs = self.torch.softmax(logits.float() / self.cfg.policy_temperature, dim=-1)
        return self.torch.multinomial(probs, 1, generator=self.gen).squeeze(-1)

    def stage1_logits(self, layouts: list[Layout], progress: list[float], best: list[float]):
        """h and stage-1 logits for a batch of layouts (one forward pass)."""
        from hybridnest.policy.actor_critic import Stage1, observation_batch

        obs = [self.view.observe(lay, p, b) for lay, p, b in zip(layouts, progress, best)]
        ob = observation_batch(obs)
        t0 = time.perf_counter()
        if self.server is not None:
            h, items, rotations = self.server.stage1(ob["contours"], ob["mask"], ob["scalars"])
            out = h, ob["mask"], Stage1(items, rotations)
        else:
            with self.torch.no_grad():
                h = self.model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
                out = h, ob["mask"], self.model.stage1(h, ob["mask"])
        self.model_s += time.perf_counter() - t0
        return out

    def prior(self, layout: Layout, progress: float, best: float) -> PriorReading:
        """One stage-1 pass on `layout`: each copy's item log-probability and the
        log-probability of each allowed absolute angle (the relative bins from its rotation),
        and per item those pooled over its copies as an equal mixture."""
        _, _, s1 = self.stage1_logits([layout], [progress], [best])
        items = self.torch.log_softmax(s1.item_logits[0].float(), dim=-1).numpy().astype(np.float64)
        logp = self.torch.log_softmax(s1.rotation_logits[0].float(), dim=-1).numpy()
        per_copy = [None] * len(self.inst.copies)
        pooled = []
        for allowed, angles, copies in zip(self.view.allowed, self.allowed_angles, self.item_copies):
            for c in copies:
                per_copy[c] = logp[c, rotation_bin(float(layout.rotation[c]), allowed)]
            mixture = np.logaddexp.reduce(np.stack([per_copy[c] for c in copies]), axis=0) - np.log(len(copies))
            pooled.append(dict(zip(angles, mixture.tolist())))
        moves = [dict(zip(self.allowed_angles[k], per_copy[c].tolist())) for c, k in enumerate(self.inst.copies)]
        return PriorReading(items, moves, pooled, self.cfg.prior_temperature)

    def angle_weights(self, rng: np.random.Generator, frame: list[list[float]],
                      views: int = KIT_VIEWS) -> list[np.ndarray]:
        """The angle prior, read once per solve: per item, a probability for each of its
        allowed angles. One stage-1 pass over `views` kit layouts (LayoutView.kit_layouts, each
        item turned to one of `frame[item]`, its own axes, as the `angles` teacher shows them);
        each copy's rotation head, turned from the copy's shown rotation to absolute angles, is
        averaged over the views and the item's copies."""
        layouts = self.view.kit_layouts(rng, views, frame)
        _, _, s1 = self.stage1_logits(layouts, [0.0] * len(layouts),
                                      [self.inst.total_area / layout_cost(self.inst, lay) for lay in layouts])
        probs = self.torch.softmax(s1.rotation_logits.float(), dim=-1).numpy()
        out = []
        for allowed, copies in zip(self.view.allowed, self.item_copies):
            mass = np.zeros(len(allowed))
            for v, lay in enumerate(layouts):
                for c in copies:
                    mass += probs[v, c, rotation_bin(float(lay.rotation[c]), allowed)]
            out.append(mass / mass.sum())
        return out

    def best_start(self, layouts: list[Layout]) -> int:
        """Which of `layouts` the critic values most as an episode's start (step 0, its own
        occupancy as the best so far). The critic runs in this process, served or not: one
        small pass per episode start."""
        from hybridnest.policy.actor_critic import observation_batch

        best = [self.inst.total_area / layout_cost(self.inst, lay) for lay in layouts]
        ob = observation_batch([self.view.observe(lay, 0.0, b) for lay, b in zip(layouts, best)])
        t0 = time.perf_counter()
        with self.torch.no_grad():
            h = self.model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
            value = self.model.value(h, ob["mask"], ob["scalars"])
        self.model_s += time.perf_counter() - t0
        return int(self.torch.argmax(value))

    def slice_scores(self, layout: Layout, cuts: list[tuple[int, float]]) -> np.ndarray:
        """The slice head's score of each of a compression's candidate slices (axis, position
        share) on `layout`, observed at step 0 with its own occupancy as the best so far, as the
        `slices` teacher showed it. One small pass, in this process."""
        from hybridnest.policy.actor_critic import observation_batch

        occ = self.inst.total_area / layout_cost(self.inst, layout)
        batch = observation_batch([self.view.observe(layout, 0.0, occ)])
        batch["slices"] = self.torch.from_numpy(self.view.slice_features(layout, cuts))[None]
        batch["slice_mask"] = self.torch.ones(1, len(cuts), dtype=self.torch.bool)
        t0 = time.perf_counter()
        with self.torch.no_grad():
            score = self.model.slice_scores(batch)["score"][0]
        self.model_s += time.perf_counter() - t0
        return score.numpy()

    def best_slice(self, layout: Layout, cuts: list[tuple[int, float]]) -> int:
        """Which of the candidate slices the slice head scores best (one pass per compression)."""
        return int(np.argmax(self.slice_scores(layout, cuts)))

    def propose(self, cache: NFPCache, layouts: list[Layout], progress: list[float], best: list[float],
                rng: np.random.Generator) -> list[tuple[int, float, Placement | None]]:
        """(copy, rotation, placement or None) for every layout."""
        from hybridnest.policy.actor_critic import boundary_batch

        h, mask, s1 = self.stage1_logits(layouts, progress, best)
        item = self._sample(s1.item_logits)
        logits = s1.rotation_logits[self.torch.arange(len(item)), item]
        legal = self.torch.zeros(logits.shape, dtype=self.torch.bool)
        for row, (lay, c) in enumerate(zip(layouts, item.tolist())):
            legal[row, self.torch.from_numpy(self.view.legal_bins(lay, c))] = True
        rot_bin = self._sample(logits.masked_fill(~legal, -float("inf")))
        moves = [(int(c), self.view.target_rotation(lay, int(c), int(k)))
                 for lay, c, k in zip(layouts, item, rot_bin)]
        if self.cfg.policy_stage2 == "exact":
            return [(c, rot, best_placement(self.inst, cache, lay, c, rot, rng))
                    for lay, (c, rot) in zip(layouts, moves)]
        bounds = [self.view.boundary(cache, lay, c, rot) for lay, (c, rot) in zip(layouts, moves)]
        bb = boundary_batch([b for b, _ in bounds])
        t0 = time.perf_counter()
        with self.torch.no_grad():
            logits = self.model.stage2(h, mask, item, rot_bin, **bb)
        self.model_s += time.perf_counter() - t0
        choice = self._sample(logits)
        out = []
        for lay, (c, rot), (_, pts), j in zip(layouts, moves, bounds, choice.tolist()):
            point = pts[min(j, len(pts) - 1)]
            if placement_problem(self.inst, lay, c, rot, point, None) is not None:
                out.append((c, rot, None))
                continue
            out.append((c, rot, Placement(point.copy(), layout_cost(self.inst, lay.moved(c, rot, point)), 0.0)))
        return out
