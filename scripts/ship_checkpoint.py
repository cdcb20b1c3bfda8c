"""Ship a trained checkpoint: policy weights only (no optimizer state, so it stays small) as
hybridnest/policy/checkpoints/<tier>.pt, with its record <tier>.json (training command, steps, wall time,
hardware, and `auto`: whether `--policy auto` may use it, which only a measured win of
policy-guided over heuristic-only search at equal wall-clock may set).

    python scripts/ship_checkpoint.py runs/p4.pt --tier p4 --command "hybridnest train ..." [--auto]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest.policy.actor_critic import load_policy, save_policy  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint")
    ap.add_argument("--tier", required=True, choices=["p4", "p8"])
    ap.add_argument("--command", required=True, help="the training command(s) that made it")
    ap.add_argument("--auto", action="store_true", help="measured to beat heuristic-only search")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    model, ckpt = load_policy(args.checkpoint)
    out = ROOT / "hybridnest" / "policy" / "checkpoints"
    out.mkdir(parents=True, exist_ok=True)
    steps = ckpt.get("update", 0) * ckpt["args"]["num_envs"] * ckpt["args"]["episode_steps"] if "args" in ckpt else None
    save_policy(model, out / f"{args.tier}.pt", {"update": ckpt.get("update"), "env_steps": steps})
    record = {"tier": args.tier, "command": args.command, "updates": ckpt.get("update"), "env_steps": steps,
              "wall_s": round(ckpt.get("wall_s", 0.0), 1), "hardware": f"{platform.machine()}, {os.cpu_count()} cores, "
              "CPU only", "torch": ckpt.get("torch"), "auto": args.auto, "note": args.note,
              "size_mb": round((out / f"{args.tier}.pt").stat().st_size / 1e6, 2)}
    (out / f"{args.tier}.json").write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(record))


if __name__ == "__main__":
    main()
