"""The elite buffer of the seed's inference strategy (appendix, "Inference Strategy"): the best
0.1 % of the layouts seen (never fewer than `min_size`), resampled to start episodes."""

from __future__ import annotations

import math

import numpy as np

from hybridnest.layout import Layout


class EliteBuffer:
    def __init__(self, fraction: float = 0.001, min_size: int = 8):
        self.fraction, self.min_size = fraction, min_size
        self.seen = 0
        self._entries: list[tuple[float, bytes, Layout]] = []   # best first

    def __len__(self) -> int:
        return len(self._entries)

    @property
    def capacity(self) -> int:
        return max(self.min_size, math.ceil(self.fraction * self.seen))

    def add(self, occupancy: float, layout: Layout) -> None:
        self.seen += 1
        key = layout.key()
        if any(k == key for _, k, _ in self._entries):
            return
        self._entries.append((occupancy, key, layout.copy()))
        self._entries.sort(key=lambda e: -e[0])
        del self._entries[self.capacity:]

    def best(self) -> tuple[float, Layout] | None:
        return (self._entries[0][0], self._entries[0][2]) if self._entries else None

    def sample(self, rng: np.random.Generator, draws: int = 1) -> Layout:
        """One entry drawn uniformly; of `draws` such draws, the best (tournament selection).
        One draw takes the same random numbers as `rng.integers(len(self))`."""
        return self._entries[int(rng.integers(len(self._entries), size=draws).min())][2].copy()

    def entries(self) -> list[tuple[float, Layout]]:
        return [(o, lay) for o, _, lay in self._entries]
