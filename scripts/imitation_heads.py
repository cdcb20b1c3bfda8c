"""How well checkpoints predict a teacher's held-out choices, head by head.

    python3 -m hybridnest teach --teacher search --tier p4 --samples 640 --improving-only --seed 1 --out runs/val_p4
    python scripts/imitation_heads.py runs/val_p4 CKPT.pt ... --count 640

For each checkpoint (and an untrained model as the reference): the mean cross-entropy in nats of
the copy, the rotation bin and the ∂F point the stored samples ask for, and the uniform one
over the same choices (ln of the copies, the legal rotation bins, the valid ∂F points).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest.env import PATCH  # noqa: E402
from hybridnest.policy.actor_critic import ActorCritic, load_policy  # noqa: E402
from hybridnest.policy.imitation import imitation_batch, stored_samples  # noqa: E402

HEADS = ("item", "rot", "place")


def uniform(samples: list[dict]) -> dict[str, float]:
    """The cross-entropy of a uniform choice: every copy, every rotation bin, every valid ∂F point."""
    bins = ActorCritic().cfg.rotation_bins
    return {"item": sum(math.log(len(s["obs"].contours)) for s in samples) / len(samples),
            "rot": math.log(bins),
            "place": sum(math.log(int(s["bound"].valid.sum()) * PATCH) for s in samples) / len(samples)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", help="a folder `hybridnest teach` filled")
    ap.add_argument("checkpoints", nargs="*")
    ap.add_argument("--count", type=int, default=640)
    opts = ap.parse_args()
    torch.set_num_threads(2)
    samples = stored_samples(opts.data, opts.count)
    batch = imitation_batch(samples)
    torch.manual_seed(0)
    models = [("untrained", ActorCritic())] + [(c, load_policy(c)[0]) for c in opts.checkpoints]
    print("| model | " + " | ".join(f"{h} (nats)" for h in HEADS) + " |")
    print("|---|" + "---:|" * len(HEADS))
    reference = uniform(samples)
    print("| uniform | " + " | ".join(f"{reference[h]:.2f}" for h in HEADS) + " |")
    for name, model in models:
        model.eval()
        with torch.no_grad():
            out = model.evaluate(batch)
        print(f"| {name} | " + " | ".join(f"{-out[f'logp_{h}'].float().mean().item():.2f}" for h in HEADS) + " |")


if __name__ == "__main__":
    main()
