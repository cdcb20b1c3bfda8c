"""Teachers for the policy (hybridnest/policy/imitation.py): samples of (observation, ∂F tokens,
copy, rotation bin, ∂F point) drawn from the search, in two kinds (`TEACHERS`).

`heuristic`: samples of the search's own proposal (hybridnest/search/proposals.py): the copy it picks (biased to
the bounding box's edge), the rotation it draws (keep, nudge, the item's axes or fresh), and, on
the resampled ∂F, the point nearest to the exact least-cost placement. They come from heuristic
trajectories (moves kept when not worse), so states look like those of a real search.

`search` (expert iteration, issue 20): the full search (compression, elites, final phase) solves a
drawn kit for a few seconds, and each sample displaces one copy of its best layout to a random pose
on its ∂F and asks for the way back: that copy, the rotation bin to its best rotation and the ∂F
point nearest its best translation. The policy then learns what survives into the search's best
layouts, which no single heuristic move knows.

They live here, not in policy/, because they drive the search: policy/ never imports search/.
"""

from __future__ import annotations

import numpy as np

from hybridnest.construct import construct
from hybridnest.env import KitSource, LayoutView, rotation_bin
from hybridnest.forbidden import best_placement
from hybridnest.layout import Layout, layout_cost
from hybridnest.nfp_cache import NFPCache

from .config import SearchConfig
from .driver import run_worker
from .proposals import RotationProposal, pick_copy

SEARCH_TEACHER_S = 4.0   # search seconds per kit whose best layout teaches (one worker)
DISPLACED = 32           # samples per best layout: one copy displaced each


def _sample(view: LayoutView, cache: NFPCache, layout: Layout, c: int, k: int, target: np.ndarray,
            progress: float, best: float) -> dict:
    """The sample of moving copy c of `layout` by rotation bin k to `target`: the observation, the
    ∂F tokens at the turned rotation and the index of the ∂F point nearest `target`."""
    tokens, pts = view.boundary(cache, layout, c, view.target_rotation(layout, c, k))
    nearest = int(np.argmin(np.hypot(*(pts - target).T)))
    return {"obs": view.observe(layout, progress, best), "bound": tokens, "item": c, "rotation": k, "place": nearest}


def heuristic_samples(kits: KitSource, count: int, seed: int, episode_moves: int = 40,
                      improving_only: bool = False) -> list[dict]:
    """`count` (observation, ∂F tokens, copy, rotation bin, ∂F point) of the heuristic. With
    `improving_only`, only the moves that lowered the layout's cost are kept (expert iteration's
    filter: the clone then prefers the heuristic's successful draws over its proposal as a whole)."""
    rng = np.random.default_rng([seed, 99])
    cfg = SearchConfig()
    out: list[dict] = []
    while len(out) < count:
        inst = kits.draw(rng)
        cache, view, rotations = NFPCache(inst), LayoutView(inst), RotationProposal(inst, cfg)
        layout = construct(inst, cache, rotations.draw, rng)
        cost = best_cost = layout_cost(inst, layout)
        for t in range(episode_moves):
            c = pick_copy(inst, layout, cfg, rng)
            current = float(layout.rotation[c])
            k = rotation_bin(current, rotations.draw(inst.copies[c], current, rng))
            rot = view.target_rotation(layout, c, k)
            p = best_placement(inst, cache, layout, c, rot, rng)
            if p is None:
                continue
            if not improving_only or p.cost < cost * (1 - 1e-9):
                out.append(_sample(view, cache, layout, c, k, p.translation, t / episode_moves,
                                   inst.total_area / best_cost))
            if p.cost <= cost * (1 + 1e-12):
                layout = layout.copy()
                layout.rotation[c], layout.translation[c], cost = rot, p.translation, p.cost
                best_cost = min(best_cost, cost)
            if len(out) >= count:
                break
    return out


def search_samples(kits: KitSource, count: int, seed: int, improving_only: bool = False,
                   budget_s: float = SEARCH_TEACHER_S) -> list[dict]:
    """`count` samples of the way back to the full search's best layouts (the module's `search`
    teacher). With `improving_only`, only those whose displaced layout costs more than the best
    (the way back is an improvement; a displacement into an equally good pose teaches nothing)."""
    rng = np.random.default_rng([seed, 98])
    cfg = SearchConfig()
    out: list[dict] = []
    while len(out) < count:
        inst = kits.draw(rng)
        best = run_worker(inst, int(rng.integers(2**31)), 0, budget_s, None, cfg).layout
        best_cost = layout_cost(inst, best)
        cache, view, rotations = NFPCache(inst), LayoutView(inst), RotationProposal(inst, cfg)
        for _ in range(DISPLACED):
            c = int(rng.integers(len(inst.copies)))
            away = rotations.fresh(inst.copies[c], rng)
            _, pts = view.boundary(cache, best, c, away)
            if not len(pts):
                continue
            displaced = best.moved(c, away, pts[int(rng.integers(len(pts)))])
            if improving_only and layout_cost(inst, displaced) <= best_cost * (1 + 1e-9):
                continue
            k = rotation_bin(away, float(best.rotation[c]))
            out.append(_sample(view, cache, displaced, c, k, best.translation[c], float(rng.random()),
                               inst.total_area / best_cost))
            if len(out) >= count:
                break
    return out


TEACHERS = {"heuristic": heuristic_samples, "search": search_samples}   # Args.imitation_teacher
