"""The search's heuristic as a teacher for the policy (hybridnest/policy/imitation.py).

Samples of the search's own proposal (hybridnest/search/proposals.py): the copy it picks (biased to
the bounding box's edge), the rotation it draws (keep, nudge, the item's axes or fresh), and, on
the resampled ∂F, the point nearest to the exact least-cost placement. They come from heuristic
trajectories (moves kept when not worse), so states look like those of a real search. It lives
here, not in policy/, because it drives the search's proposals: policy/ never imports search/.
"""

from __future__ import annotations

import numpy as np

from hybridnest.construct import construct
from hybridnest.env import KitSource, LayoutView, rotation_bin
from hybridnest.forbidden import best_placement
from hybridnest.layout import layout_cost
from hybridnest.nfp_cache import NFPCache

from .config import SearchConfig
from .proposals import RotationProposal, pick_copy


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
                tokens, pts = view.boundary(cache, layout, c, rot)
                nearest = int(np.argmin(np.hypot(*(pts - p.translation).T)))
                out.append({"obs": view.observe(layout, t / episode_moves, inst.total_area / best_cost),
                            "bound": tokens, "item": c, "rotation": k, "place": nearest})
            if p.cost <= cost * (1 + 1e-12):
                layout = layout.copy()
                layout.rotation[c], layout.translation[c], cost = rot, p.translation, p.cost
                best_cost = min(best_cost, cost)
            if len(out) >= count:
                break
    return out
