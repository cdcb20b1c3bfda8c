"""How well checkpoints predict a teacher's held-out choices, head by head.

    python3 -m hybridnest teach --teacher search --tier p4 --samples 640 --improving-only --seed 1 --out runs/val_p4
    python scripts/imitation_heads.py runs/val_p4 CKPT.pt ... --count 640

For each checkpoint (and an untrained model as the reference): the mean cross-entropy in nats of
the copy, the rotation bin and the ∂F point the stored samples ask for, and the uniform one
over the same choices (ln of the copies, the legal rotation bins, the valid ∂F points). On a
`ranking` or `lookahead` teacher's samples: the listwise loss and how often the candidate a
checkpoint scores best is one of the state's best, one that improves and one the search would
take, and its mean gain, against a random candidate's (what `prior_moves` would gain over the
heuristic's own draw). On an `angles` teacher's samples: how often a draw from the checkpoint's
angle prior is one of the best layout's angles, against a uniform draw and the heuristic's
aligned and hull-edge angles. On an `elites` teacher's samples: how often the elite a checkpoint's
critic values most is one that reaches the best, and its mean regret (the best reached minus its
own, in pp of occupancy), against a random elite's and the one of highest occupancy (what
`elite_tournament` prefers). On a `slices` teacher's samples: the share of compressions that
separate at the slice a checkpoint's slice head scores best, against a random slice's (what
`prior_slices` gains over compress's own draw), the slice that cuts the fewest copies and the
best in hindsight.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest.env import PATCH  # noqa: E402
from hybridnest.policy.actor_critic import ActorCritic, load_policy  # noqa: E402
from hybridnest.policy.imitation import imitation_batch, imitation_loss, stored_samples  # noqa: E402

HEADS = ("item", "rot", "place")


def uniform(samples: list[dict]) -> dict[str, float]:
    """The cross-entropy of a uniform choice: every copy, every rotation bin, every valid ∂F point."""
    bins = ActorCritic().cfg.rotation_bins
    return {"item": sum(math.log(len(s["obs"].contours)) for s in samples) / len(samples),
            "rot": math.log(bins),
            "place": sum(math.log(int(s["bound"].valid.sum()) * PATCH) for s in samples) / len(samples)}


def ranking_rows(samples: list[dict], models: list) -> None:
    """A `ranking` (or `lookahead`) teacher's samples: the listwise loss, how often the
    top-scored of a state's candidates is one of its best (most gain; the lookahead's), one
    that improves the layout at once and one the search would take (not worse: a copy put back
    where it was counts), and its mean gain (a rejected draw gains nothing) in % of the cost."""
    batch = imitation_batch(samples)
    step = torch.tensor(np.stack([s["step"] for s in samples]))   # one-step gains
    gain = torch.tensor(np.stack([s["gain"] for s in samples])).clamp(min=0.0)
    rates = {"a best": batch["target"] > 0, "improving": step > 1e-9, "taken": step >= -1e-12}
    print("| model | ranking loss (nats) | " + " | ".join(f"top-scored is {k}" for k in rates)
          + " | its mean gain |")
    print("|---|---:|" + "---:|" * (len(rates) + 1))
    print(f"| uniform (a random candidate) | {math.log(step.shape[1]):.3f} | "
          + " | ".join(f"{r.float().mean().item():.1%}" for r in rates.values())
          + f" | {gain.mean().item():.3%} |")
    rows = torch.arange(len(samples))
    for name, model in models:
        model.eval()
        with torch.no_grad():
            out = model.candidate_scores(batch)
        top = out["score"].argmax(1)
        print(f"| {name} | {imitation_loss(out, batch).item():.3f} | "
              + " | ".join(f"{r[rows, top].float().mean().item():.1%}" for r in rates.values())
              + f" | {gain[rows, top].mean().item():.3%} |")


def angle_rows(samples: list[dict], models: list) -> None:
    """An `angles` teacher's samples: the listwise loss and the probability a draw from each
    angle distribution turns the copy onto one of its best layout's angles (within the
    teacher's smoothing), against a uniform draw and the heuristic's aligned and hull-edge
    branches (a uniform draw from their angles)."""
    batch = imitation_batch(samples)
    hit = batch["target"] > 0
    bins = hit.shape[1]

    def share(key: str) -> float:
        return float(np.mean([s["best"][np.asarray(s[key])].mean() for s in samples]))

    print("| angle distribution | ranking loss (nats) | a draw is a best angle |")
    print("|---|---:|---:|")
    print(f"| uniform | {math.log(bins):.3f} | {hit.float().mean().item():.1%} |")
    print(f"| the item's axes (aligned_rotation) | | {share('aligned'):.1%} |")
    print(f"| its longest hull edges (edge_rotation) | | {share('edges'):.1%} |")
    for name, model in models:
        model.eval()
        with torch.no_grad():
            out = model.candidate_scores(batch)
        mass = (torch.softmax(out["score"], dim=1) * hit).sum(1).mean().item()
        print(f"| {name} | {imitation_loss(out, batch).item():.3f} | {mass:.1%} |")


def elite_rows(samples: list[dict], models: list) -> None:
    """An `elites` teacher's samples: for each way of picking one of a choice's elites, how
    often it is one that reaches the best and its mean regret in pp of occupancy."""
    batch = imitation_batch(samples)
    reached = [s["reached"] for s in samples]

    def row(name: str, picks, loss: str = "") -> None:
        hit = np.mean([s["best"][p] for s, p in zip(samples, picks)])
        regret = np.mean([r.max() - r[p] for r, p in zip(reached, picks)])
        print(f"| {name} | {loss} | {hit:.1%} | {100 * regret:.3f} |")

    print("| pick | ranking loss (nats) | picks a best | mean regret (pp) |")
    print("|---|---:|---:|---:|")
    hit = np.mean([s["best"].mean() for s in samples])
    regret = np.mean([r.max() - r.mean() for r in reached])
    print(f"| a random elite | {np.mean([math.log(len(r)) for r in reached]):.3f} | {hit:.1%} | {100 * regret:.3f} |")
    row("the highest occupancy", [int(np.argmax(s["occupancy"])) for s in samples])
    for name, model in models:
        model.eval()
        with torch.no_grad():
            out = model.option_scores(batch)
        row(name, out["score"].argmax(1).tolist(), f"{imitation_loss(out, batch).item():.3f}")


def slice_rows(samples: list[dict], models: list) -> None:
    """A `slices` teacher's samples: for each way of picking one of a layout's slices, the
    share of its compressions that separated and how often it is one of the layout's best."""
    batch = imitation_batch(samples)
    separated = [s["separated"] for s in samples]

    def row(name: str, picks, loss: str = "") -> None:
        print(f"| {name} | {loss} | {np.mean([r[p] for r, p in zip(separated, picks)]):.1%} "
              f"| {np.mean([r[p] == r.max() for r, p in zip(separated, picks)]):.1%} |")

    print("| pick | ranking loss (nats) | its compressions separate | picks a best |")
    print("|---|---:|---:|---:|")
    print(f"| a random slice | {math.log(len(separated[0])):.3f} | {np.mean([r.mean() for r in separated]):.1%} "
          f"| {np.mean([(r == r.max()).mean() for r in separated]):.1%} |")
    # a copy is cut when its box spans the cut (its near edge before it, its far edge beyond)
    cut = [((s["slices"][..., 0] < 0) & (s["slices"][..., 1] > 0)).sum(1) for s in samples]
    row("the one that cuts the fewest copies", [int(np.argmin(c)) for c in cut])
    row("hindsight", [int(np.argmax(r)) for r in separated])
    for name, model in models:
        model.eval()
        with torch.no_grad():
            out = model.slice_scores(batch)
        row(name, out["score"].argmax(1).tolist(), f"{imitation_loss(out, batch).item():.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", help="a folder `hybridnest teach` filled")
    ap.add_argument("checkpoints", nargs="*")
    ap.add_argument("--count", type=int, default=640)
    opts = ap.parse_args()
    torch.set_num_threads(2)
    samples = stored_samples(opts.data, opts.count)
    torch.manual_seed(0)
    models = [("untrained", ActorCritic())] + [(c, load_policy(c)[0]) for c in opts.checkpoints]
    if "options" in samples[0]:
        elite_rows(samples, models)
        return
    if "slices" in samples[0]:
        slice_rows(samples, models)
        return
    if "edges" in samples[0]:
        angle_rows(samples, models)
        return
    if "candidates" in samples[0]:
        ranking_rows(samples, models)
        return
    batch = imitation_batch(samples)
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
