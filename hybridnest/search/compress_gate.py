"""Which compressions to try: a learned chance that a slice separates (issue 20, "the separator's stop").

A compression that fails runs its separation to the last strike, so the failures take most of
the compression moves (69 % on P8, 87 % on P4: scripts/stop_headroom.py), and what the
separator knows as it goes does not tell them early (AUC 0.55-0.61). What the driver knows
before it shrinks does: how dense the episode's layout already is, how dense the slice would
make it, against the worker's best, and how the worker's last compressions went. A logistic
regression on these (`features`), fitted on the plain search's own compressions on
training-split kits (scripts/train_compress_gate.py), tells a slice's chance of separating;
the driver redraws a slice judged below `SearchConfig.compress_gate` and relocates instead when
none of a few passes, so the compression moves go to slices that can pay. Measured, it does
not: the failures it can tell are few where the successes are, and the slices it redraws were
mostly going to separate (P8 at 20 s x 2 seeds -0.23 ± 0.19 pp; hybridnest/policy/checkpoints/README.md),
so it is off by default.
"""

from __future__ import annotations

import json
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SHIPPED = Path(__file__).with_name("compress_gate.json")
RECENT = 10          # the worker's last this many compressions (those with overlaps to separate) ...
RECENT_PRIOR = 0.5   # ... and before it made any, this share separated
FEATURES = ("log ratio", "density", "log shrunk density", "density / best", "log shrunk density / best",
            "log copies", "recent separated")
L2 = 1e-2            # the fit's ridge, on standardized features


def features(density: float, best: float, ratio: float, copies: int, recent: float) -> np.ndarray:
    """`FEATURES` of a slice of `ratio` taken out of a layout of occupancy `density`, in a worker
    whose best occupancy is `best` and whose last compressions separated at the share `recent`."""
    best = max(best, density)
    shrunk = density / (1 - ratio)
    return np.array([np.log(ratio), density, np.log(shrunk), density / best, np.log(shrunk / best),
                     np.log(copies), recent])


class Record:
    """How the worker's last RECENT compressions went."""

    def __init__(self) -> None:
        self.outcomes: deque[bool] = deque(maxlen=RECENT)

    def add(self, separated: bool) -> None:
        self.outcomes.append(separated)

    @property
    def share(self) -> float:
        return float(np.mean(self.outcomes)) if self.outcomes else RECENT_PRIOR


@dataclass
class CompressionGate:
    """A logistic regression on standardized `FEATURES`: chance = sigmoid(w . (x - mean) / sd + bias)."""
    mean: np.ndarray
    sd: np.ndarray
    weights: np.ndarray
    bias: float

    def chance(self, x: np.ndarray) -> np.ndarray:
        """The chance that each row of `x` (or the one feature vector) separates."""
        return 1 / (1 + np.exp(-(((x - self.mean) / self.sd) @ self.weights + self.bias)))

    @classmethod
    def fit(cls, x: np.ndarray, separated: np.ndarray, iterations: int = 50) -> "CompressionGate":
        """Ridge logistic regression (L2) by Newton's method."""
        mean, sd = x.mean(axis=0), x.std(axis=0) + 1e-9
        z = np.c_[(x - mean) / sd, np.ones(len(x))]
        y, w = separated.astype(float), np.zeros(x.shape[1] + 1)
        for _ in range(iterations):
            p = 1 / (1 + np.exp(-z @ w))
            grad = z.T @ (p - y) / len(y) + L2 * w
            hess = (z * (p * (1 - p))[:, None]).T @ z / len(y) + L2 * np.eye(len(w))
            w -= np.linalg.solve(hess, grad)
        return cls(mean, sd, w[:-1], float(w[-1]))

    def save(self, path: Path, about: dict | None = None) -> None:
        path.write_text(json.dumps({"features": FEATURES, "mean": self.mean.tolist(), "sd": self.sd.tolist(),
                                    "weights": self.weights.tolist(), "bias": self.bias, **(about or {})},
                                   indent=1) + "\n")

    @classmethod
    def load(cls, path: Path = SHIPPED) -> "CompressionGate":
        d = json.loads(Path(path).read_text())
        if tuple(d["features"]) != FEATURES:
            raise ValueError(f"{path}: a compression gate of other features ({d['features']})")
        return cls(np.array(d["mean"]), np.array(d["sd"]), np.array(d["weights"]), float(d["bias"]))


def auc(chance: np.ndarray, separated: np.ndarray) -> float:
    """The chance that a compression that separated is ranked above one that did not (0.5: none better
    than a draw)."""
    ranks = np.empty(len(chance))
    ranks[np.argsort(chance)] = np.arange(len(chance))
    pos = separated.astype(bool)
    return float((ranks[pos].mean() - (pos.sum() - 1) / 2) / (~pos).sum())
