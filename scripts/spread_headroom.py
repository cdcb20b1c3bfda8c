"""Before a learned choice of the pose search's spread: does anything predict which cached angle
wins? One worker runs a fixed number of moves on each kit with the spread drawn uniformly (the
default); every pose search that spread over two cached angles is recorded with its winner (the
copy's own rotation or one of the two), and each candidate with two features: the angle prior's
weight (a checkpoint's `PolicyProposer.angle_weights`, read but not used) and how often that
angle had won before on this item (the record `pose_spread` "bandit" keeps). Prints how often the
winning spread angle is the one of the higher feature.

    python scripts/spread_headroom.py benchmarks/p8/p8_00.json benchmarks/p8/p8_03.json \\
        --policy hybridnest/policy/checkpoints/p8.pt --moves 4000
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from hybridnest.instance import load_instance  # noqa: E402
from hybridnest.search import separator  # noqa: E402
from hybridnest.search.config import SearchConfig  # noqa: E402
from hybridnest.search.driver import run_worker  # noqa: E402
from hybridnest.search.warmup import ensure_compiled  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kits", nargs="+")
    ap.add_argument("--policy", required=True, help="the checkpoint whose angle prior is read")
    ap.add_argument("--moves", type=int, default=4000)
    args = ap.parse_args()
    ensure_compiled(None)
    events = []   # (winner 0/1/2, [(prior weight, past wins) for each spread angle])
    seen = {}
    spread_rotations, best_pose = separator._spread_rotations, separator._best_pose

    def recorded_spread(rotations, k, rot, rng):
        seen.update(rotations=rotations, k=k, rot=rot)
        return spread_rotations(rotations, k, rot, rng)

    def recorded_pose(ov, c, rots, box, rng):
        found = best_pose(ov, c, rots, box, rng)
        if len(rots) == 3 and found is not None and seen.get("rot") == rots[0]:
            r, k, wins = seen["rotations"], seen["k"], seen["wins"]
            events.append((rots.index(found[1]), [(r.prior_weight(k, a), wins[k, a]) for a in rots[1:]]))
            if found[1] != rots[0]:
                wins[k, found[1]] += 1
        return found

    separator._spread_rotations, separator._best_pose = recorded_spread, recorded_pose
    # prior_angles above 0 makes the driver read the angle prior; this small, it is never drawn from
    cfg = SearchConfig(policy=args.policy, policy_mix=0.0, prior_angles=1e-12)
    for kit in args.kits:
        seen.clear()
        seen["wins"] = Counter()
        res = run_worker(load_instance(kit), 0, 0, None, args.moves, cfg)
        print(f"{Path(kit).stem}: {res.occupancy:.2%} after {args.moves} moves, {len(events)} pose searches so far")
    winners = np.array([w for w, _ in events])
    print(f"{len(events)} pose searches over 2 cached angles: the copy's own rotation won "
          f"{np.mean(winners == 0):.1%}, a spread angle {np.mean(winners > 0):.1%}")
    for j, name in enumerate(("the angle prior's weight", "its wins before")):
        higher = lower = 0
        for w, f in events:
            if w > 0 and f[0][j] != f[1][j]:
                higher += f[w - 1][j] > f[2 - w][j]
                lower += f[w - 1][j] < f[2 - w][j]
        print(f"{name}: where the two differ, the winning spread angle is the higher one "
              f"{higher} times, the lower {lower} ({higher / max(higher + lower, 1):.1%})")


if __name__ == "__main__":
    main()
