"""The two-stage actor-critic on top of the PoT (seed §CORL "Neural Architecture", DESIGN §5).

    h_i = CLS_i + MLP([CLS_i, step, best occupancy])              per polygon (residual: ours)
    V   = MLP_critic([h_1 .. h_N padded, step, best occupancy])
    stage 1: item logits = MLP_item(h_i); rotation logits = MLP_rot(h_i) (720 relative bins,
             predicted for every polygon, sampled from the chosen one's)
    slice:   score of a compression slice = mean_i MLP_slice([h_i, how copy i lies to it])
    stage 2: [Δθ embedding, h_1 .. h_N (+ "chosen" mark), ∂F patch tokens (+ exterior / hole)]
             -> 4 self-attention blocks -> per ∂F token, logits over its `subregions` points
    log π(a) = log π_item(i) + log π_rot(k | i) + log π_place(j, s | i, k)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical

from .pot import ModelConfig, PatchEmbedding, PolygonsTransformer, cyclic_fourier, encoder_stack, linear, mlp

NEG = -1e9   # logit of a masked choice
ACTOR_OUT_GAIN = 0.01
NFP_KEYS = ("nfp_points", "nfp_hole", "nfp_position", "nfp_length", "nfp_valid")


@dataclass
class Stage1:
    item_logits: torch.Tensor      # (B, N)
    rotation_logits: torch.Tensor  # (B, N, K)


class ActorCritic(nn.Module):
    def __init__(self, cfg: ModelConfig | None = None):
        super().__init__()
        self.cfg = cfg = cfg or ModelConfig()
        d, hidden, layers = cfg.embed_dim, cfg.mlp_hidden, cfg.mlp_layers
        self.pot = PolygonsTransformer(cfg)
        self.represent = mlp([d + cfg.scalars] + [hidden] * (layers - 1) + [d])
        # actor outputs start near uniform (CleanRL: gain 0.01), the critic's at gain 1
        self.item_head = mlp([d] + [hidden] * (layers - 1) + [1], out_gain=ACTOR_OUT_GAIN)
        self.rotation_head = mlp([d] + [hidden] * (layers - 1) + [cfg.rotation_bins], out_gain=ACTOR_OUT_GAIN)
        self.critic = mlp([cfg.critic_polygons * d + cfg.scalars, *cfg.critic_hidden, 1])
        # which slice a compression takes out (SearchConfig.prior_slices); older checkpoints have none
        self.slice_head = mlp([d + cfg.slice_features] + [hidden] * (layers - 1) + [1]) if cfg.slice_features else None
        self.nfp_embed = PatchEmbedding(cfg)
        self.nfp_kind = nn.Embedding(2, d)        # exterior boundary / hole (free pocket)
        self.token_kind = nn.Embedding(3, d)      # rotation token / polygon / chosen polygon
        self.rotation_embed = nn.Linear(2 * cfg.fourier_bands, d)
        self.stage2_encoder = encoder_stack(cfg, cfg.stage2_blocks)
        self.place_head = linear(d, cfg.subregions, ACTOR_OUT_GAIN)

    # -- shared representation -----------------------------------------------------------
    def represent_polygons(self, contours: torch.Tensor, mask: torch.Tensor, scalars: torch.Tensor) -> torch.Tensor:
        """contours (B, N, P, 2), mask (B, N) bool, scalars (B, 2) -> h (B, N, D)."""
        cls = self.pot(contours, mask)
        s = scalars[:, None, :].expand(-1, cls.shape[1], -1)
        h = self.represent(torch.cat([cls, s], dim=-1))
        return cls + h if self.cfg.residual else h

    def value(self, h: torch.Tensor, mask: torch.Tensor, scalars: torch.Tensor) -> torch.Tensor:
        b, n, d = h.shape
        if n > self.cfg.critic_polygons:
            raise ValueError(f"the critic takes at most {self.cfg.critic_polygons} polygons, got {n}")
        flat = torch.zeros(b, self.cfg.critic_polygons, d, dtype=h.dtype, device=h.device)
        flat[:, :n] = h * mask[..., None]
        return self.critic(torch.cat([flat.flatten(1), scalars], dim=-1)).squeeze(-1)

    # -- stage 1 -------------------------------------------------------------------------
    def stage1(self, h: torch.Tensor, mask: torch.Tensor) -> Stage1:
        items = self.item_head(h).squeeze(-1).masked_fill(~mask, NEG)
        return Stage1(items, self.rotation_head(h))

    # -- stage 2 -------------------------------------------------------------------------
    def stage2(self, h: torch.Tensor, mask: torch.Tensor, item: torch.Tensor, rotation: torch.Tensor,
               nfp_points: torch.Tensor, nfp_hole: torch.Tensor, nfp_position: torch.Tensor,
               nfp_length: torch.Tensor, nfp_valid: torch.Tensor) -> torch.Tensor:
        """Placement logits (B, T * subregions) over the ∂F points (`boundary_batch`); padding
        masked."""
        cfg = self.cfg
        b, n, _ = h.shape
        t = nfp_valid.shape[1]
        dtype = nfp_points.dtype
        nfp = self.nfp_embed(nfp_points.view(b, t, cfg.patch, 2), nfp_position.to(dtype), nfp_length.to(dtype))
        nfp = nfp + self.nfp_kind(nfp_hole.long())
        chosen = torch.zeros(b, n, dtype=torch.long, device=h.device)
        chosen[torch.arange(b), item] = 1
        polys = h + self.token_kind(1 + chosen)
        rot = self.rotation_embed(cyclic_fourier(rotation.to(h.dtype), torch.full_like(rotation, cfg.rotation_bins,
                                                                                        dtype=h.dtype),
                                                 cfg.fourier_bands))
        rot = rot + self.token_kind.weight[0]
        seq = torch.cat([rot[:, None, :], polys, nfp], dim=1)
        pad = torch.cat([torch.zeros(b, 1, dtype=torch.bool, device=h.device), ~mask, ~nfp_valid], dim=1)
        out = self.stage2_encoder(seq, src_key_padding_mask=pad)[:, 1 + n:]
        logits = self.place_head(out).masked_fill(~nfp_valid[..., None], NEG)
        return logits.flatten(1)

    # -- distributions -------------------------------------------------------------------
    @staticmethod
    def rotation_dist(s1: Stage1, item: torch.Tensor) -> Categorical:
        return Categorical(logits=s1.rotation_logits[torch.arange(item.shape[0]), item])

    def evaluate(self, batch: dict) -> dict:
        """log π, per-head entropies and V for stored observations and actions (PPO update)."""
        h = self.represent_polygons(batch["contours"], batch["mask"], batch["scalars"])
        s1 = self.stage1(h, batch["mask"])
        items = Categorical(logits=s1.item_logits)
        rots = self.rotation_dist(s1, batch["item"])
        place_logits = self.stage2(h, batch["mask"], batch["item"], batch["rotation"],
                                   **{k: batch[k] for k in NFP_KEYS})
        places = Categorical(logits=place_logits)
        logp_item = items.log_prob(batch["item"])
        logp_rot = rots.log_prob(batch["rotation"])
        logp_place = places.log_prob(batch["place"])
        return {"logp": logp_item + logp_rot + logp_place, "logp_item": logp_item, "logp_rot": logp_rot,
                "logp_place": logp_place, "entropy_item": items.entropy(), "entropy_rot": rots.entropy(),
                "entropy_place": places.entropy(), "value": self.value(h, batch["mask"], batch["scalars"])}

    def candidate_scores(self, batch: dict) -> dict:
        """log π_item(c) + log π_rot(k | c) of each of a state's candidate moves
        (`candidates` (B, K, 2): copy, relative rotation bin), and V (the ranking loss,
        hybridnest/policy/imitation.py)."""
        h = self.represent_polygons(batch["contours"], batch["mask"], batch["scalars"])
        s1 = self.stage1(h, batch["mask"])
        c, k = batch["candidates"][..., 0], batch["candidates"][..., 1]
        rows = torch.arange(c.shape[0], device=c.device)[:, None]
        logp_item = torch.log_softmax(s1.item_logits.float(), dim=-1)[rows, c]
        logp_rot = torch.log_softmax(s1.rotation_logits.float(), dim=-1)[rows, c, k]
        return {"score": logp_item + logp_rot, "value": self.value(h, batch["mask"], batch["scalars"])}

    def option_scores(self, batch: dict) -> dict:
        """V of each of a choice's options (`contours`, `mask`, `scalars` with a second axis of
        options, `option_mask` (B, K) marking the real ones; the others score far below): the
        ranking loss of the `elites` teacher (hybridnest/policy/imitation.py)."""
        b, k = batch["option_mask"].shape
        flat = {name: batch[name].flatten(0, 1) for name in ("contours", "mask", "scalars")}
        h = self.represent_polygons(flat["contours"], flat["mask"], flat["scalars"])
        value = self.value(h, flat["mask"], flat["scalars"]).float().reshape(b, k)
        return {"score": value.masked_fill(~batch["option_mask"], -1e9), "value": value}

    def slice_scores(self, batch: dict) -> dict:
        """A score for each of a layout's candidate compression slices (`slices` (B, K, N, F):
        `LayoutView.slice_features`, `slice_mask` (B, K) marking the real ones; the others score
        far below): the ranking loss of the `slices` teacher (hybridnest/policy/imitation.py)."""
        if self.slice_head is None:
            raise ValueError("this checkpoint has no slice head (saved before it existed)")
        h = self.represent_polygons(batch["contours"], batch["mask"], batch["scalars"])
        slices = batch["slices"].to(h.dtype)
        b, k, n, _ = slices.shape
        per_copy = self.slice_head(torch.cat([h[:, None].expand(b, k, n, h.shape[-1]), slices], dim=-1)).squeeze(-1)
        mask = batch["mask"][:, None, :].to(h.dtype)
        score = (per_copy * mask).sum(-1).float() / mask.sum(-1).float()
        return {"score": score.masked_fill(~batch["slice_mask"], -1e9)}


def save_policy(model: ActorCritic, path: str | Path, extra: dict | None = None) -> None:
    torch.save({"model_config": model.cfg.to_dict(), "model": model.state_dict(), **(extra or {})}, path)


def load_policy(path: str | Path, map_location="cpu") -> tuple[ActorCritic, dict]:
    """The model of a checkpoint (training or shipped) and the rest of the checkpoint."""
    ckpt = torch.load(path, map_location=map_location, weights_only=False)
    model = ActorCritic(ModelConfig.from_dict(ckpt["model_config"]))
    model.load_state_dict(ckpt["model"])
    return model, ckpt


# -- observations to tensors (shared by training and inference) -----------------------------
def observation_batch(observations, device="cpu") -> dict:
    """Pad a list of env Observations to the largest copy count: contours, mask, scalars."""
    n = max(o.contours.shape[0] for o in observations)
    p = observations[0].contours.shape[1]
    contours = np.zeros((len(observations), n, p, 2), np.float32)
    mask = np.zeros((len(observations), n), bool)
    for b, o in enumerate(observations):
        contours[b, :len(o.contours)] = o.contours
        mask[b, :len(o.contours)] = True
    scalars = np.stack([o.scalars for o in observations]).astype(np.float32)
    return {"contours": torch.from_numpy(contours).to(device), "mask": torch.from_numpy(mask).to(device),
            "scalars": torch.from_numpy(scalars).to(device)}


def boundary_batch(boundaries, device="cpu") -> dict:
    def stack(name, dtype):
        return torch.from_numpy(np.stack([getattr(b, name) for b in boundaries]).astype(dtype)).to(device)

    return {"nfp_points": stack("points", np.float32), "nfp_hole": stack("hole", bool),
            "nfp_position": stack("position", np.int64), "nfp_length": stack("length", np.int64),
            "nfp_valid": stack("valid", bool)}
