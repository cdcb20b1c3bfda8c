"""The learning-to-improve environment (seed §CORL, DESIGN §5): batched episodes on kits.

State: a layout. Observation: every copy's placed outline resampled to CONTOUR_POINTS points
in layout-normalized coordinates (centre of the bounding box at 0, half its longer side = 1),
the normalized step and the best occupancy so far. An action comes in two stages:
  1. a copy i and a relative rotation bin k (Δθ = k·360/K − 180°, snapped to the item's allowed
     rotations); only then is ∂F(i, θ) computed;
  2. a point of ∂F: the boundary is resampled to whole patches of PATCH points (each ring gets
     patches in proportion to its length, holes flagged), at most NFP_TOKENS patches; the action
     is (patch j, point s) and the copy's reference point moves there, so every choice is a
     touching, collision-free placement by construction (and re-checked by the verifier).
Reward: the DACT max-reward r_t = max(0, O(s_{t+1}) − O_peak) — only new peaks pay; its sum over
an episode is the peak occupancy minus the start's. Episodes start from random constructive
layouts and last `episode_steps` steps.

`VecEnv` steps many environments, in worker processes when asked, so geometry runs on all
cores while the learner batches the model.
"""

from __future__ import annotations

import multiprocessing as mp
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from .construct import construct
from .forbidden import forbidden_boundary
from .geometry import nearest_angle, resample_ring, rotate, signed_area
from .instance import Instance
from .layout import Layout, bounding_box, copy_boxes, occupancy
from .nfp_cache import NFPCache
from .verify import placement_problem

CONTOUR_POINTS = 120      # per copy: 12 patch tokens of PATCH points (the model cost grows with it)
PATCH = 10                # the seed's patch size (= stage-2 subregions per NFP patch)
NFP_TOKENS = 32           # at most this many ∂F patches in stage 2
ROTATION_BINS = 720       # the seed's relative rotation bins
SLICE_FEATURES = 4        # per copy and compression slice (LayoutView.slice_features)
KIT_VIEWS = 8             # kit layouts the angle prior reads and its teacher labels (LayoutView.kit_layouts)
CACHED_KITS = 8           # NFP caches an environment keeps (kits are named by their polygons)


@dataclass
class Observation:
    contours: np.ndarray      # (N, CONTOUR_POINTS, 2) float32, layout-normalized
    scalars: np.ndarray       # (2,) float32: step / episode_steps, best occupancy so far
    occupancy: float


@dataclass
class Boundary:
    """∂F of the chosen copy and rotation, as stage-2 tokens."""
    points: np.ndarray        # (NFP_TOKENS * PATCH, 2) float32, normalized: where the copy's
                              # vertex mean would go (the policy sees shapes, not reference points)
    hole: np.ndarray          # (NFP_TOKENS,) bool: the patch lies on a hole of F (a free pocket)
    position: np.ndarray      # (NFP_TOKENS,) patch index along its ring
    length: np.ndarray        # (NFP_TOKENS,) patches of its ring
    valid: np.ndarray         # (NFP_TOKENS,) bool: a real patch (the rest is padding)


def relative_rotation(k: int, bins: int = ROTATION_BINS) -> float:
    return k * 360.0 / bins - 180.0


def rotation_bin(current: float, target):
    """The relative rotation bin that turns `current` into `target` (the inverse of
    `relative_rotation`); for an array of targets, one bin each."""
    delta = (np.asarray(target, dtype=np.float64) - current + 180.0) % 360.0 - 180.0
    bins = np.round((delta + 180.0) * ROTATION_BINS / 360.0).astype(np.int64) % ROTATION_BINS
    return int(bins) if bins.ndim == 0 else bins


def boundary_patches(rings: list[np.ndarray], tokens: int = NFP_TOKENS,
                     patch: int = PATCH) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Resample rings into whole patches: (points (m*patch, 2), hole, position, length) for the
    m <= tokens patches, longest rings first, each ring at least one patch."""
    lengths = np.array([np.hypot(*np.diff(np.vstack([r, r[:1]]), axis=0).T).sum() for r in rings])
    order = np.argsort(-lengths)[:tokens]
    share = lengths[order] / lengths[order].sum() * tokens
    count = np.maximum(1, np.floor(share)).astype(int)
    for k in np.argsort(-(share - np.floor(share))):   # hand out what flooring left over
        if count.sum() >= tokens:
            break
        count[k] += 1
    while count.sum() > tokens:                         # the minimum of one patch overshot
        count[int(np.argmax(count))] -= 1
    pts, hole, pos, length = [], [], [], []
    for r, c in zip(order, count):
        pts.append(resample_ring(rings[r], int(c) * patch))
        hole += [signed_area(rings[r]) < 0] * int(c)
        pos += list(range(int(c)))
        length += [int(c)] * int(c)
    return np.vstack(pts), np.array(hole), np.array(pos), np.array(length)


class LayoutView:
    """What the policy sees of layouts of one instance (shared by the environment and the
    policy-guided search): observations, rotation targets and ∂F tokens."""

    def __init__(self, inst: Instance, allowed: list[np.ndarray] | None = None):
        """`allowed[item]`: the rotations a move may give it (default: the instance's)."""
        self.inst = inst
        self.allowed = allowed or [inst.allowed_rotations(k) for k in range(len(inst.items))]
        # resampling commutes with rigid motions: resample each outline once
        self.contours = [resample_ring(it.outline, CONTOUR_POINTS) for it in inst.items]

    def frame(self, layout: Layout) -> tuple[np.ndarray, float]:
        x0, y0, x1, y1 = bounding_box(self.inst, layout)
        return np.array([(x0 + x1) / 2, (y0 + y1) / 2]), max(x1 - x0, y1 - y0) / 2

    def observe(self, layout: Layout, progress: float, best: float) -> Observation:
        centre, half = self.frame(layout)
        contours = np.stack([rotate(self.contours[k], float(layout.rotation[c])) + layout.translation[c]
                             for c, k in enumerate(self.inst.copies)])
        scalars = np.array([progress, best], np.float32)
        return Observation(((contours - centre) / half).astype(np.float32), scalars, occupancy(self.inst, layout))

    def slice_features(self, layout: Layout, slices: list[tuple[int, float]]) -> np.ndarray:
        """(len(slices), N, SLICE_FEATURES) float32: how each copy lies to each compression slice
        (axis, position as a share of the box's extent; hybridnest/search/separator.py's
        `compress`): its box's near and far edge along the axis from the cut, in the
        observation's units, whether its centre lies beyond the cut (it shifts in) and the axis."""
        boxes = copy_boxes(self.inst, layout)
        box = bounding_box(self.inst, layout)
        _, half = self.frame(layout)
        out = np.empty((len(slices), len(boxes), SLICE_FEATURES), np.float32)
        for s, (axis, at) in enumerate(slices):
            cut = box[axis] + at * (box[2 + axis] - box[axis])
            lo, hi = boxes[:, axis] - cut, boxes[:, 2 + axis] - cut
            out[s, :, 0], out[s, :, 1] = lo / half, hi / half
            out[s, :, 2] = np.where(lo + hi > 0, 1.0, -1.0)
            out[s, :, 3] = 1.0 if axis == 0 else -1.0
        return out

    def kit_layouts(self, rng: np.random.Generator, count: int, angles: list | None = None) -> list[Layout]:
        """`count` layouts that show the kit before any search: its copies in shelves of their
        boxes (lattice.shelf_layout), each item at a random one of `angles[item]` (default: its
        allowed rotations). The angle prior reads them (search/policy_proposals.py) and the
        `angles` teacher labels them."""
        from .lattice import shelf_layout

        out = []
        for _ in range(count):
            layout = shelf_layout(self.inst, [float(a[int(rng.integers(len(a)))]) for a in angles or self.allowed])
            if layout is not None:
                out.append(layout)
        return out

    def legal_bins(self, layout: Layout, c: int) -> np.ndarray:
        """The relative rotation bins that turn copy c onto one of its allowed rotations."""
        return np.unique(rotation_bin(float(layout.rotation[c]), self.allowed[self.inst.copies[c]]))

    def target_rotation(self, layout: Layout, c: int, k: int) -> float:
        """The allowed rotation nearest to the copy's rotation turned by bin k."""
        allowed = self.allowed[self.inst.copies[c]]
        target = (float(layout.rotation[c]) + relative_rotation(k)) % 360.0
        return float(allowed[nearest_angle(allowed, target)])

    def boundary(self, cache: NFPCache, layout: Layout, c: int, rot: float) -> tuple[Boundary, np.ndarray]:
        """∂F(c, rot) as stage-2 tokens, and its resampled points (translations of copy c)."""
        rings = forbidden_boundary(self.inst, cache, layout, c, rot)
        pts, hole, pos, length = boundary_patches(rings)
        outline = rotate(self.inst.items[self.inst.copies[c]].outline, rot)
        centre, half = self.frame(layout)
        shown = (pts + outline.mean(0) - centre) / half
        m = len(hole)
        out = Boundary(np.zeros((NFP_TOKENS * PATCH, 2), np.float32), np.zeros(NFP_TOKENS, bool),
                       np.zeros(NFP_TOKENS, np.int64), np.ones(NFP_TOKENS, np.int64), np.zeros(NFP_TOKENS, bool))
        out.points[:m * PATCH], out.hole[:m], out.position[:m], out.length[:m] = shown, hole, pos, length
        out.valid[:m] = True
        return out, pts


class NestingEnv:
    def __init__(self, episode_steps: int = 80):
        self.episode_steps = episode_steps
        self.inst: Instance | None = None
        self.caches: dict[str, tuple[NFPCache, LayoutView]] = {}   # by kit name, the last CACHED_KITS

    # -- episode -------------------------------------------------------------------------
    def reset(self, inst: Instance, seed) -> Observation:
        self.inst = inst
        self.cache, self.view = self.caches.pop(inst.name, None) or (NFPCache(inst), LayoutView(inst))
        self.caches[inst.name] = (self.cache, self.view)
        while len(self.caches) > CACHED_KITS:
            self.caches.pop(next(iter(self.caches)))
        allowed = self.view.allowed

        def draw(k, _current, rng):
            return float(allowed[k][int(rng.integers(len(allowed[k])))])

        self.layout = construct(inst, self.cache, draw, np.random.default_rng(seed))
        self.t = 0
        self.occupancy = occupancy(inst, self.layout)
        self.best = self.occupancy
        self._pending: tuple | None = None
        return self.observe()

    def observe(self) -> Observation:
        return self.view.observe(self.layout, self.t / self.episode_steps, self.best)

    # -- the two stages ------------------------------------------------------------------
    def boundary(self, c: int, k: int) -> Boundary:
        """Stage 1 chose copy c and rotation bin k: compute ∂F(c, θ) and its patch tokens."""
        rot = self.view.target_rotation(self.layout, c, k)
        out, pts = self.view.boundary(self.cache, self.layout, c, rot)
        self._pending = (c, rot, pts)
        return out

    def place(self, choice: int) -> tuple[float, bool]:
        """Stage 2 chose point `choice` (patch * PATCH + subregion) of the last boundary. Returns
        (reward, done). A point the verifier rejects (Clipper rounding) leaves the layout as it
        was."""
        c, rot, pts = self._pending
        self._pending = None
        point = pts[min(int(choice), len(pts) - 1)]
        if placement_problem(self.inst, self.layout, c, rot, point, None) is None:
            self.layout = self.layout.moved(c, rot, point)
            self.occupancy = occupancy(self.inst, self.layout)
        reward = max(0.0, self.occupancy - self.best)
        self.best = max(self.best, self.occupancy)
        self.t += 1
        return reward, self.t >= self.episode_steps


# -- many environments ---------------------------------------------------------------------
def _dispatch(envs: Sequence[NestingEnv], cmd: str, args: Sequence) -> list:
    """One VecEnv command on a group of environments (in-process or in a worker)."""
    if cmd == "reset":
        return [e.reset(inst, seed) for e, (inst, seed) in zip(envs, args)]
    if cmd == "boundary":
        return [e.boundary(c, k) for e, (c, k) in zip(envs, args)]
    return [(*e.place(j), e.observe()) for e, j in zip(envs, args)]


def _serve(conn, episode_steps: int, count: int) -> None:
    envs = [NestingEnv(episode_steps) for _ in range(count)]
    while True:
        cmd, args = conn.recv()
        if cmd == "close":
            conn.close()
            return
        conn.send(_dispatch(envs, cmd, args))


class VecEnv:
    """num_envs environments stepped together; with workers > 1 they live in that many worker
    processes (spawned, so the learner's torch threads are not forked)."""

    def __init__(self, num_envs: int, workers: int = 1, episode_steps: int = 80):
        self.num_envs, self.episode_steps = num_envs, episode_steps
        self.workers = max(1, min(workers, num_envs))
        self.slices = np.array_split(np.arange(num_envs), self.workers)
        if self.workers == 1:
            self.envs = [NestingEnv(episode_steps) for _ in range(num_envs)]
            self.conns = []
        else:
            ctx = mp.get_context("spawn")
            self.conns, self.procs = [], []
            for s in self.slices:
                here, there = ctx.Pipe()
                p = ctx.Process(target=_serve, args=(there, episode_steps, len(s)), daemon=True)
                p.start()
                self.conns.append(here)
                self.procs.append(p)

    def _call(self, cmd: str, args: Sequence) -> list:
        if not self.conns:
            return _dispatch(self.envs, cmd, args)
        for conn, s in zip(self.conns, self.slices):
            conn.send((cmd, [args[i] for i in s]))
        out: list = []
        for conn in self.conns:
            out += conn.recv()
        return out

    def reset(self, kits: Sequence[Instance], seeds: Sequence) -> list[Observation]:
        return self._call("reset", list(zip(kits, seeds)))

    def boundary(self, actions: Sequence[tuple[int, int]]) -> list[Boundary]:
        return self._call("boundary", list(actions))

    def place(self, choices: Sequence[int]) -> list[tuple[float, bool, Observation]]:
        return self._call("place", list(choices))

    def close(self) -> None:
        for conn in self.conns:
            conn.send(("close", None))
        for p in getattr(self, "procs", []):
            p.join(timeout=5)
        self.conns = []


class KitSource:
    """Where training kits come from: the dataset's polygons (a split, n items, free rotation)
    or a fixed list of instances."""

    def __init__(self, instances: Sequence[Instance] | None = None, dataset=None, split: str = "train",
                 n_items: int = 4):
        if not instances and dataset is None:
            raise ValueError("KitSource needs instances or a dataset")
        if any(len(k.copies) < 2 for k in instances or []):
            raise ValueError("training kits need at least 2 copies (a lone copy has no ∂F)")
        self.instances, self.dataset, self.split, self.n_items = list(instances or []), dataset, split, n_items

    def draw(self, rng: np.random.Generator) -> Instance:
        if self.instances:
            return self.instances[int(rng.integers(len(self.instances)))]
        kit = self.dataset.sample_kit(rng, self.split, self.n_items)
        return replace(kit, name="kit-" + "-".join(it.id for it in kit.items))
