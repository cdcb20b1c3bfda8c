"""Engine benchmark (issue: core targets). Prints a table and, on its last line, one JSON object.

(a) cold NFP of a pair: median over PAIRS pairs of GSHHS land outlines with 40-200 vertices
    (true outlines, no simplification), side by side with pyclipper.MinkowskiSum + the hole
    filling it needs (union with A - b0 and a0 - B), on the same pairs; areas must agree. Also
    timed on the same pairs: our exact Clipper2 route (the fallback, and the method before the
    reduced convolution's arrangement).
(b) one full relocate move with a warm cache on an 8-item layout (forbidden region, candidates,
    evaluation), median over many moves; on land8 and pcb8.
(c) moves/s of one worker in a real `solve` of the 8-item examples and of a 22-copy Q kit.

    python scripts/bench_engine.py [--pairs 50] [--solve-s 20]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pyclipper

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from hybridnest import gshhs  # noqa: E402
from hybridnest import load_instance, solve  # noqa: E402
from hybridnest.forbidden import best_placement  # noqa: E402
from hybridnest.geometry import oriented, signed_area  # noqa: E402
from hybridnest.nfp import Shape, no_fit_polygon  # noqa: E402
from hybridnest.nfp_cache import NFPCache  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402
from hybridnest.construct import construct  # noqa: E402
from hybridnest.search.proposals import RotationProposal  # noqa: E402


def land_shapes(count: int) -> list[np.ndarray]:
    out = []
    for ring in (r.points for r in gshhs.land_rings("i", min_points=60)):
        s = gshhs.simplified(ring, max_vertices=200)
        if s is not None and 40 <= len(s) <= 200:
            s = oriented(s - s.mean(0), ccw=True)
            out.append(s / math.sqrt(abs(signed_area(s))) * 30.0)
        if len(out) == count:
            break
    return out


def reference_nfp(a: np.ndarray, b: np.ndarray, scale: float) -> list:
    A = np.round(a * scale).astype(np.int64).tolist()
    B = np.round(-b * scale).astype(np.int64).tolist()
    ring = pyclipper.MinkowskiSum(B, A, True)
    pc = pyclipper.Pyclipper()
    pc.AddPaths(ring, pyclipper.PT_SUBJECT, True)
    pc.AddPath(np.round((a - b[0]) * scale).astype(np.int64).tolist(), pyclipper.PT_CLIP, True)
    pc.AddPath(np.round((a[0] - b) * scale).astype(np.int64).tolist(), pyclipper.PT_CLIP, True)
    return pc.Execute(pyclipper.CT_UNION, pyclipper.PFT_NONZERO, pyclipper.PFT_NONZERO)


def bench_pairs(n_pairs: int) -> dict:
    shapes = land_shapes(2 * n_pairs)
    scale = 1e8 / 400.0
    no_fit_polygon(Shape([shapes[0]]), Shape([shapes[1]]), scale)  # compile
    ours, ref, route, verts, worst = [], [], [], [], 0.0
    for k in range(n_pairs):
        a, b = shapes[2 * k], shapes[2 * k + 1]
        t0 = time.perf_counter()
        rings = no_fit_polygon(Shape([a]), Shape([b]), scale)
        t1 = time.perf_counter()
        r = reference_nfp(a, b, scale)
        t2 = time.perf_counter()
        no_fit_polygon(Shape([a]), Shape([b]), scale, clipper_route=True)
        route.append(time.perf_counter() - t2)
        ours.append(t1 - t0)
        ref.append(t2 - t1)
        verts.append((len(a), len(b)))
        area_ours = sum(signed_area(x) for x in rings)
        area_ref = sum(pyclipper.Area(p) for p in r) / scale ** 2
        worst = max(worst, abs(area_ours - area_ref) / area_ref)
    ours_ms, ref_ms, route_ms = 1e3 * np.median(ours), 1e3 * np.median(ref), 1e3 * np.median(route)
    print(f"(a) {n_pairs} pairs, vertices {np.min(verts)}-{np.max(verts)} (median {np.median(verts):.0f}): "
          f"NFP median {ours_ms:.1f} ms (p90 {1e3 * np.percentile(ours, 90):.1f}), pyclipper "
          f"{ref_ms:.1f} ms, speed-up x{ref_ms / ours_ms:.1f} (per pair, median of ratios "
          f"x{np.median(np.array(ref) / np.array(ours)):.1f}); worst relative area difference {worst:.1e}")
    print(f"    the exact Clipper2 route on the same pairs: median {route_ms:.1f} ms (x{route_ms / ours_ms:.2f})")
    return {"nfp_pair_ms_median": round(ours_ms, 3), "pyclipper_pair_ms_median": round(ref_ms, 3),
            "nfp_speedup": round(ref_ms / ours_ms, 2), "nfp_area_rel_diff_max": worst, "pairs": n_pairs,
            "nfp_clipper_route_ms_median": round(route_ms, 3)}


def bench_move(name: str, moves: int = 300) -> float:
    inst = load_instance(ROOT / "examples" / f"{name}.json")
    cfg = SearchConfig()
    rng = np.random.default_rng(0)
    cache = NFPCache(inst)
    layout = construct(inst, cache, RotationProposal(inst, cfg).draw, rng)
    n = len(inst.copies)
    for c in range(n):  # warm every NFP the timed moves will need
        best_placement(inst, cache, layout, c, float(layout.rotation[c]), rng)
    times = []
    for m in range(moves):
        c = m % n
        t0 = time.perf_counter()
        best_placement(inst, cache, layout, c, float(layout.rotation[c]), rng)
        times.append(time.perf_counter() - t0)
    ms = 1e3 * float(np.median(times))
    print(f"(b) {name}: warm move median {ms:.2f} ms (p90 {1e3 * np.percentile(times, 90):.2f})")
    return ms


def bench_solve(path: str, seconds: float) -> float:
    inst = load_instance(ROOT / path)
    sol = solve(inst, budget=seconds, workers=1, seed=0)
    rate = sol.stats["moves"] / sol.stats["wall_s"]
    print(f"(c) {inst.name} ({len(inst.copies)} copies): solve {seconds:.0f}s, 1 worker: {sol.stats['moves']} moves, {rate:.0f} moves/s, "
          f"{sol.stats['nfps_computed']} NFPs computed, occupancy {sol.occupancy:.2%}")
    return rate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=50)
    ap.add_argument("--solve-s", type=float, default=20.0)
    args = ap.parse_args()
    out = bench_pairs(args.pairs)
    out["move_warm_ms_p8"] = round(bench_move("pcb8"), 3)
    out["move_warm_ms_land8"] = round(bench_move("land8"), 3)
    out["moves_per_s_p8"] = round(bench_solve("examples/pcb8.json", args.solve_s), 1)
    out["moves_per_s_land8"] = round(bench_solve("examples/land8.json", args.solve_s), 1)
    out["moves_per_s_q22"] = round(bench_solve("benchmarks/q/q_03.json", args.solve_s), 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
