"""PoT inference benchmark (issue: policy-guided search).

(a) forward latency and throughput of the policy (stage 1: PoT + heads; stage 2: ∂F tokens) for
    batch sizes 1..256 on 8-item layouts, on CPU and on CUDA when present;
(b) in a real policy-guided `solve` of an 8-item kit, the share of the solve's worker time spent
    in the model vs the rest (geometry, bookkeeping);
(c) the same solve with WORKERS workers, each running its own forward passes vs one inference
    process batching them all (hybridnest/search/inference_server.py), side by side: moves/s of each.

    python scripts/bench_inference.py [--checkpoint CKPT] [--batches 1,4,16,64,256] [--solve-s 20]
                                      [--workers 2]

Without --checkpoint an untrained model of the same size is timed (speed does not depend on the
weights). Ends with one JSON object on its last line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest import load_instance, solve  # noqa: E402
from hybridnest.construct import construct  # noqa: E402
from hybridnest.env import LayoutView  # noqa: E402
from hybridnest.nfp_cache import NFPCache  # noqa: E402
from hybridnest.policy.actor_critic import ActorCritic, boundary_batch, load_policy, observation_batch, save_policy  # noqa: E402


def layouts_and_tokens(n: int):
    inst = load_instance(ROOT / "benchmarks" / "p8" / "p8_00.json")
    cache, view = NFPCache(inst), LayoutView(inst)
    rng = np.random.default_rng(0)
    allowed = [inst.allowed_rotations(k) for k in range(len(inst.items))]
    obs, bounds = [], []
    base = [construct(inst, cache, lambda k, _c, r: float(allowed[k][r.integers(len(allowed[k]))]), rng)
            for _ in range(4)]
    for k in range(n):
        lay = base[k % 4]
        obs.append(view.observe(lay, 0.5, 0.6))
        bounds.append(view.boundary(cache, lay, k % 8, float(lay.rotation[k % 8]))[0])
    return inst, obs, bounds


def time_forward(model: ActorCritic, obs, bounds, device: torch.device, reps: int) -> tuple[float, float]:
    ob = observation_batch(obs, device)
    bb = boundary_batch(bounds, device)
    b = len(obs)
    item = torch.zeros(b, dtype=torch.long, device=device)
    rot = torch.full((b,), 360, device=device)

    def once():
        h = model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
        model.stage1(h, ob["mask"])
        model.stage2(h, ob["mask"], item, rot, **bb)

    with torch.no_grad():
        once()
        if device.type == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        for _ in range(reps):
            once()
        if device.type == "cuda":
            torch.cuda.synchronize()
    ms = (time.perf_counter() - t0) / reps * 1000
    return ms, b / (ms / 1000)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--batches", default="1,4,16,64,256")
    ap.add_argument("--solve-s", type=float, default=20.0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--workers", type=int, default=2, help="(c): workers sharing one inference process")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = load_policy(args.checkpoint)[0] if args.checkpoint else ActorCritic()
    model.eval()
    batches = [int(b) for b in args.batches.split(",")]
    inst, obs, bounds = layouts_and_tokens(max(batches))
    result: dict = {"threads": torch.get_num_threads(), "layout_items": len(inst.copies)}
    devices = [torch.device("cpu")] + ([torch.device("cuda")] if torch.cuda.is_available() else [])
    for dev in devices:
        m = model.to(dev)
        for b in batches:
            ms, per_s = time_forward(m, obs[:b], bounds[:b], dev, reps=max(2, min(20, 256 // b)))
            result[f"{dev.type}_b{b}_ms"] = round(ms, 2)
            result[f"{dev.type}_b{b}_per_s"] = round(per_s, 1)
            print(f"{dev.type} batch {b:4d}: {ms:8.2f} ms per forward (both stages), {per_s:8.1f} layouts/s")
    model.to("cpu")
    if args.solve_s > 0:
        ckpt = args.checkpoint
        if ckpt is None:
            ckpt = str(Path("/tmp") / "hybridnest-bench-untrained.pt")
            save_policy(model, ckpt)
        for stage2 in ("exact", "policy"):
            sol = solve(inst, budget=args.solve_s, workers=1, seed=0, policy=ckpt,
                        config={"policy_mix": 1.0, "policy_episodes": 16, "policy_stage2": stage2})
            share = sol.stats["policy_model_s"] / sol.stats["wall_s"]
            result[f"solve_model_share_{stage2}"] = round(share, 3)
            result[f"solve_moves_per_s_{stage2}"] = round(sol.stats["moves"] / sol.stats["wall_s"], 1)
            print(f"policy-guided solve (stage 2 {stage2}, every move from the policy, 16 episodes): "
                  f"{share:.0%} of the time in the model, {result[f'solve_moves_per_s_{stage2}']} moves/s")
        for server in ("off", "on"):
            sol = solve(inst, budget=args.solve_s, workers=args.workers, seed=0, policy=ckpt,
                        config={"policy_mix": 1.0, "policy_episodes": 16, "policy_server": server})
            result[f"solve_moves_per_s_server_{server}"] = round(sol.stats["moves"] / sol.stats["wall_s"], 1)
            print(f"{args.workers} workers, inference server {server}: "
                  f"{result[f'solve_moves_per_s_server_{server}']} moves/s in all")
        result["server_speedup"] = round(result["solve_moves_per_s_server_on"]
                                         / result["solve_moves_per_s_server_off"], 3)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
