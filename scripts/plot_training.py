"""Training curves of `hybridnest train` logs (CSV) as one PNG.

    python scripts/plot_training.py CKPT.pt.csv [MORE.csv ...] --out curves.png
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PANELS = [("episode_return", "episode return (max-reward, occupancy)"), ("peak_occupancy", "peak occupancy"),
          ("value_loss", "value loss"), ("approx_kl", "approx. KL"), ("clip_fraction", "clip fraction"),
          ("entropy_item", "entropy: item"), ("entropy_rot", "entropy: rotation"),
          ("entropy_place", "entropy: placement"), ("filtered_fraction", "advantage-filtered fraction"),
          ("env_steps_per_s", "env steps / s")]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("logs", nargs="+")
    ap.add_argument("--out", default="training.png")
    args = ap.parse_args()
    fig, axes = plt.subplots(2, 5, figsize=(17, 6))
    for path in args.logs:
        rows = list(csv.DictReader(open(path)))
        steps = [int(r["env_steps"]) for r in rows]
        for ax, (key, title) in zip(axes.flat, PANELS):
            ax.plot(steps, [float(r[key]) for r in rows], lw=1, label=Path(path).name)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("env steps", fontsize=8)
            ax.tick_params(labelsize=7)
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
