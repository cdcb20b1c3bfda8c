"""The Polygons Transformer (PoT) encoder (seed §4, DESIGN §5).

Each contour arrives uniformly resampled (`hybridnest.env.CONTOUR_POINTS` points in layout-
normalized coordinates); consecutive points are grouped into patches of `patch` points, each a
token. Tokens get a cyclic Fourier positional embedding of their place along their own contour
(θ_p = 2πp/L, [sin 2^k θ_p, cos 2^k θ_p] for k < fourier_bands, linearly projected: the first and
last patch of a contour are neighbours) and a learned polygon-id embedding. One [CLS] token per
polygon (learned vector + that polygon's id embedding) gathers, through self-attention over all
polygons' tokens, the polygon's own shape and its relations to the others.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import torch
from torch import nn


@dataclass
class ModelConfig:
    """The seed's model table (appendix A) as defaults."""
    patch: int = 10                 # points per patch token
    embed_dim: int = 128
    heads: int = 4
    layers: int = 6
    feedforward: int = 256          # transformer MLP width; the seed does not say: 2 x embed_dim, measured
                                    # 1.5x faster than 4x on 2 CPU cores
    fourier_bands: int = 32
    layer_norm_eps: float = 1e-5
    norm_first: bool = False
    max_polygons: int = 16          # polygon-id embeddings (copies in a layout)
    mlp_layers: int = 5             # the per-polygon MLP and the stage-1 heads
    mlp_hidden: int = 128
    rotation_bins: int = 720        # stage 1: relative rotation bins over [-180°, 180°)
    subregions: int = 10            # stage 2: points per NFP patch token
    stage2_blocks: int = 4
    critic_hidden: tuple[int, ...] = (256, 128, 128, 128)
    critic_polygons: int = 8        # the critic flattens h_1..h_N, zero-padded to this many
    scalars: int = 2                # normalized step, best occupancy so far
    slice_features: int = 4         # the slice head's per-copy inputs (hybridnest.env.SLICE_FEATURES; 0: none)
    residual: bool = True           # h_i = CLS_i + MLP([CLS_i, step, best]); without it the 5-layer
                                    # MLP shrank the polygons' differences ~100x and the item head
                                    # was uniform (hybridnest/policy/checkpoints/README.md)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["critic_hidden"] = list(self.critic_hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        names = {f.name for f in fields(cls)}
        # saved before they existed
        d = {"residual": False, "slice_features": 0, **{k: v for k, v in d.items() if k in names}}
        if "critic_hidden" in d:
            d["critic_hidden"] = tuple(d["critic_hidden"])
        return cls(**d)


def linear(n_in: int, n_out: int, gain: float) -> nn.Linear:
    """A linear layer initialised as in CleanRL's `layer_init`: orthogonal weights of `gain`,
    zero bias."""
    layer = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.zeros_(layer.bias)
    return layer


def mlp(sizes: list[int], out_gain: float = 1.0) -> nn.Sequential:
    """Linear layers with GELU between them (none after the last); hidden layers at gain sqrt 2,
    the last at `out_gain` (CleanRL). PyTorch's default init shrinks activations at every layer
    of a deep narrow MLP, so a 5-layer head started blind to its input (item-head gradients
    1e4x smaller, measured)."""
    mods: list[nn.Module] = []
    for k in range(len(sizes) - 1):
        last = k == len(sizes) - 2
        mods.append(linear(sizes[k], sizes[k + 1], out_gain if last else math.sqrt(2)))
        if not last:
            mods.append(nn.GELU())
    return nn.Sequential(*mods)


def cyclic_fourier(position: torch.Tensor, length: torch.Tensor, bands: int) -> torch.Tensor:
    """[sin(2^k θ), cos(2^k θ)]_k with θ = 2π position / length: (..., 2 * bands)."""
    theta = 2 * math.pi * position / length.clamp(min=1)
    freq = 2.0 ** torch.arange(bands, device=position.device, dtype=theta.dtype)
    angles = theta.unsqueeze(-1) * freq
    return torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1)


def encoder_stack(cfg: ModelConfig, layers: int) -> nn.TransformerEncoder:
    layer = nn.TransformerEncoderLayer(cfg.embed_dim, cfg.heads, cfg.feedforward, dropout=0.0,
                                       activation="gelu", layer_norm_eps=cfg.layer_norm_eps,
                                       batch_first=True, norm_first=cfg.norm_first)
    return nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)


class PatchEmbedding(nn.Module):
    """A patch of `patch` points (x, y) -> a token, plus its cyclic position along its contour."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        self.points = nn.Linear(2 * cfg.patch, cfg.embed_dim)
        self.position = nn.Linear(2 * cfg.fourier_bands, cfg.embed_dim)

    def forward(self, patches: torch.Tensor, position: torch.Tensor, length: torch.Tensor) -> torch.Tensor:
        """patches (..., T, patch, 2); position, length (..., T) -> (..., T, embed_dim)."""
        flat = patches.flatten(-2)
        return self.points(flat) + self.position(cyclic_fourier(position, length, self.cfg.fourier_bands))


class PolygonsTransformer(nn.Module):
    """contours (B, N, P, 2) with P a multiple of `patch`, polygon mask (B, N) -> CLS (B, N, D)."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        self.embed = PatchEmbedding(cfg)
        self.polygon_id = nn.Embedding(cfg.max_polygons, cfg.embed_dim)
        self.cls = nn.Parameter(torch.randn(cfg.embed_dim) * 0.02)
        self.encoder = encoder_stack(cfg, cfg.layers)

    def forward(self, contours: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        b, n, p, _ = contours.shape
        t = p // self.cfg.patch
        patches = contours.view(b, n, t, self.cfg.patch, 2)
        pos = torch.arange(t, device=contours.device, dtype=contours.dtype).expand(b, n, t)
        tokens = self.embed(patches, pos, torch.full_like(pos, t))                 # (B, N, T, D)
        ids = self.polygon_id(torch.arange(n, device=contours.device))              # (N, D)
        tokens = tokens + ids[None, :, None, :]
        cls = (self.cls + ids).expand(b, n, -1)                                     # (B, N, D)
        seq = torch.cat([cls, tokens.reshape(b, n * t, -1)], dim=1)
        pad = torch.cat([~mask, (~mask).repeat_interleave(t, dim=1)], dim=1)
        out = self.encoder(seq, src_key_padding_mask=pad)
        return out[:, :n]
