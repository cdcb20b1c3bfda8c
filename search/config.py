"""How a search spends its budget: one dataclass, so budget studies can tune it (DESIGN §6)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields


@dataclass
class SearchConfig:
    episode_moves: int = 150        # moves per learning-to-improve episode
    elite_fraction: float = 0.001   # the seed: best 0.1 % of the layouts seen ...
    elite_min: int = 8              # ... but never fewer than this
    elite_rate: float = 0.3         # the seed: 30 % of episode starts resample the elite buffer
    boundary_pick: float = 0.6      # share of moves that pick a copy on the bounding box's edge
    ruin_rate: float = 0.2          # share of moves that lift and reinsert 2..ruin_max copies
    ruin_max: int = 3
    keep_rotation: float = 0.35     # rotation proposals: keep, nudge by a few bins, take one of
    nudge_rotation: float = 0.2     # the item's own axes (min-area rectangle), reuse an angle
    aligned_rotation: float = 0.15  # whose NFPs are cached, or draw a fresh one (the rest)
    cached_rotation: float = 0.2
    nudge_bins: int = 6
    nfp_time_share: float = 0.5     # new angles only while NFPs took less than this share of time
    share_every_s: float = 2.0      # workers exchange elites this often
    write_every_s: float = 2.0      # the anytime file is rewritten at most this often

    @classmethod
    def from_dict(cls, d: dict) -> "SearchConfig":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown search option {unknown[0]!r}")
        return cls(**d)

    def to_dict(self) -> dict:
        return asdict(self)
