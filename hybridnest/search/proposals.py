"""Geometric proposals: constructive starts, relocate and ruin-and-recreate moves on ∂F
(DESIGN §6).

A relocate move is one learning-to-improve action (seed §CORL): pick a copy, pick a rotation,
put the copy at the point of ∂F(i, θ) of least panel cost (the bounding-box area when the
panel is unconstrained). A ruin-and-recreate move
lifts a few neighbouring copies and puts them back one by one the same way; it escapes the
plateaus where no single copy can move without enlarging the box.
"""

from __future__ import annotations

import numpy as np

from hybridnest.construct import insert_copies
from hybridnest.forbidden import Placement, best_placement
from hybridnest.geometry import axis_share, hull_edge_angles, min_area_rect_angle, nearest_angle
from hybridnest.instance import Instance
from hybridnest.layout import Layout, copy_boxes, rotated_box
from hybridnest.nfp_cache import NFPCache

from .config import SearchConfig


class RotationProposal:
    """Draws rotations for an item, preferring angles whose NFPs are already cached: a cold angle
    costs one NFP per other item, a warm one nothing. While `explore` is off (the driver turns it
    off when NFPs have taken more than their share of the time), only angles already used are
    drawn. With a learned prior's reading (`prior`, search/policy_proposals.py), the uniform
    branches take the best-scored of `prior_rotations` draws."""

    def __init__(self, inst: Instance, cfg: SearchConfig):
        self.inst, self.cfg = inst, cfg
        self.explore = True
        self.prior = None   # a PriorReading, set by the driver for the episode it moves (a start: the last one's)
        # the learned angle prior, read once per solve (PolicyProposer.angle_weights): per item,
        # a probability per allowed angle
        self.angle_weights: list[np.ndarray] | None = None
        self.prior_weight_of: list[dict[float, float]] = [{} for _ in inst.items]   # its weight per angle, looked up
        self.allowed = [inst.allowed_rotations(k) for k in range(len(inst.items))]
        self.used: list[list[float]] = [[] for _ in inst.items]
        # per item, per cached angle: (wins, tries) in the pose searches' spreads (pose_spread "bandit")
        self.spread_record: list[dict[float, tuple[int, int]]] = [{} for _ in inst.items]
        self.aligned = [self._aligned(k) for k in range(len(inst.items))]
        for k, it in enumerate(inst.items):   # boards turn by quarter turns on their own axes
            if it.rotations is None and axis_share(it.outline) >= cfg.quarter_turns:
                self.allowed[k] = np.array(self.aligned[k])
        self.edges = [self._on_grid(k, hull_edge_angles(it.outline, cfg.edge_count)) for k, it in enumerate(inst.items)]

    def _aligned(self, k: int) -> list[float]:
        """The allowed angles nearest to the item's own axes (its minimum-area rectangle turned
        by quarter turns): boards pack well along them."""
        base = min_area_rect_angle(self.inst.items[k].outline)
        return self._on_grid(k, [base + 90.0 * q for q in range(4)])

    def _on_grid(self, k: int, angles: list[float]) -> list[float]:
        """The allowed angles of item k nearest to `angles`, each once, in order."""
        allowed = self.allowed[k]
        out = []
        for target in angles:
            a = float(allowed[nearest_angle(allowed, target)])
            if a not in out:
                out.append(a)
        return out

    def draw(self, k: int, current: float | None, rng: np.random.Generator) -> float:
        """A rotation for item k whose copy is at `current` (None: a copy not yet placed)."""
        a, fresh = self.candidate(k, current, rng)
        if fresh:
            self.remember(k, a)
        return a

    def candidate(self, k: int, current: float | None, rng: np.random.Generator) -> tuple[float, bool]:
        """The mix's draw and whether it may be new to the item's used angles (`draw` remembers
        it; a caller choosing among candidates remembers only the one it takes)."""
        allowed, cfg = self.allowed[k], self.cfg
        u = rng.random()
        if current is not None and u < cfg.keep_rotation:
            return current, False
        u -= cfg.keep_rotation
        if not self.explore and self.used[k]:
            return self._uniform(k, self.used[k], rng), False
        if current is not None and u < cfg.nudge_rotation and len(allowed) > 1:
            i = nearest_angle(allowed, current)
            step = int(rng.integers(1, cfg.nudge_bins + 1)) * (1 if rng.random() < 0.5 else -1)
            return float(allowed[(i + step) % len(allowed)]), True
        u -= cfg.nudge_rotation
        if u < cfg.aligned_rotation:
            return self._uniform(k, self.aligned[k], rng), True
        u -= cfg.aligned_rotation
        if u < cfg.edge_rotation:
            return self._uniform(k, self.edges[k], rng), True
        u -= cfg.edge_rotation
        if self.angle_weights is not None and u < cfg.prior_angles:
            return float(allowed[int(rng.choice(len(allowed), p=self.angle_weights[k]))]), True
        u -= cfg.prior_angles
        if self.used[k] and u < cfg.cached_rotation:
            return self._uniform(k, self.used[k], rng), False
        return self._uniform(k, allowed, rng), True

    def _uniform(self, k: int, options, rng: np.random.Generator) -> float:
        """A uniform draw from `options` (the mix's uniform branches); with a prior, the
        best-scored of `prior_rotations` such draws: where the heuristic has no preference,
        argmax of the prior is argmax of its lift over the heuristic (keep and nudge, where the
        prior's peak at the current rotation would only repeat the mix, stay as they are)."""
        n = 1 if self.prior is None else self.cfg.prior_rotations
        picks = [float(options[int(rng.integers(len(options)))]) for _ in range(n)]
        return picks[0] if n == 1 else self.prior.best_rotation(k, picks, rng)

    def pick_cached(self, k: int, angles: list[float], want: int, rng: np.random.Generator) -> list[float]:
        """`want` distinct ones of `angles` (item k's cached angles) for a pose search to spread its
        samples over, as `pose_spread` draws them: uniformly; by the angle prior's weights; or by
        Thompson sampling on each angle's record (`record_spread`), Beta(1 + wins, 1 + losses)."""
        if self.cfg.pose_spread == "bandit":
            record = self.spread_record[k]
            wins, tries = np.array([record.get(a, (0, 0)) for a in angles], float).T
            score = rng.beta(1 + wins, 1 + tries - wins)
            return [angles[i] for i in np.argsort(-score)[:want]]
        p = self._prior_weights(k, angles) if self.cfg.pose_spread == "prior" else None
        return [angles[i] for i in rng.choice(len(angles), want, replace=False, p=p)]

    def _prior_weights(self, k: int, angles: list[float]) -> np.ndarray | None:
        """The angle prior's probabilities of `angles` (some of item k's), renormalized over them;
        None without a prior read."""
        if self.angle_weights is None:
            return None
        w = np.array([self.prior_weight(k, a) for a in angles])
        w += 1e-9 * w.max()   # each keeps a chance: a draw of several distinct ones needs as many above 0
        return w / w.sum()

    def prior_weight(self, k: int, a: float) -> float:
        """The angle prior's weight of item k's allowed angle nearest to `a` (looked up once per angle)."""
        weight_of = self.prior_weight_of[k]
        if a not in weight_of:
            weight_of[a] = float(self.angle_weights[k][nearest_angle(self.allowed[k], a)])
        return weight_of[a]

    def record_spread(self, k: int, offered: list[float], taken: float | None) -> None:
        """A pose search of item k offered the cached angles `offered` and took `taken` (the
        bandit's record: a try for each offered, a win for the one taken)."""
        if self.cfg.pose_spread != "bandit":
            return
        record = self.spread_record[k]
        for a in offered:
            wins, tries = record.get(a, (0, 0))
            record[a] = (wins + (a == taken), tries + 1)

    def remember(self, k: int, a: float) -> None:
        """Count `a` among item k's used angles (those whose NFPs the search has computed)."""
        if a not in self.used[k]:
            self.used[k].append(a)


def edge_copies(inst: Instance, boxes: np.ndarray, sides=range(4)) -> np.ndarray:
    """The copies whose boxes touch the given sides of the layout's box (0 left, 1 bottom,
    2 right, 3 top)."""
    tol = 1e-9 * inst.length_scale
    touch = np.zeros(len(boxes), bool)
    for side in sides:
        edge = boxes[:, side].min() if side < 2 else boxes[:, side].max()
        touch |= np.abs(boxes[:, side] - edge) <= tol
    return np.flatnonzero(touch)


def pick_copy(inst: Instance, layout: Layout, cfg: SearchConfig, rng: np.random.Generator,
              boxes: np.ndarray | None = None, prior=None) -> int:
    """A random copy, biased to those defining the bounding box: moving them can shrink it.
    `boxes`: the layout's copy boxes, when the caller has them. With a learned prior's reading
    (`prior`), the best-scored of `prior_copies` such picks."""
    n = len(inst.copies)
    edge = None
    picks = []
    for _ in range(cfg.prior_copies if prior is not None else 1):
        if rng.random() < cfg.boundary_pick:
            if edge is None:
                edge = edge_copies(inst, copy_boxes(inst, layout) if boxes is None else boxes)
            picks.append(int(edge[rng.integers(len(edge))]))
        else:
            picks.append(int(rng.integers(n)))
    return picks[0] if len(picks) == 1 else prior.best_copy(picks, rng)


def move_window(inst: Instance, boxes: np.ndarray, c: int, rot: float, cfg: SearchConfig,
                rng: np.random.Generator, around: np.ndarray | None = None) -> np.ndarray | None:
    """Where a move on a kit of more than `window_above` copies may put copy c at rotation `rot`:
    the translations that keep its box centre within `window_size` typical copy extents of the
    centre of `around`'s boxes (default: itself half the time, a random copy the rest), so the
    move reads the NFPs of its neighbourhood only (forbidden.forbidden_boundary). None on
    smaller kits: the whole boundary, exact."""
    if len(boxes) <= cfg.window_above:
        return None
    if around is None:
        around = [c if rng.random() < 0.5 else int(rng.integers(len(boxes)))]
    lo, hi = boxes[around, :2].min(axis=0), boxes[around, 2:].max(axis=0)
    own = rotated_box(inst, inst.copies[c], rot)
    size = boxes[:, 2:] - boxes[:, :2]
    half = cfg.window_size * max(float(np.median(size.max(axis=1))), float((own[2:] - own[:2]).max()))
    mid = (own[:2] + own[2:]) / 2
    return np.concatenate([lo - half - mid, hi + half - mid])


def not_worse(new_cost: float, cost: float) -> bool:
    """The acceptance of every improving move: equal costs count (plateaus are walked)."""
    return new_cost <= cost * (1 + 1e-12)


def draw_move(inst: Instance, rotations: RotationProposal, layout: Layout, cfg: SearchConfig,
              rng: np.random.Generator, boxes: np.ndarray, prior=None) -> tuple[int, float]:
    """A relocation's copy and rotation as the heuristic draws them (pick_copy, then the
    rotation mix from the copy's own). With a learned prior's reading (`prior`), the one of
    `prior_moves` such draws it chooses, copy and rotation judged together
    (PriorReading.best_move); only the one taken is remembered as a used angle."""
    draws = []
    for _ in range(cfg.prior_moves if prior is not None else 1):
        c = pick_copy(inst, layout, cfg, rng, boxes, prior)
        draws.append((c, *rotations.candidate(inst.copies[c], float(layout.rotation[c]), rng)))
    c, rot, fresh = draws[0] if len(draws) == 1 else draws[prior.best_move([d[:2] for d in draws], rng)]
    if fresh:
        rotations.remember(inst.copies[c], rot)
    return c, rot


def place_move(inst: Instance, cache: NFPCache, layout: Layout, c: int, rot: float, cfg: SearchConfig,
               rng: np.random.Generator, boxes: np.ndarray) -> Placement | None:
    """Where a relocation puts copy c at rotation `rot`: the least-cost point of ∂F within its
    move window (move_window; the whole boundary on small kits)."""
    return best_placement(inst, cache, layout, c, rot, rng, window=move_window(inst, boxes, c, rot, cfg, rng),
                          boxes=boxes)


def relocate(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
             cost: float, cfg: SearchConfig, rng: np.random.Generator, prior=None) -> tuple[Layout, float] | None:
    """One move; returns the new layout and its panel cost when it is not worse, else None.
    `prior`: a learned prior's reading ranking the moves it may draw (draw_move)."""
    boxes = copy_boxes(inst, layout)
    c, rot = draw_move(inst, rotations, layout, cfg, rng, boxes, prior)
    p = place_move(inst, cache, layout, c, rot, cfg, rng, boxes)
    if p is None or not not_worse(p.cost, cost):
        return None
    return layout.moved(c, rot, p.translation), p.cost


def ruin_and_recreate(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
                      cost: float, cfg: SearchConfig, rng: np.random.Generator,
                      prior=None) -> tuple[Layout, float] | None:
    """Lift some copies and reinsert them in random order with fresh rotation proposals; the new
    layout and panel cost when not worse, else None. Which copies: with probability
    `side_ruin` all those touching one side of the bounding box (clearing a side is how a box
    with many copies shrinks: moving one of them alone never does), otherwise a copy (biased to
    the box's edge) and its nearest neighbours."""
    n = len(inst.copies)
    if n < 3:
        return None
    b = copy_boxes(inst, layout)
    lifted = None
    if rng.random() < cfg.side_ruin:
        lifted = edge_copies(inst, b, [int(rng.integers(4))])
        lifted = lifted if len(lifted) < n else None
    if lifted is None:
        first = pick_copy(inst, layout, cfg, rng, b, prior)
        centre = (b[:, :2] + b[:, 2:]) / 2
        near = np.argsort(np.hypot(*(centre - centre[first]).T))
        lifted = near[:int(rng.integers(2, min(cfg.ruin_max, n - 1) + 1))]
    out = layout.copy()
    present = np.ones(n, bool)
    present[lifted] = False
    new_cost = insert_copies(inst, cache, rotations.draw, out, rng.permutation(lifted), present, rng, 1, True,
                             window=lambda c, rot: move_window(inst, b, c, rot, cfg, rng, lifted))
    if new_cost is None or not not_worse(new_cost, cost):
        return None
    return out, new_cost


def heuristic_move(inst: Instance, cache: NFPCache, rotations: RotationProposal, layout: Layout,
                   cost: float, cfg: SearchConfig, rng: np.random.Generator,
                   prior=None) -> tuple[str, tuple[Layout, float] | None]:
    """One move of the heuristic's mix: a ruin-and-recreate with probability `ruin_rate` (the
    least cost of `ruin_draws` of them from the layout), else a relocation; the move's name and
    its result (None when it would be worse)."""
    if rng.random() >= cfg.ruin_rate:
        return "relocate", relocate(inst, cache, rotations, layout, cost, cfg, rng, prior)
    made = [m for _ in range(cfg.ruin_draws)
            if (m := ruin_and_recreate(inst, cache, rotations, layout, cost, cfg, rng, prior)) is not None]
    return "ruin_and_recreate", min(made, key=lambda m: m[1], default=None)
