"""Teachers for the policy (hybridnest/policy/imitation.py): samples of (observation, ∂F tokens,
copy, rotation bin, ∂F point) or of candidates and their worth, drawn from the search, in the
kinds of `TEACHERS`.

`heuristic`: samples of the search's own proposal (hybridnest/search/proposals.py): the copy it picks (biased to
the bounding box's edge), the rotation it draws (keep, nudge, the item's axes or fresh), and, on
the resampled ∂F, the point nearest to the exact least-cost placement. They come from heuristic
trajectories (moves kept when not worse), so states look like those of a real search.

`search` (expert iteration, issue 20): the full search (compression, elites, final phase) solves a
drawn kit for SEARCH_TEACHER_MOVES moves, and each sample displaces one copy of its best layout as a search
move would (a rotation the search's proposal draws from the best one: kept, nudged, aligned or
fresh; a ∂F point among those nearest its best translation) and asks for the way back: that
copy, the rotation bin to its best rotation and the ∂F point nearest its best translation. The
policy then learns what survives into the search's best layouts, which no single heuristic move
knows. (Round 1 displaced copies to uniformly random poses: the way back's rotation was near
random too, and the rotation head did not learn, 6.0 nats against a uniform 6.58.)

`ranking` (issue 20, "rank the heuristic's draws"): at states of the heuristic's relocation walks
(from a constructive start and from the full search's best layout), RANKING_CANDIDATES
relocations drawn as the search draws them, each with the gain its least-cost placement would
make. A checkpoint trained on them (hybridnest/policy/imitation.py's listwise loss) scores a
relocation by how likely it is the best of the heuristic's draws, which is how the search uses
it (SearchConfig.prior_moves): the target is the heuristic's own distribution reweighted by what
paid, not a move the heuristic would rarely draw.

`lookahead` (issue 20, "label a draw by what it leads to"): the `ranking` teacher's states and
draws, each draw judged by the least cost the heuristic's next RANKING_LOOKAHEAD moves (relocations
and ruins in the driver's mix) reach from the layout it leads to, every draw of a state followed
by the same random numbers. A one-step gain rewards the draw that improves now, which the search
takes anyway; the lookahead rewards the draw that opens the next improvements, and a rejected
draw scores what the walk would find without it.

`angles` (issue 20, "encode once"): the angles the full search's best layouts give each item,
asked of the kit as it looks before the search starts (in shelves, each item along its own
axes in a random quarter turn), for an angle prior read once per solve (SearchConfig.prior_angles).

`elites` (issue 20, "train the critic on the decision it is used for"): the full search's best
elites, each followed by ELITE_FOLLOW moves of the search on common random numbers and judged
by the best it reaches. The critic picks among elites where it is asked (SearchConfig.prior_elites);
trained by the listwise loss on V over them (hybridnest/policy/imitation.py), it learns which
start pays, rather than the value of a PPO episode it was trained for so far.

`slices` (issue 20, "which slice a compression takes"): layouts of the full search's best
elites, each with SLICE_CANDIDATES slices drawn where a compression would take them and the
share of SLICE_TRIES compressions at each that separated. Where the slice is taken decides much
of whether a compression succeeds, and the same positions keep winning on a layout
(scripts/separator_headroom.py --cuts); the slice head learns to rank a layout's slices
(SearchConfig.prior_slices). Measured: most of that room is the axis, and a head trained on 512
P8 layouts picks no better than a draw (hybridnest/policy/checkpoints/README.md).

`store_samples` (`hybridnest teach`) draws a teacher's samples into a folder in seeded shards, so
a long generation runs in the background, resumes where it stopped and trains any number of
runs (`hybridnest train --imitation-data`, read by hybridnest/policy/imitation.py's
`stored_samples`).

They live here, not in policy/, because they drive the search: policy/ never imports search/.
"""

from __future__ import annotations

import inspect
import json
import os
import pickle
from functools import partial
from pathlib import Path

import numpy as np

from hybridnest.construct import construct
from hybridnest.env import KIT_VIEWS, ROTATION_BINS, KitSource, LayoutView, rotation_bin
from hybridnest.errors import InputError
from hybridnest.forbidden import best_placement
from hybridnest.instance import Instance
from hybridnest.layout import Layout, copy_boxes, layout_cost
from hybridnest.nfp_cache import NFPCache

from .config import SearchConfig
from .driver import COMPRESS_RANGE, run_worker
from .proposals import RotationProposal, draw_move, heuristic_move, not_worse, pick_copy, place_move
from .separator import compress, draw_slice

SHARD = 64               # samples a stored shard holds: what a stopped `store_samples` redoes at most
SEARCH_TEACHER_MOVES = 4000   # moves of the search per kit whose best layout teaches (one worker; a
                              # move count, not seconds, so the samples are the same on any machine).
                              # Its layouts are 2.5-2.9 pp worse than the 60 s race's own search
                              # (scripts/teacher_quality.py): `hybridnest teach --teacher-moves` asks more
DISPLACED = 32           # samples per best layout: one copy displaced each
DISPLACE_NEAR = 0.25     # share of the ∂F points nearest its best translation a displaced copy goes to
RANKING_CANDIDATES = 8   # relocations drawn at each state of a ranking walk ...
RANKING_WALK = 48        # ... of this many heuristic moves, from each of a kit's two starts
RANKING_TIE = 1e-9       # gains (relative cost) closer than this are equal
RANKING_LOOKAHEAD = 32   # the `lookahead` teacher's heuristic moves after each draw
ANGLE_SMOOTH = 1         # the `angles` teacher's targets: the bins within this many of a best angle
SLICE_CANDIDATES = 8     # the `slices` teacher's candidate slices per layout ...
SLICE_TRIES = 3          # ... each compressed this many times (the driver's ratio draws, common to all)
ELITE_FOLLOW = 600       # the `elites` teacher's moves of the full search from each elite (an episode
                         # ends SearchConfig.episode_patience moves after its last new best)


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
        cache, rotations = NFPCache(inst), RotationProposal(inst, cfg)
        view = LayoutView(inst, rotations.allowed)   # the rotations the search (and the masked policy) may give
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


def _searched_kits(kits: KitSource, rng: np.random.Generator, moves: int, cfg: SearchConfig, more):
    """Kits drawn one after another while `more()`, each with the full search's result after
    `moves` moves (one worker: its best layout and elites) and a fresh NFP cache, rotation
    proposal and view to sample it with."""
    while more():
        inst = kits.draw(rng)
        searched = run_worker(inst, int(rng.integers(2**31)), 0, None, moves, cfg)
        rotations = RotationProposal(inst, cfg)
        yield inst, searched, NFPCache(inst), rotations, LayoutView(inst, rotations.allowed)


def search_samples(kits: KitSource, count: int, seed: int, improving_only: bool = False,
                   moves: int = SEARCH_TEACHER_MOVES) -> list[dict]:
    """`count` samples of the way back to the full search's best layouts (the module's `search`
    teacher). With `improving_only`, only those whose displaced layout costs more than the best
    (the way back is an improvement; a displacement into an equally good pose teaches nothing)."""
    rng = np.random.default_rng([seed, 98])
    cfg = SearchConfig()
    out: list[dict] = []
    for inst, searched, cache, rotations, view in _searched_kits(kits, rng, moves, cfg, lambda: len(out) < count):
        best = searched.layout
        best_cost = layout_cost(inst, best)
        for _ in range(DISPLACED):
            c = int(rng.integers(len(inst.copies)))
            away = rotations.draw(inst.copies[c], float(best.rotation[c]), rng)
            _, pts = view.boundary(cache, best, c, away)
            if not len(pts):
                continue
            near = np.argsort(np.hypot(*(pts - best.translation[c]).T))[:max(1, int(DISPLACE_NEAR * len(pts)))]
            displaced = best.moved(c, away, pts[int(rng.choice(near))])
            if improving_only and layout_cost(inst, displaced) <= best_cost * (1 + 1e-9):
                continue
            k = rotation_bin(away, float(best.rotation[c]))
            out.append(_sample(view, cache, displaced, c, k, best.translation[c], float(rng.random()),
                               inst.total_area / best_cost))
            if len(out) >= count:
                break
    return out


def _lookahead_cost(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout, cost: float,
                    cfg: SearchConfig, seed: int, moves: int) -> float:
    """The least cost `moves` heuristic moves (relocations and ruins in the driver's mix, drawn
    from `seed`) reach from `layout`; the rotation proposal's used angles are left as they were,
    so every candidate of a state is followed under the same conditions."""
    rng = np.random.default_rng(seed)
    used = [list(u) for u in rotations.used]
    least = cost
    for _ in range(moves):
        _, step = heuristic_move(inst, cache, rotations, layout, cost, cfg, rng)
        if step is not None:
            layout, cost = step
            least = min(least, cost)
    rotations.used = used
    return least


def ranking_samples(kits: KitSource, count: int, seed: int, improving_only: bool = False,
                    moves: int = SEARCH_TEACHER_MOVES, lookahead: int = 0) -> list[dict]:
    """`count` states of relocation walks, each with RANKING_CANDIDATES relocations drawn the
    heuristic's way (draw_move) and the gain each one's least-cost placement would make (the
    module's `ranking` teacher; `step`). The walks follow the heuristic's own moves from a
    constructive start and from the full search's best layout after `moves` moves. With
    `lookahead` (the `lookahead` teacher), a candidate's `gain` is the relative cost the next
    `lookahead` heuristic moves reach from where it leads (the current layout where it is not
    taken), else its one-step gain. A state is kept where its candidates differ (not all are
    equally good; without lookahead, some would be taken); with `improving_only`, only where
    some would improve."""
    rng = np.random.default_rng([seed, 97])
    cfg = SearchConfig()
    out: list[dict] = []
    for inst, searched, cache, rotations, view in _searched_kits(kits, rng, moves, cfg, lambda: len(out) < count):
        for layout in (construct(inst, cache, rotations.draw, rng), searched.layout):
            cost = best_cost = layout_cost(inst, layout)
            for _ in range(RANKING_WALK):
                boxes = copy_boxes(inst, layout)
                draws = [draw_move(inst, rotations, layout, cfg, rng, boxes) for _ in range(RANKING_CANDIDATES)]
                placed = [place_move(inst, cache, layout, c, rot, cfg, rng, boxes) for c, rot in draws]
                step = np.array([-np.inf if p is None else (cost - p.cost) / cost for p in placed])
                taken = np.array([p is not None and not_worse(p.cost, cost) for p in placed])
                gain = step
                if lookahead:
                    follow = int(rng.integers(2**31))   # common random numbers for every candidate
                    reached = [_lookahead_cost(inst, cache, rotations, layout.moved(c, rot, p.translation) if t
                                               else layout, p.cost if t else cost, cfg, follow, lookahead)
                               for (c, rot), p, t in zip(draws, placed, taken)]
                    gain = (cost - np.array(reached)) / cost
                best = gain >= gain.max() - RANKING_TIE
                if (lookahead or taken.any()) and not best.all() and (not improving_only or gain.max() > RANKING_TIE):
                    out.append({"obs": view.observe(layout, float(rng.random()), inst.total_area / best_cost),
                                "candidates": np.array([(c, rotation_bin(float(layout.rotation[c]), rot))
                                                        for c, rot in draws]),
                                "gain": gain, "step": step, "best": best})
                    if len(out) >= count:
                        return out
                (c, rot), p = draws[0], placed[0]   # the walk takes the heuristic's own move
                if taken[0]:
                    layout, cost = layout.moved(c, rot, p.translation), p.cost
                    best_cost = min(best_cost, cost)
    return out


def angle_samples(kits: KitSource, count: int, seed: int, improving_only: bool = False,
                  moves: int = SEARCH_TEACHER_MOVES) -> list[dict]:
    """`count` samples of the angles the full search's best layouts give each item (the module's
    `angles` teacher): for each of KIT_VIEWS kit layouts (LayoutView.kit_layouts: the kit as
    the search sees it before it starts, each item along its own axes, RotationProposal.aligned,
    in a random quarter turn) and each copy, all ROTATION_BINS relative bins of the copy as
    candidates, the best being those that turn it to its best layout's angle, or a quarter turn
    from it (the layout turned by quarter turns is as good). The listwise loss then fits the
    rotation head's distribution to the angles that survive, relative to the item's own axes.
    (Shown at random rotations instead, the model had to learn that the answer turns with the
    outline: on 7232 samples its held-out draws hit a best angle at chance, 1.7 %.) A sample
    also keeps the bins of the heuristic's aligned and hull-edge angles (RotationProposal), to
    compare with. `improving_only` has nothing to filter here."""
    rng = np.random.default_rng([seed, 96])
    cfg = SearchConfig()
    out: list[dict] = []
    bins = np.arange(ROTATION_BINS)
    for inst, searched, _, rotations, view in _searched_kits(kits, rng, moves, cfg, lambda: len(out) < count):
        best = searched.layout
        # per item, its copies' best angles and their quarter turns
        best_angles = [[float(best.rotation[d]) + 90.0 * q for d in np.flatnonzero(np.asarray(inst.copies) == k)
                        for q in range(4)] for k in range(len(inst.items))]
        for layout in view.kit_layouts(rng, KIT_VIEWS, rotations.aligned):
            obs = view.observe(layout, 0.0, inst.total_area / layout_cost(inst, layout))
            for c, k in enumerate(inst.copies):
                shown = float(layout.rotation[c])
                turns = rotation_bin(shown, best_angles[k])
                off = np.abs((bins[:, None] - turns[None, :] + ROTATION_BINS // 2) % ROTATION_BINS
                             - ROTATION_BINS // 2).min(axis=1)
                out.append({"obs": obs, "candidates": np.stack([np.full(ROTATION_BINS, c), bins], axis=1),
                            "best": off <= ANGLE_SMOOTH,
                            # the heuristic's own angles, to compare with (scripts/imitation_heads.py)
                            "aligned": rotation_bin(shown, rotations.aligned[k]),
                            "edges": rotation_bin(shown, rotations.edges[k])})
                if len(out) >= count:
                    return out
    return out


def elite_samples(kits: KitSource, count: int, seed: int, improving_only: bool = False,
                  moves: int = SEARCH_TEACHER_MOVES, follow: int = ELITE_FOLLOW) -> list[dict]:
    """`count` choices of an episode's start among the full search's best elites after `moves`
    moves (up to four: WorkerResult.elites), each elite judged by the best occupancy the search
    reaches in `follow` moves from it, every elite of a choice followed by the same random
    numbers (the module's `elites` teacher). A choice is kept where the outcomes differ; with
    `improving_only`, only where the best of them beats every elite's own occupancy."""
    rng = np.random.default_rng([seed, 95])
    cfg = SearchConfig()
    out: list[dict] = []
    for inst, searched, _, _, view in _searched_kits(kits, rng, moves, cfg, lambda: len(out) < count):
        elites = searched.elites
        if len(elites) < 2:
            continue
        common = int(rng.integers(2**31))   # common random numbers for every elite
        reached = np.array([run_worker(inst, common, 0, None, follow, cfg, warm=lay).occupancy
                            for _, lay in elites])
        best = reached >= reached.max() - RANKING_TIE
        if best.all() or improving_only and reached.max() <= max(occ for occ, _ in elites) + RANKING_TIE:
            continue
        # observed as the critic sees them when it picks (PolicyProposer.best_start): step 0,
        # each its own occupancy as the best so far
        out.append({"options": [view.observe(lay, 0.0, occ) for occ, lay in elites], "best": best,
                    "reached": reached, "occupancy": np.array([occ for occ, _ in elites])})
    return out


def slice_samples(kits: KitSource, count: int, seed: int, improving_only: bool = False,
                  moves: int = SEARCH_TEACHER_MOVES, candidates: int = SLICE_CANDIDATES,
                  tries: int = SLICE_TRIES) -> list[dict]:
    """`count` layouts of the full search's best elites after `moves` moves (its best layout
    where no episode ended yet), each with `candidates` compression slices drawn as the driver
    draws them and the share of `tries` compressions at each that separated into a smaller
    layout (the `slices` teacher); every slice of a layout is tried with the same ratios and
    random numbers. A layout is kept where the shares differ (`improving_only` does not apply:
    every kept layout has a slice that pays)."""
    rng = np.random.default_rng([seed, 96])
    cfg = SearchConfig()
    out: list[dict] = []
    for inst, searched, cache, rotations, view in _searched_kits(kits, rng, moves, cfg, lambda: len(out) < count):
        for occ, layout in searched.elites or [(searched.occupancy, searched.layout)]:   # none: no episode ended
            cuts = [draw_slice(inst, layout, rng) for _ in range(candidates)]
            if cuts[0] is None or len(out) >= count:
                break
            cost = layout_cost(inst, layout)
            common = [(cfg.compress_ratio * COMPRESS_RANGE ** -rng.random(), int(rng.integers(2**31)))
                      for _ in range(tries)]
            separated = np.array([np.mean([compress(inst, cache, rotations, layout, cost, ratio,
                                                    np.random.default_rng(r), lambda: False, slice_at=cut)[0]
                                           is not None for ratio, r in common]) for cut in cuts])
            if separated.min() < separated.max():
                # observed as the head sees it when a compression asks (PolicyProposer.best_slice)
                out.append({"obs": view.observe(layout, 0.0, occ), "slices": view.slice_features(layout, cuts),
                            "cuts": cuts, "separated": separated})
    return out


TEACHERS = {"heuristic": heuristic_samples, "search": search_samples,   # Args.imitation_teacher
            "ranking": ranking_samples, "lookahead": partial(ranking_samples, lookahead=RANKING_LOOKAHEAD),
            "angles": angle_samples, "elites": elite_samples,
            "slices": slice_samples}
SEARCHING_TEACHERS = tuple(name for name, draw in TEACHERS.items()   # those whose search length is `moves`
                           if "moves" in inspect.signature(draw).parameters)


def _shard_path(folder: Path, s: int) -> Path:
    return folder / f"shard_{s:05d}.pkl"


def _store_shard(kits: KitSource, teacher: str, seed: int, s: int, improving_only: bool, folder: Path,
                 options: dict) -> None:
    """Shard s: SHARD samples of the teacher drawn with the seed (seed, s) and the keyword
    `options` (store_samples' `searched`)."""
    samples = TEACHERS[teacher](kits, SHARD, int(np.random.SeedSequence([seed, s]).generate_state(1)[0]),
                                improving_only=improving_only, **options)
    path = _shard_path(folder, s)
    part = path.with_suffix(".part")
    part.write_bytes(pickle.dumps(samples, protocol=pickle.HIGHEST_PROTOCOL))
    os.replace(part, path)   # a shard is there whole or not at all


def store_samples(kits: KitSource, teacher: str, count: int, seed: int, folder: Path,
                  improving_only: bool = False, jobs: int = 1, about: dict | None = None, log=print,
                  moves: int | None = None) -> int:
    """Store `count` samples of `teacher` (TEACHERS) in `folder` as ceil(count / SHARD) shards,
    shard s drawn with seed (seed, s): a stopped call resumes at the shards it lacks and any split
    into calls or `jobs` stores the same samples. `about` (the kits' description) goes with the
    teacher and seed into the folder's teach.json; a folder made with other settings is refused.
    `moves` (SEARCHING_TEACHERS only) sets how long the full search runs per kit, instead of
    SEARCH_TEACHER_MOVES. Returns the number of shards written by this call."""
    from joblib import Parallel, delayed

    if moves is not None and (teacher not in SEARCHING_TEACHERS or moves < 1):
        raise InputError(f"--teacher-moves: only the {', '.join(SEARCHING_TEACHERS)} teachers search, for >= 1 moves")
    folder.mkdir(parents=True, exist_ok=True)
    searched = {} if moves is None else {"moves": moves}   # a folder of the default reads as before
    settings = {"teacher": teacher, "seed": seed, "improving_only": improving_only, "shard": SHARD,
                "kits": about or {}, **searched}
    record = folder / "teach.json"
    if record.exists() and json.loads(record.read_text()) != settings:
        raise InputError(f"{folder}: its samples were drawn with other settings ({record})")
    record.write_text(json.dumps(settings, indent=1) + "\n")
    shards = -(-count // SHARD)
    todo = [s for s in range(shards) if not _shard_path(folder, s).exists()]
    log(f"{folder}: {len(todo)} of {shards} shards of {SHARD} samples to draw")
    Parallel(n_jobs=jobs)(delayed(_store_shard)(kits, teacher, seed, s, improving_only, folder, searched)
                          for s in todo)
    return len(todo)
