"""How a search spends its budget: one dataclass, so budget studies can tune it (DESIGN §6)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

# the separator's pose search takes its rotations' packs as a tuple of this length (one compiled kernel)
POSE_ROTATIONS_MAX = 8

# the JSON values a field of each annotated type takes (a whole number is a float too), and their name
VALUE_TYPES = {"int": (int, "a whole number"), "float": ((int, float), "a number"), "str": (str, "a string"),
               "str | None": ((str, type(None)), "a string or null")}


@dataclass
class SearchConfig:
    episode_patience: int = 150     # a learning-to-improve episode ends after this many moves without a new best
    elite_fraction: float = 0.001   # the seed: best 0.1 % of the layouts seen ...
    elite_min: int = 8              # ... but never fewer than this
    elite_rate: float = 0.3         # the seed: 30 % of episode starts resample the elite buffer
    elite_tournament: int = 1       # ... each from the best of this many uniform draws (1: the seed's one draw;
                                    # where the critic picks, prior_elites, it picks among its own draws)
    reshape_share: float = 0.0      # share of stale episodes that go on once more from their best in a box of
    reshape_max: float = 2.0        # another aspect, x1/reshape_max to x reshape_max (log-uniform), with
    reshape_slack: float = 0.03     # this much more area (separator.reshape); only on unbounded panels of
    reshape_copies: int = 16        # at most this many copies (more keep their lattices' structure)
    final_share: float = 0.2        # the last part of the budget starts every episode from the best layout
    aspect_starts: float = 0.5      # share of constructive starts aimed at a box shape (construct.py) ...
    aspect_max: float = 2.0         # ... of aspect ratio drawn log-uniformly in [1, aspect_max]; the others
    greedy_aspect: float = 4.0      # pay for a box longer than this : 1 as for that box (0: the area alone) ...
    greedy_copies: int = 16         # ... on kits of more copies (at fewer, a long box can be the best one)
    lattice_starts: float = 0.25    # share of fresh starts laid as lattices along the items' axes while they
                                    # pay (all of them once greedy starts stop paying: search/driver.py) ...
    lattice_copies: int = 4         # ... on kits where some item has at least this many copies (at 1-3 a
                                    # start of pairs in rows outlives the search: long boxes)
    boundary_pick: float = 0.6      # share of moves that pick a copy on the bounding box's edge
    ruin_rate: float = 0.2          # share of moves that lift and reinsert 2..ruin_max copies
    ruin_max: int = 3
    ruin_draws: int = 1             # a ruin-and-recreate move makes this many from the same layout, the least cost kept
    window_above: int = 40          # on kits of more copies, moves read only the NFPs near where they place ...
    window_size: float = 3.0        # ... within this many typical copy extents of an anchor copy, each way
    side_ruin: float = 0.0          # share of ruins that lift every copy touching one side of the box
    compress_share: float = 0.5     # share of the time spent shrinking episodes' boxes and separating overlaps
    compress_ratio: float = 0.005   # the largest slice taken out, x the box (hybridnest/search/driver.py)
    compress_axis: str = "uniform"  # the axis a compression shrinks: "uniform" draws; "bandit" draws each from
                                    # the episode's record of which axis separated (Thompson sampling)
    compress_swap: float = 0.0      # compressions that first swap two large copies (lost on P8 at 0.3)
    compress_moves: float = 0.0     # a compression gives up after this many copy moves per copy (0: only when
                                    # the separator's strikes run out, which is most of its moves)
    compress_gate: float = 0.0      # try only slices whose learned chance to separate reaches this
                                    # (search/compress_gate.py; the episode relocates when none of a few
                                    # does); 0: every slice drawn
    compress_gate_file: str | None = None   # the gate's fit (scripts/train_compress_gate.py); None: the shipped
    separator_rotations: int = 1    # a separator's copy move that tries another rotation (ROTATE_SHARE of them, on
                                    # items of many angles: separator.py) tries this many drawn, the least overlap kept
    pose_rotations: int = 3         # a separator's pose search spreads its samples over the copy's rotation and
                                    # this many - 1 of the item's cached angles (sparrow draws each sample's
                                    # angle; 1: the copy's own only, P8 -0.64 pp at 60 s: benchmarks/README.md)
    strip_rounds: int = 30          # strip mode's separator: rounds without progress per strike (search/strip.py)
    strip_share: float = 0.85       # strip mode's compress_share: the separator is its optimizer, as in sparrow
    quarter_turns: float = 0.75     # freely turning items with this share of their outline along their own
                                    # axes (boards) take only quarter turns from them (geometry.axis_share)
    keep_rotation: float = 0.35     # rotation proposals: keep, nudge by a few bins, take one of
    nudge_rotation: float = 0.2     # the item's own axes (min-area rectangle), lay one of its
    aligned_rotation: float = 0.15  # `edge_count` longest hull edges along an axis, reuse an
    edge_rotation: float = 0.0      # angle whose NFPs are cached, or draw a fresh one (the rest)
    cached_rotation: float = 0.2
    edge_count: int = 3
    nudge_bins: int = 6
    nfp_time_share: float = 0.25    # new angles only while NFPs took less than this share of time (where many
                                    # distinct outlines come, most moves meet a new pair: benchmarks/README.md)
    share_every_s: float = 2.0      # workers exchange elites this often
    write_every_s: float = 2.0      # the anytime file is rewritten at most this often
    # the learned policy as a proposal distribution (hybridnest/search/policy_proposals.py)
    policy: str | None = None       # checkpoint path; None: heuristic proposals only
    policy_episodes: int = 16       # episodes per worker advancing in lock-step (one forward pass)
    policy_mix: float = 0.5         # share of moves the policy proposes (the rest: heuristic)
    policy_temperature: float = 1.0
    policy_stage2: str = "exact"    # "exact": least-cost point of ∂F; "policy": the stage-2 head
    policy_accept: str = "improve"  # "improve": keep a policy move only if not worse; "always": the MDP
    policy_server: str = "auto"     # one inference process batching all workers: "on", "off", "auto" (with a GPU)
    # the policy's stage-1 heads ranking the heuristic's own draws (policy_proposals.PolicyProposer.prior):
    # this many candidates (1: the heuristic alone), the one the prior scores best taken
    prior_rotations: int = 1        # RotationProposal's uniform branches (moves, compression, starts)
    prior_copies: int = 1           # which copy a relocation or a ruin picks
    prior_moves: int = 1            # a relocation's (copy, rotation) draws, both heads judging together
    prior_elites: int = 1           # which elite an episode restarts from (the critic's value)
    prior_slices: int = 1           # where a compression takes its slice (the slice head's best of this many draws)
    prior_every: int = 100          # the prior reads the episode's layout at its start, then once it changed,
                                    # at most every this many moves
    prior_temperature: float = 0.0  # 0: take the best-scored candidate; > 0: draw one with probability
                                    # ∝ exp(score / prior_temperature) (policy_proposals.PriorReading)
    prior_angles: float = 0.0       # share of rotation proposals drawn from the policy's angle prior, read
                                    # once per solve (PolicyProposer.angle_weights; a branch of the mix
                                    # above, after edge_rotation; the `angles` teacher trains it)
    pose_spread: str = "uniform"    # how the pose search draws its pose_rotations - 1 cached angles: "uniform";
                                    # "prior": by the angle prior's weights (a policy's, read once per solve;
                                    # uniform without one); "bandit": Thompson sampling on each angle's record
                                    # of winning the pose searches it joined (RotationProposal.pick_cached)

    @classmethod
    def from_dict(cls, d: dict) -> "SearchConfig":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown search option {unknown[0]!r}")
        types = {f.name: f.type for f in fields(cls)}
        for name, value in d.items():
            kinds, words = VALUE_TYPES[types[name]]
            if isinstance(value, bool) or not isinstance(value, kinds):
                raise ValueError(f"{name}: expected {words}, got {json.dumps(value)[:40]}")
        cfg = cls(**d)
        if cfg.policy_stage2 not in ("exact", "policy"):
            raise ValueError(f"policy_stage2 must be 'exact' or 'policy', got {cfg.policy_stage2!r}")
        if cfg.policy_accept not in ("improve", "always"):
            raise ValueError(f"policy_accept must be 'improve' or 'always', got {cfg.policy_accept!r}")
        if cfg.policy_server not in ("auto", "on", "off"):
            raise ValueError(f"policy_server must be 'auto', 'on' or 'off', got {cfg.policy_server!r}")
        if not 0 <= cfg.final_share <= 1:
            raise ValueError(f"final_share must be in [0, 1], got {cfg.final_share!r}")
        if not (0 <= cfg.compress_share <= 1 and 0 <= cfg.strip_share <= 1):
            raise ValueError("compress_share and strip_share must be in [0, 1]")
        if not 0 <= cfg.aspect_starts <= 1 or cfg.aspect_max < 1 or not 0 <= cfg.lattice_starts <= 1:
            raise ValueError("aspect_starts and lattice_starts must be in [0, 1] and aspect_max >= 1")
        if cfg.greedy_aspect != 0 and cfg.greedy_aspect < 1:
            raise ValueError(f"greedy_aspect must be 0 (the area alone) or >= 1, got {cfg.greedy_aspect!r}")
        if cfg.lattice_copies < 1:
            raise ValueError(f"lattice_copies must be >= 1, got {cfg.lattice_copies!r}")
        if not 0 <= cfg.policy_mix <= 1 or cfg.policy_temperature <= 0 or cfg.policy_episodes < 1:
            raise ValueError("policy_mix must be in [0, 1], policy_temperature > 0, policy_episodes >= 1")
        if cfg.pose_spread not in ("uniform", "prior", "bandit"):
            raise ValueError(f"pose_spread must be 'uniform', 'prior' or 'bandit', got {cfg.pose_spread!r}")
        if cfg.compress_axis not in ("uniform", "bandit"):
            raise ValueError(f"compress_axis must be 'uniform' or 'bandit', got {cfg.compress_axis!r}")
        if min(cfg.prior_rotations, cfg.prior_copies, cfg.prior_moves, cfg.prior_elites, cfg.prior_slices,
               cfg.prior_every, cfg.elite_tournament, cfg.separator_rotations, cfg.pose_rotations, cfg.ruin_draws) < 1:
            raise ValueError("prior_rotations, prior_copies, prior_moves, prior_elites, prior_slices, prior_every, "
                             "elite_tournament, separator_rotations, pose_rotations and ruin_draws must be >= 1")
        if cfg.pose_rotations > POSE_ROTATIONS_MAX:
            raise ValueError(f"pose_rotations must be at most {POSE_ROTATIONS_MAX}, got {cfg.pose_rotations!r}")
        if not 0 <= cfg.prior_angles <= 1 or not 0 <= cfg.edge_rotation <= 1 or cfg.edge_count < 1:
            raise ValueError("prior_angles and edge_rotation must be in [0, 1], edge_count >= 1")
        if not 0 <= cfg.reshape_share <= 1 or cfg.reshape_max < 1 or cfg.reshape_slack < 0:
            raise ValueError("reshape_share must be in [0, 1], reshape_max >= 1 and reshape_slack >= 0")
        if not 0 <= cfg.compress_gate < 1:
            raise ValueError(f"compress_gate must be in [0, 1), got {cfg.compress_gate!r}")
        if cfg.compress_gate_file is not None and not Path(cfg.compress_gate_file).is_file():
            raise ValueError(f"compress_gate_file {cfg.compress_gate_file!r} is not a file")
        if cfg.compress_moves < 0:
            raise ValueError(f"compress_moves must be >= 0 (0: no limit), got {cfg.compress_moves!r}")
        if cfg.prior_temperature < 0:
            raise ValueError(f"prior_temperature must be >= 0, got {cfg.prior_temperature!r}")
        return cfg

    def to_dict(self) -> dict:
        return asdict(self)
