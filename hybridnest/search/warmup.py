"""The numba kernels, compiled once before a budget starts (a fresh install's first run).

Every kernel is cached on disk (`numba.njit(cache=True)`), but a fresh install, or a changed
source file, has no valid cache: compiling all of them takes about a minute on one core (47-70 s here), and each
worker process would compile them at once, inside the user's budget (issue 19: a first 30 s
solve spent 25 s at 0 %). So `solve` asks first whether any kernel lacks a fresh cache and, if
one does, compiles them all in the calling process on a small kit that reaches every kernel,
before its clock starts; the workers then load them from disk.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np
from numba.core.caching import FunctionCache
from numba.core.registry import CPUDispatcher

from hybridnest import arrangement, edge_grid, geometry, nfp, simplify, verify
from hybridnest.instance import load_instance
from hybridnest.nfp_cache import NFPCache

from . import separator
from .config import SearchConfig

KERNEL_MODULES = (arrangement, edge_grid, geometry, nfp, simplify, verify, separator)
COMPILE_MESSAGE = "compiling geometry kernels, first run only (about a minute)"

# Small, and every feature a kernel specializes on: a frame with a hole that takes other copies
# (NFPs of holed shapes both ways), non-convex and convex copies, quantities and spacing.
WARMUP_KIT = {"name": "warmup", "spacing": 0.5, "items": [
    {"id": "frame", "outline": [[0, 0], [40, 0], [40, 30], [0, 30]],
     "holes": [[[8, 8], [8, 22], [32, 22], [32, 8]]]},
    {"id": "l", "outline": [[0, 0], [12, 0], [12, 4], [4, 4], [4, 12], [0, 12]], "quantity": 2},
    {"id": "tri", "outline": [[0, 0], [9, 0], [2, 7]], "quantity": 2}]}
WARMUP_MOVES = 400


def kernels() -> list[CPUDispatcher]:
    """The disk-cached kernels that a solve runs (not those always inlined into their callers,
    which have no cache of their own)."""
    found = {id(f): f for m in KERNEL_MODULES for f in vars(m).values()
             if isinstance(f, CPUDispatcher) and isinstance(f._cache, FunctionCache)
             and f.targetoptions.get("inline", "never") == "never"}
    return list(found.values())


def needs_compiling() -> bool:
    """Whether some kernel has no fresh cache on disk (none yet, or its source changed). Reads
    numba's cache index (numba 0.59-0.68); anything unexpected counts as "needs compiling"."""
    try:
        return any(not f._cache._cache_file._load_index() for f in kernels())
    except Exception:   # another numba's internals: compiling up front is always safe
        return True


def compile_kernels() -> None:
    """Run every kernel once, with the argument types a solve gives them."""
    from .driver import run_worker

    inst = load_instance(WARMUP_KIT)          # the outline checks (_first_self_crossing)
    run_worker(inst, seed=0, worker=0, budget_s=None, moves=WARMUP_MOVES, cfg=SearchConfig())
    shapes = NFPCache(inst).shapes            # the exact fallback route of the NFP
    nfp.no_fit_polygon(shapes[0], shapes[1], 1.0, clipper_route=True)
    nfp.convolution_cycle(np.ascontiguousarray(shapes[1].rings[0]), np.ascontiguousarray(-shapes[2].rings[0]))
    simplify.inflated(shapes[0].rings, 4, 0.05, 1.0)     # only dense outlines reach it in a solve
    # kernels only other kernels call: a caller loaded from its cache does not refresh theirs
    pts, starts = geometry.packed_rings(shapes[0].rings)
    verify._in_material(0.0, 0.0, pts, starts, 0.0, 0.0, True)


def ensure_compiled(on_status: Callable[[str], None] | None = None) -> float:
    """Compile the kernels if their cache is cold; returns the seconds it took (0 when warm).
    `on_status` hears COMPILE_MESSAGE first (default: a warning on stderr)."""
    if not needs_compiling():
        return 0.0
    if on_status is None:
        import logging

        logging.getLogger("hybridnest").warning("hybridnest: %s", COMPILE_MESSAGE)
    else:
        on_status(COMPILE_MESSAGE)
    t0 = time.monotonic()
    compile_kernels()
    return time.monotonic() - t0
