"""Dense outlines: the outline check, the convex hull and the conservative simplifier at
thousands of vertices, side by side with the same functions at a reference commit (default
276e3b6: each edge tested against every other, one linear scan per simplifier step, the hull's
points deduplicated first). Prints, per ring and function, the seconds of each and whether they
give the same result (they must: the edge grid only skips tests that cannot succeed, the heap
takes the same cheapest step, GEOS's hull ignores repeated points).

    python scripts/bench_dense.py [--reference 276e3b6] [--sizes 1000,5000,20000]

A ring here is a wiggly closed curve (a coastline or finely flattened CAD arcs stand-in): a
smooth one and one with radial noise (a notch at every few vertices, the simplifier's many
steps); and the grid's worst case, a star whose every edge spans the shape. Each is simplified
to DENSE_OUTLINE vertices within DENSE_INFLATION and DENSE_DEVIATION, as a solve does.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hybridnest import geometry, simplify  # noqa: E402
from hybridnest.constants import DENSE_DEVIATION, DENSE_INFLATION, DENSE_OUTLINE  # noqa: E402
from hybridnest.geometry import diameter  # noqa: E402


def reference_module(commit: str, path: str) -> types.ModuleType:
    """The module at `path` as it was at `commit`, inside the hybridnest package (its kernels
    compiled afresh: numba caches only functions read from files)."""
    source = subprocess.run(["git", "show", f"{commit}:{path}"], cwd=ROOT, check=True, capture_output=True,
                            text=True).stdout.replace("cache=True", "cache=False")
    module = types.ModuleType(f"hybridnest._reference_{Path(path).stem}")
    module.__package__ = "hybridnest"
    exec(compile(source, f"{commit}:{path}", "exec"), module.__dict__)
    return module


def wiggly(n: int, noise: float, seed: int) -> np.ndarray:
    """A CCW ring of n vertices: a lobed curve of radius 50, radial noise of `noise` x it."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 50 * (1 + 0.15 * np.sin(5 * t) + 0.05 * np.sin(37 * t + seed)) * (1 + noise * rng.uniform(-1, 1, n))
    return np.c_[r * np.cos(t), r * np.sin(t)]


def spiky(n: int) -> np.ndarray:
    """The grid's worst case: a star of n / 2 spikes of radius 50 about a core of radius 1,
    every edge across the shape and all of them meeting at its centre."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = np.where(np.arange(n) % 2 == 0, 50.0, 1.0)
    return np.c_[r * np.cos(t), r * np.sin(t)]


def timed(f, *args):
    f(*args)   # compiled, and warm
    t0 = time.perf_counter()
    out = f(*args)
    return out, time.perf_counter() - t0


def same(a, b) -> bool:
    """Equal results: arrays exactly, lists of them element by element, anything else by ==."""
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(same, a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and np.array_equal(a, b)
    return a == b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default="276e3b6")
    ap.add_argument("--sizes", default="1000,5000,20000")
    opts = ap.parse_args()
    old_geometry = reference_module(opts.reference, "hybridnest/geometry.py")
    old_simplify = reference_module(opts.reference, "hybridnest/simplify.py")
    functions = {   # name -> (at the reference, now, its arguments for a ring)
        "self_crossing": (old_geometry.self_crossing, geometry.self_crossing, lambda r: (r,)),
        "convex_hull": (old_geometry.convex_hull, geometry.convex_hull, lambda r: (r,)),
        f"inflated to {DENSE_OUTLINE}": (old_simplify.inflated, simplify.inflated, lambda r: (
            [r], DENSE_OUTLINE, DENSE_INFLATION, DENSE_DEVIATION * diameter(r))),
    }
    print(f"| ring | vertices | function | {opts.reference} | now | ratio | same result |")
    print("|---|---:|---|---:|---:|---:|---|")
    for n in map(int, opts.sizes.split(",")):
        for name, ring in (("smooth", wiggly(n, 0.0, n)), ("noisy", wiggly(n, 2e-3, n)), ("spiky", spiky(n))):
            for function, (old, new, args) in functions.items():
                out_old, s_old = timed(old, *args(ring))
                out_new, s_new = timed(new, *args(ring))
                print(f"| {name} | {n} | {function} | {s_old:.4f} s | {s_new:.4f} s | {s_old / s_new:.1f}x "
                      f"| {'yes' if same(out_old, out_new) else 'NO'} |", flush=True)


if __name__ == "__main__":
    main()
