"""One search worker: population search by learning-to-improve episodes (DESIGN §6).

Each episode starts from the elite buffer (the seed: 30 % of starts) or from a random
constructive layout, and runs until `episode_patience` moves in a row found no better layout
(fixed-length episodes restarted deep layouts of many copies from scratch every few hundred
moves; benchmarks/README.md). It applies relocate and ruin-and-recreate moves, accepting those that do
not raise the panel cost, and compressions (hybridnest/search/separator.py: shrink the box, resolve the
overlaps) for a share of the time, kept when they succeed: a memetic mix, relocation explores
structures and compression tightens each episode's. With `compress_gate` (off by default: it
lost at equal time) a slice whose learned chance to separate is below it is redrawn
(hybridnest/search/compress_gate.py): failures run their separation to the last strike, most
of the compression moves. On a kit of a few parts an episode that
went stale goes on once more from its best put in a box of another aspect (`reshape_share`,
separator.reshape): compression only tightens the box shape an episode settled in. With a
policy (`SearchConfig.policy`), `policy_episodes` episodes advance in lock-step and a share of
their moves comes from the policy, batched; the policy may also rank the heuristic's own draws
of copies and rotations (`prior_copies`, `prior_rotations`, `prior_moves`:
policy_proposals.PolicyProposer.prior, read from an episode's layout when it changed, at most
every `prior_every` moves) and the elite an episode restarts from (`prior_elites`); and, read
once per solve, a share of its rotation proposals (`prior_angles`: PolicyProposer.angle_weights).
Episode results feed the elite buffer; in the last `final_share` of the budget every episode
starts from its best (which holds the other workers' best too), as sparrow ends with a
compression phase on its best layout. Stops at the deadline, after a fixed number of moves
(deterministic runs), or when told to.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from hybridnest.constants import DEBUG_CHECKS
from hybridnest.construct import construct
from hybridnest.lattice import box_cell, filled_cells, lattice_cells, lattice_layout, shelf_layout
from hybridnest.instance import Instance
from hybridnest.layout import Layout, bounding_box, layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import layout_problems

from .compress_gate import SHIPPED, CompressionGate, Record, features
from .config import SearchConfig
from .elite_buffer import EliteBuffer
from .policy_proposals import PriorReading
from .proposals import RotationProposal, heuristic_move, not_worse
from .separator import compress, draw_slice, reshape, shrinkable_axes
from .strip import StripExplorer, compression_step, explore_strip

COMPRESS_RANGE = 20.0   # compression slices are log-uniform in [compress_ratio / 20, compress_ratio]
GATE_DRAWS = 4          # slices drawn for the compression gate before an episode relocates instead
STEP_WEIGHT = 0.2       # a worker expects its next step to take the running mean of its steps' times
LATTICE_SHARE = 0.25    # a lattice start gives up after this share of the budget (its cells so far are kept)


@dataclass
class WorkerResult:
    occupancy: float
    layout: Layout
    moves: int = 0
    episodes: int = 0
    nfps: int = 0
    time_to_best_s: float = 0.0
    wall_s: float = 0.0
    model_s: float = 0.0       # in the policy's forward passes
    elites: list = field(default_factory=list)
    history: list = field(default_factory=list)   # (time.time(), occupancy) at each new best


@dataclass
class Hooks:
    """How a worker talks to the world: `should_stop()` polled every move; `on_tick(result)`
    called about every `SearchConfig.share_every_s`, returning elites from other workers;
    `inference`: the policy server's endpoint, when one serves this worker; `reserve_s()`: how
    long before the deadline to stop, for what happens after (handing out the best layout);
    `on_compression(features, separated, copy moves)`: each compression with overlaps to
    separate, its compress_gate.features (what scripts/train_compress_gate.py fits)."""
    should_stop: Callable[[], bool] = lambda: False
    on_tick: Callable[[WorkerResult], list] = lambda r: []
    inference: object | None = None
    reserve_s: Callable[[], float] = lambda: 0.0
    on_compression: Callable[[np.ndarray, bool, int], None] = lambda x, separated, moves: None


@dataclass
class Episode:
    """One learning-to-improve episode in progress."""
    layout: Layout
    cost: float
    best_cost: float
    best_layout: Layout
    moves: int = 0
    stale: int = 0               # moves since its best improved
    unshrinkable: float = -1.0   # the cost at which compression found nothing to do
    start: str = "elite"         # where it started: "elite", "lattice" or "construct"
    strip: StripExplorer | None = None   # strip mode's compression trajectory
    prior: PriorReading | None = None    # the learned prior's latest reading ...
    prior_of: Layout | None = None       # ... of this layout ...
    prior_at: int = 0                    # ... at this move
    reshaped: bool = False               # it went on once in a box of another shape (separator.reshape)
    axis_record: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))   # per axis: separated, tried


def run_worker(inst: Instance, seed: int, worker: int, budget_s: float | None, moves: int | None,
               cfg: SearchConfig, warm: Layout | None = None, hooks: Hooks | None = None) -> WorkerResult:
    hooks = hooks or Hooks()
    t0 = time.perf_counter()
    deadline = None if budget_s is None else t0 + budget_s
    rng = np.random.default_rng([seed, worker, inst.fingerprint])
    cache = NFPCache(inst)
    rotations = RotationProposal(inst, cfg)
    elite = EliteBuffer(cfg.elite_fraction, cfg.elite_min)
    proposer = None
    if cfg.policy and len(inst.copies) >= 2:   # a lone copy has no ∂F to choose on
        from .policy_proposals import PolicyProposer

        proposer = PolicyProposer(inst, cfg.policy, cfg, seed * 1000 + worker, hooks.inference, rotations.allowed)
        if cfg.prior_angles > 0 or cfg.pose_spread == "prior":
            rotations.angle_weights = proposer.angle_weights(rng, rotations.aligned)
    reads_prior = proposer is not None and max(cfg.prior_rotations, cfg.prior_copies, cfg.prior_moves) > 1
    total = inst.total_area
    res = WorkerResult(0.0, None)  # type: ignore[arg-type]
    if warm is not None:
        for c, k in enumerate(inst.copies):
            rotations.remember(k, float(warm.rotation[c]))
        elite.add(total / layout_cost(inst, warm), warm)
        res.occupancy, res.layout = total / layout_cost(inst, warm), warm.copy()
    next_tick = t0   # the first tick follows the first move: progress and anytime file at once

    # running mean of the time between two budget checks; once out, out for good (quick checks
    # in a row shrink the mean, and a stopped step must not be followed by another)
    checked = {"at": None, "step_s": 0.0, "out": False}

    def out_of_budget() -> bool:
        """Out of moves or stopped; or out of time, where the next step (about the running mean
        of the last ones) and the hooks' reserve would end past the deadline."""
        if checked["out"] or moves is not None and res.moves >= moves:
            return True
        now = time.perf_counter()
        if checked["at"] is not None:
            checked["step_s"] += STEP_WEIGHT * (now - checked["at"] - checked["step_s"])
        checked["at"] = now
        checked["out"] = deadline is not None and now + checked["step_s"] + hooks.reserve_s() >= deadline \
            or hooks.should_stop()
        return checked["out"]

    def final_progress() -> float | None:
        """How far into the last `final_share` of the budget (of the moves in a fixed-move run)
        the search is, 0 to 1; None before it."""
        if moves is not None:
            done = (res.moves - (1 - cfg.final_share) * moves) / max(cfg.final_share * moves, 1)
        elif deadline is not None:
            done = (time.perf_counter() - deadline) / max(cfg.final_share * budget_s, 1e-9) + 1
        else:
            return None
        return done if done >= 0 else None

    def in_final_phase() -> bool:
        return final_progress() is not None

    cells: dict[int, list] = {}   # item -> its lattice cells (hybridnest/lattice.py), at first use

    def lattice_start() -> Layout | None:
        """Each item's copies on a lattice along its own axes (some cells with smaller items'
        copies in their pockets), the blocks in shelves at the width of least panel cost:
        worker 0's first from all of an item's cells, the others from a random subset of them
        (other block shapes). None when the budget ends first, or after LATTICE_SHARE of it
        (an item's cells cost NFPs: on outlines of thousands of vertices a second each; the
        fillers of their pockets, on a kit of 150 outlines, 640 s); the items' cells done so
        far are kept, and the next lattice start goes on from there."""
        give_up = math.inf if budget_s is None else time.perf_counter() + LATTICE_SHARE * budget_s

        def stop() -> bool:
            return out_of_budget() or time.perf_counter() > give_up

        options = []
        for k, it in enumerate(inst.items):
            axes = rotations.aligned[k][:2]
            if k not in cells:
                if stop():
                    return None
                own = (lattice_cells(inst, cache, k, axes) if it.quantity > 1 else []) + \
                    [box_cell(inst, k, r) for r in axes]
                filled = filled_cells(inst, cache, own, rotations.aligned, stop)
                if filled is None:
                    return None
                cells[k] = filled + own
            some = rng.permutation(len(cells[k]))[:int(rng.integers(1, len(cells[k]) + 1))]
            options.append(cells[k] if res.episodes == 0 and worker == 0 else [cells[k][i] for i in some])
        layout = lattice_layout(inst, options)
        if DEBUG_CHECKS and layout is not None:
            problems = layout_problems(inst, layout)
            assert not problems, f"an invalid lattice start: {problems[0]}"
        return layout

    # the best episode of each kind of fresh start: a kind goes on only while it pays, judged
    # once each kind has ended an episode. Rows of boxes suit boards, not coastlines; and where
    # lattices win (many copies), greedy starts are worse and cost O(copies^2): 5 s at 400
    best_of_start = {"lattice": 0.0, "construct": 0.0}
    repeated = any(it.quantity > 1 for it in inst.items)
    # lattices where an item's copies tile (Q, 5-10 copies: -0.89 pp without them at 30 s); at 2-3
    # copies their rows of pairs outlive the search (M: +0.64 pp without), at 1 they are even
    # (P4, P8): benchmarks/README.md, "Lattice starts where copies repeat"
    lattices = cfg.lattice_starts > 0 and max(it.quantity for it in inst.items) >= cfg.lattice_copies

    # the plain greedy's shapes: the area alone grew wide_228 (150 outlines, 228 copies) into a
    # 35 x 3151 mm column that the search only tightened (benchmarks/README.md, "Strips")
    greedy_shapes = (1.0, cfg.greedy_aspect) if cfg.greedy_aspect and len(inst.copies) > cfg.greedy_copies \
        else None

    def pays(kind: str) -> bool:
        mine, other = best_of_start[kind], best_of_start["construct" if kind == "lattice" else "lattice"]
        return not mine or not other or mine >= other

    # a few parts settle in one box shape (columns, say) that compression only tightens; sparrow's
    # strip heights visit others: a stale episode goes on once in another (separator.reshape)
    reshapes = cfg.reshape_share > 0 and not inst.panel.bounded and 1 < len(inst.copies) <= cfg.reshape_copies

    def begin() -> Episode | None:
        start = "elite"
        # worker 0 starts from a lattice at once (a layout in a second), every worker where copies repeat
        first_lattice = res.episodes == 0 and (worker == 0 or repeated)
        if len(elite) and in_final_phase():   # sparrow's compression phase: intensify the best
            layout = elite.best()[1].copy()
        elif len(elite) and rng.random() < cfg.elite_rate or (res.episodes == 0 and len(elite)):
            if proposer is None or cfg.prior_elites == 1 or not proposer.critic_fits:
                layout = elite.sample(rng, cfg.elite_tournament)
            else:   # the critic picks among a few
                options = [elite.sample(rng) for _ in range(cfg.prior_elites)]
                layout = options[proposer.best_start(options)]
        elif lattices and (first_lattice or rng.random() < cfg.lattice_starts or not pays("construct")) \
                and pays("lattice") and (layout := lattice_start()) is not None:
            start = "lattice"
        else:
            start = "construct"
            if cfg.aspect_starts and rng.random() < cfg.aspect_starts:
                aim = cfg.aspect_max ** rng.random()
                shapes = (aim, aim)
            else:
                shapes = greedy_shapes
            layout = construct(inst, cache, rotations.draw, rng, shapes, out_of_budget)
            if layout is None:   # the budget ended first
                return None
        cost = layout_cost(inst, layout)
        return Episode(layout, cost, cost, layout, start=start)

    slices_prior = proposer is not None and cfg.prior_slices > 1 and proposer.has_slices

    def slice_of(ep: Episode) -> tuple[int, float] | None:
        """Where the episode's next compression takes its slice: the slice head's best of a few
        draws (prior_slices), an axis by Thompson sampling on the episode's record of which axis
        separated (compress_axis "bandit"); None: compress draws it."""
        if slices_prior:
            cuts = [draw_slice(inst, ep.layout, rng) for _ in range(cfg.prior_slices)]
            return cuts[proposer.best_slice(ep.layout, cuts)] if cuts[0] is not None else None
        if cfg.compress_axis == "bandit":
            axes = shrinkable_axes(inst, bounding_box(inst, ep.layout))
            if axes:
                won, tried = ep.axis_record[axes].T
                return axes[int(np.argmax(rng.beta(won + 1, tried - won + 1)))], float(rng.random())
        return None

    def policy_step(ep: Episode, proposal) -> tuple[Layout, float] | None:
        c, rot, p = proposal
        if p is None or not np.isfinite(p.cost):
            return None
        if cfg.policy_accept == "improve" and not not_worse(p.cost, ep.cost):
            return None
        return ep.layout.moved(c, rot, p.translation), p.cost

    spent = {"s": 0.0, "moves": 0}   # by compressions
    compress_moves = math.ceil(cfg.compress_moves * len(inst.copies)) if cfg.compress_moves > 0 else None
    # strip mode's episodes follow one exploration trajectory each (hybridnest/search/strip.py):
    # its attempts are slow, so the relocations in between do not use up the episode's patience
    strip_mode = inst.panel.height is not None and cfg.compress_share > 0
    share = cfg.strip_share if strip_mode else cfg.compress_share
    gate = CompressionGate.load(cfg.compress_gate_file or SHIPPED) if cfg.compress_gate > 0 else None
    record = Record()

    def slice_ratio(ep: Episode) -> tuple[float, np.ndarray] | None:
        """A compression's slice (log-uniform below compress_ratio, x the box) and its gate
        features; with the gate, the first of GATE_DRAWS whose chance to separate reaches
        compress_gate, None when none does."""
        for _ in range(GATE_DRAWS if gate is not None else 1):
            ratio = cfg.compress_ratio * COMPRESS_RANGE ** -rng.random()
            x = features(total / ep.cost, res.occupancy, ratio, len(inst.copies), record.share)
            if gate is None or gate.chance(x) >= cfg.compress_gate:
                return ratio, x
        return None

    def wants_compression(ep: Episode) -> bool:
        """Compress while compressions took less than their share: of the time, or of the moves
        in a fixed-move (deterministic) run; not a layout compression found nothing to do in
        (a single copy, or a box the panel's minimum sizes pad anyway)."""
        if share <= 0 or ep.cost == ep.unshrinkable:
            return False
        if moves is not None:
            return spent["moves"] < share * res.moves
        return spent["s"] < share * (time.perf_counter() - t0)

    # the episodes advance in lock-step so the policy serves their moves with one forward pass
    policy_moves = proposer is not None and cfg.policy_mix > 0
    episodes: list[Episode | None] = [None] * (cfg.policy_episodes if policy_moves else 1)
    while not out_of_budget():
        for e, ep in enumerate(episodes):
            if ep is not None and ep.stale >= cfg.episode_patience and reshapes and not ep.reshaped \
                    and not in_final_phase() and rng.random() < cfg.reshape_share:
                ep.reshaped = True
                step, made = reshape(inst, cache, rotations, ep.best_layout, cfg.reshape_max ** rng.uniform(-1, 1),
                                     cfg.reshape_slack, rng, out_of_budget)
                res.moves += made
                if step is not None:
                    (ep.layout, ep.cost), ep.stale = step, 0
            if ep is None or ep.stale >= cfg.episode_patience:
                if ep is not None:
                    res.episodes += 1
                    elite.add(total / ep.best_cost, ep.best_layout)
                    if ep.start in best_of_start:
                        best_of_start[ep.start] = max(best_of_start[ep.start], total / ep.best_cost)
                episodes[e] = begin()
        if out_of_budget():
            break
        proposals = {}
        if policy_moves:
            chosen = [e for e in range(len(episodes)) if rng.random() < cfg.policy_mix]
            if chosen:
                eps = [episodes[e] for e in chosen]
                proposals = dict(zip(chosen, proposer.propose(
                    cache, [ep.layout for ep in eps], [min(ep.moves / cfg.episode_patience, 1.0) for ep in eps],
                    [total / ep.best_cost for ep in eps], rng)))
        for e, ep in enumerate(episodes):
            if out_of_budget():
                break
            if moves is None:  # time-based runs only: a fixed move count must not depend on timing
                rotations.explore = cache.compute_s <= cfg.nfp_time_share * (time.perf_counter() - t0)
            made = 1
            if reads_prior:   # a reading holds until the layout changes (most moves are not taken)
                if ep.prior is None or ep.layout is not ep.prior_of and ep.moves >= ep.prior_at + cfg.prior_every:
                    ep.prior = proposer.prior(ep.layout, min(ep.moves / cfg.episode_patience, 1.0),
                                              total / ep.best_cost)
                    ep.prior_of, ep.prior_at = ep.layout, ep.moves
                rotations.prior = ep.prior
            if e in proposals:
                name, step = "policy", policy_step(ep, proposals[e])
            elif wants_compression(ep) and (strip_mode or (drawn := slice_ratio(ep)) is not None):
                name, started = "compress", time.perf_counter()
                if strip_mode:   # one exploration trajectory per episode
                    if ep.strip is None or ep.cost < ep.strip.cost * (1 - 1e-12):
                        ep.strip = StripExplorer.starting(inst, ep.layout, ep.cost)
                    progress = final_progress()   # the final phase compresses, as sparrow ends
                    phase = {} if progress is None else {"step": compression_step(progress), "disrupt": False}
                    step, made = explore_strip(inst, cache, rotations, ep.strip, rng, out_of_budget,
                                               cfg.strip_rounds, **phase)
                else:   # shrink the episode's box by a slice, separate
                    (ratio, x), cut = drawn, slice_of(ep)
                    step, made = compress(inst, cache, rotations, ep.layout, ep.cost, ratio, rng, out_of_budget,
                                          cfg.compress_swap, cut, compress_moves)
                    if cut is not None:
                        ep.axis_record[cut[0]] += (step is not None, 1)
                    if made > 0:
                        record.add(step is not None)
                        hooks.on_compression(x, step is not None, made)
                spent["s"] += time.perf_counter() - started
                spent["moves"] += made
                if made == 0:
                    ep.unshrinkable = ep.cost
            else:
                name, step = heuristic_move(inst, cache, rotations, ep.layout, ep.cost, cfg, rng, ep.prior)
            res.moves += max(made, 1)   # a compression counts every copy move it made
            ep.moves += 1
            if name == "compress" or not strip_mode:   # in strip mode patience counts exploration attempts
                ep.stale += 1
            if step is not None:
                ep.layout, ep.cost = step
                if DEBUG_CHECKS:
                    problems = layout_problems(inst, ep.layout)
                    assert not problems, f"{name} made an invalid layout: {problems[0]}"
                    assert abs(ep.cost - layout_cost(inst, ep.layout)) <= 1e-9 * ep.cost, "stale panel cost"
                if ep.cost < ep.best_cost * (1 - 1e-12):
                    ep.best_cost, ep.best_layout = ep.cost, ep.layout
                    ep.stale = 0
            if total / ep.best_cost > res.occupancy * (1 + 1e-12):
                res.occupancy, res.layout = total / ep.best_cost, ep.best_layout.copy()
                res.time_to_best_s = time.perf_counter() - t0
                res.history.append((time.time(), res.occupancy))
            now = time.perf_counter()
            if now >= next_tick:
                next_tick = now + cfg.share_every_s
                res.nfps, res.wall_s, res.elites = cache.computed, now - t0, elite.entries()[:4]
                for occ, lay in hooks.on_tick(res):
                    elite.add(occ, lay)
    if res.layout is None:  # stopped before any move: at a deadline a layout without NFPs
        res.layout = (shelf_layout(inst) if deadline is not None else None) or \
            construct(inst, cache, rotations.draw, rng)
        res.occupancy = total / layout_cost(inst, res.layout)
    res.nfps, res.wall_s, res.elites = cache.computed, time.perf_counter() - t0, elite.entries()[:4]
    res.model_s = proposer.model_s if proposer is not None else 0.0
    return res
