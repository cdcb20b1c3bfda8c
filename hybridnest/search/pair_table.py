"""One value per pair of copies, stored only where it differs from a default: the separator's
pair losses (0 for pairs apart) and guided-local-search weights (1 for pairs never in collision).

Both are few beside n^2 pairs: a copy overlaps a handful of neighbours. Dense n x n matrices
held 2.6 GB and took half a minute to fill at 12,800 copies."""

from __future__ import annotations

from typing import Iterator

import numpy as np


class PairTable:
    """A symmetric table over the pairs of n copies: rows[c] maps each copy d whose pair with c
    holds a value other than `default` to that value (and rows[d][c] holds the same)."""

    def __init__(self, n: int, default: float = 0.0):
        self.default = default
        self.rows: list[dict[int, float]] = [{} for _ in range(n)]

    def __getitem__(self, pair: tuple[int, int]) -> float:
        a, b = pair
        return self.rows[a].get(b, self.default)

    def __setitem__(self, pair: tuple[int, int], value: float) -> None:
        a, b = pair
        if value == self.default:
            self.rows[a].pop(b, None)
            self.rows[b].pop(a, None)
        else:
            self.rows[a][b] = self.rows[b][a] = value

    def row(self, c: int, cols: np.ndarray | None = None) -> np.ndarray:
        """Copy c's values against the copies `cols` (None: every copy, c itself at the default)."""
        held = self.rows[c]
        if not held:
            return np.full(len(self.rows) if cols is None else len(cols), self.default)
        out = np.full(len(self.rows), self.default)
        out[list(held)] = list(held.values())
        return out if cols is None else out[cols]

    def set_row(self, c: int, cols: np.ndarray, values: np.ndarray) -> None:
        """Copy c's values become `values` against `cols` (without c), the default against all others."""
        for d in self.rows[c]:
            del self.rows[d][c]
        keep = values != self.default
        self.rows[c] = dict(zip(cols[keep].tolist(), values[keep].tolist()))
        for d, v in self.rows[c].items():
            self.rows[d][c] = v

    def pairs(self) -> Iterator[tuple[int, int, float]]:
        """(a, b, value) with a < b for every stored pair."""
        for a, held in enumerate(self.rows):
            for b, v in held.items():
                if a < b:
                    yield a, b, v

    def total(self) -> float:
        return sum(v for _, _, v in self.pairs())

    def held(self) -> np.ndarray:
        """The copies with a stored pair."""
        return np.array([c for c, held in enumerate(self.rows) if held], dtype=np.int64)

    def copy(self) -> "PairTable":
        out = PairTable(0, self.default)
        out.rows = [dict(held) for held in self.rows]
        return out

    def dense(self) -> np.ndarray:
        """The whole table as an n x n matrix (default on the diagonal): for checks, small n only."""
        out = np.full((len(self.rows), len(self.rows)), self.default)
        for a, b, v in self.pairs():
            out[a, b] = out[b, a] = v
        return out
