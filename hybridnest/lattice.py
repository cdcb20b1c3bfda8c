"""Lattice starts: each item's copies on a lattice, the lattices' blocks in shelves (issue 21).

Many copies of a few boards are what panel orders are; a person lays them in rows and columns,
hex-staggers round boards and pairs U boards back to back. A `Cell` is one copy (or a pair, the
second turned by 180 degrees) with two lattice steps: `a` along x, `b` to the next row. From
the cell's no-fit polygon with itself, F (the translations at which two cells overlap), `a` is
the first point of the +x ray outside F and `b`, for offsets bx in [0, |a|), the lowest point
above the row outside F + m·a for every m: for discs that is the hex lattice, for rectangles
rows and columns. Cells of plain boxes (`box_cell`, no NFP at all) give the shelf layout of
boxes the search hands out when its budget ends before anything else.

A cell's pockets (the room its lattice leaves inside the cell's box: a U pair's slot, the
corners between stars) can hold copies of smaller items (`filled_cells`): the lattice then
carries them, and their own blocks shrink.

`lattice_layout` lays each item's copies in rows of its cell up to a width and packs the items'
blocks in shelves (tallest first), trying shelf widths for the least panel cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np
import shapely
from manifold3d import CrossSection, OpType

from .constants import COLLISION_MARGIN
from .geometry import Ring, angle_gaps, region, region_rings, signed_area
from .instance import Instance
from .layout import Layout, rotated_box
from .panel import panel_cost
from .nfp_cache import NFPCache

SHELF_WIDTHS = 24     # shelf widths tried besides the blocks' own, geometric from one column to one row
SHELF_TRIALS = 6000   # (item, shelf width) pairs tried at most: on a kit of many items an even share of
                      # the blocks' own widths (150 items' 250 widths took 1 s; benchmark kits: <= 1,200)
ROW_OFFSETS = 48      # offsets bx in [0, |a|) tried for the next row (even: the hex offset is one)
PAIR_OFFSETS = 8      # poses of a pair's turned copy tried: its NFP's vertices of least pair box
LATTICE_SLACK = 1e-7  # relative push off the NFP boundary a lattice step gets (float round-off)
FILLERS = 2           # copies of smaller items one cell's pockets take at most
POCKET_DEPTH = 1e-6   # x the kit's length scale: the least clearance of a filler's pose (float round-off)


@dataclass(frozen=True)
class Cell:
    """One or two copies of `item` (`rotations`, `offsets` within the cell) and the lattice
    steps a = (pitch, 0), b = (shift, rise); `box`: the members' outlines' box in the cell. With
    `zigzag` the rows shift by +shift and -shift in turn (both clear): a block's sides stay
    straight where a sheared lattice's would drift by a pitch. `fillers`: copies of other items
    (item, rotation, offset) in the cell's pockets, inside its box."""
    item: int
    rotations: tuple[float, ...]
    offsets: np.ndarray
    pitch: float
    shift: float
    rise: float
    box: np.ndarray
    zigzag: bool = False
    fillers: tuple[tuple[int, float, tuple[float, float]], ...] = ()

    def density(self, inst: Instance) -> float:
        """The item's area per lattice area."""
        return len(self.rotations) * inst.items[self.item].area / (self.pitch * self.rise)


def _gap(inst: Instance) -> float:
    return inst.spacing + COLLISION_MARGIN * inst.length_scale


def _cell_box(inst: Instance, k: int, rotations: Sequence[float], offsets: np.ndarray) -> np.ndarray:
    boxes = np.array([rotated_box(inst, k, float(r)) for r in rotations]) + np.tile(offsets, 2)
    return np.concatenate([boxes[:, :2].min(0), boxes[:, 2:].max(0)])


def box_cell(inst: Instance, k: int, rotation: float) -> Cell:
    """One copy in rows and columns of its box, `spacing` (and the collision margin) apart."""
    offsets = np.zeros((1, 2))
    box = _cell_box(inst, k, (rotation,), offsets)
    w, h = box[2:] - box[:2] + _gap(inst)
    return Cell(k, (float(rotation),), offsets, float(w), 0.0, float(h), box)


def _shapely(section: CrossSection, scale: float) -> shapely.Geometry:
    """A region of the engine (geometry.region, at `scale`) as a shapely (Multi)Polygon for
    queries: each of its components' outline with its holes, so shapely unions nothing."""
    parts = []
    for component in section.decompose():
        rings = region_rings(component, scale)
        outline = next(r for r in rings if signed_area(r) > 0)
        parts.append(shapely.Polygon(outline, [r for r in rings if signed_area(r) < 0]))
    return shapely.MultiPolygon(parts) if len(parts) != 1 else parts[0]


def _union(shifted: Sequence[tuple[CrossSection, Sequence[float]]], scale: float) -> CrossSection:
    """The union of the engine's regions (at `scale`), each translated by its (dx, dy) (unscaled):
    in Clipper2's integers, not GEOS's floats, whose union_all has dropped part of one of four
    overlapping NFPs (a lattice step then read as clear where copies overlap)."""
    return CrossSection.batch_boolean([section.translate([dx * scale, dy * scale]) for section, (dx, dy) in shifted],
                                      OpType.Add)


# region(fixed item, its rotation, moving item, its rotation): their NFP as the engine's region
# (geometry.region at the cache's scale: unions and differences stay in the engine; `_shapely`
# makes what a query reads)
Region = Callable[[int, float, int, float], CrossSection]


def _regions(cache: NFPCache) -> Region:
    """The cache's NFPs as the engine's regions (positive winding, as the engine reads their
    rings, which may overlap), each built once."""
    built: dict[tuple[int, float, int, float], CrossSection] = {}

    def nfp_region(ki: int, ri: float, kj: int, rj: float) -> CrossSection:
        if (ki, ri, kj, rj) not in built:
            built[ki, ri, kj, rj] = region(cache.oriented(ki, ri, kj, rj).rings, cache.scale)
        return built[ki, ri, kj, rj]
    return nfp_region


def _first_free(region: shapely.Geometry, origin: tuple[float, float], direction: tuple[float, float],
                length: float) -> float:
    """How far along the ray from `origin` the first point outside `region` lies (inf: none)."""
    o, d = np.asarray(origin), np.asarray(direction)
    free = shapely.LineString([o, o + d * length]).difference(region)
    starts = [float(np.dot(np.asarray(g.coords)[0] - o, d)) for g in getattr(free, "geoms", [free])
              if not g.is_empty]
    starts = [s for s in starts if s > LATTICE_SLACK * length]
    return min(starts, default=math.inf)


def _lattice(inst: Instance, nfp: Callable[[float, float], CrossSection], scale: float, k: int,
             rotations: tuple[float, ...], offsets: np.ndarray) -> Cell | None:
    """The cell's densest lattice with a along x (None where the rays find no free point);
    `nfp(ri, rj)`: the item's NFP at rotation ri for its copy at rj, as the engine's region."""
    cell_overlap = _union([(nfp(ri, rj), oi - oj) for ri, oi in zip(rotations, offsets)
                           for rj, oj in zip(rotations, offsets)], scale)
    overlap = _shapely(cell_overlap, scale)
    x0, y0, x1, y1 = overlap.bounds
    slack = LATTICE_SLACK * inst.length_scale
    pitch = _first_free(overlap, (0.0, 0.0), (1.0, 0.0), 2 * (x1 - x0) + 1) + slack
    if not math.isfinite(pitch):
        return None
    reach = int(math.ceil((x1 - x0) / pitch)) + 1
    row = _shapely(_union([(cell_overlap, (m * pitch, 0.0)) for m in range(-reach, reach + 1)], scale), scale)
    m = np.arange(-2 * reach, 2 * reach + 1)

    def clear(dx: float, y: float) -> bool:
        """Does a row offset by dx at height y clear the row at 0?"""
        return not shapely.contains_xy(overlap, dx + m * pitch, np.full(len(m), y)).any()

    best = None
    for shift in np.arange(ROW_OFFSETS) * (pitch / ROW_OFFSETS):
        rise = _first_free(row, (float(shift), 0.0), (0.0, 1.0), 2 * (y1 - y0) + 1) + slack
        if not math.isfinite(rise) or (best is not None and rise >= best[1] * (1 - 1e-9)):
            continue
        if clear(2 * shift, 2 * rise):   # the row after next too (b finds only the next row clear)
            best = (float(shift), float(rise))
    if best is None:
        return None
    shift, rise = best
    zigzag = (0 < shift < pitch / 2 * (1 - 1e-9) or pitch / 2 * (1 + 1e-9) < shift) and \
        all(clear(dx, rows * rise) for dx, rows in ((-shift, 1), (0.0, 2), (shift, 3), (-shift, 3)))   # else the same rows
    return Cell(k, rotations, offsets, float(pitch), shift, rise, _cell_box(inst, k, rotations, offsets), zigzag)


def _turned(inst: Instance, k: int, rotation: float) -> float | None:
    """The allowed angle of item k half a turn from `rotation`, None if it may not take it."""
    allowed = inst.allowed_rotations(k)
    gaps = angle_gaps(allowed, rotation + 180.0)
    i = int(np.argmin(gaps))
    return float(allowed[i]) if gaps[i] < 1e-6 else None


def lattice_cells(inst: Instance, cache: NFPCache, k: int, rotations: Sequence[float]) -> list[Cell]:
    """Item k's lattices at each of `rotations` (its own axes, say), single copies and pairs with
    the second copy turned by half a turn at the PAIR_OFFSETS poses of least pair box; densest
    first. Reads only the item's NFPs with itself."""
    nfp_region = _regions(cache)

    def nfp(ri: float, rj: float) -> CrossSection:   # every pair pose reads the same four
        return nfp_region(k, ri, k, rj)

    cells = []
    for r in rotations:
        r = float(r)
        single = _lattice(inst, nfp, cache.scale, k, (r,), np.zeros((1, 2)))
        if single is not None:
            cells.append(single)
        t = _turned(inst, k, r)
        if t is None or inst.items[k].quantity < 2:
            continue
        a, b = rotated_box(inst, k, r), rotated_box(inst, k, t)
        poses = np.vstack([ring for ring in cache.oriented(k, r, k, t).rings if signed_area(ring) > 0])
        pair_box = np.prod(np.maximum(a[2:], b[2:] + poses) - np.minimum(a[:2], b[:2] + poses), axis=1)
        for i in np.argsort(pair_box, kind="stable")[:PAIR_OFFSETS]:
            pair = _lattice(inst, nfp, cache.scale, k, (r, t), np.vstack([np.zeros(2), poses[i]]))
            if pair is not None:
                cells.append(pair)
    return sorted(cells, key=lambda c: -c.density(inst))


def _neighbours(cell: Cell) -> np.ndarray:
    """The lattice translations of the cells whose boxes can meet the cell's own (0 among them;
    with zigzag rows those seen from a cell of either row parity)."""
    w, h = cell.box[2:] - cell.box[:2]
    rows = int(math.ceil(h / cell.rise)) + 1
    cols = int(math.ceil((w + abs(cell.shift) * rows) / cell.pitch)) + 1
    out = []
    for j in range(-rows, rows + 1):
        shifts = ((0.0,) if j % 2 == 0 else (cell.shift, -cell.shift)) if cell.zigzag else (j * cell.shift,)
        out += [(i * cell.pitch + s, j * cell.rise) for s in shifts for i in range(-cols, cols + 1)]
    return np.unique(np.array(out), axis=0)


def _pocket(inst: Instance, nfp_region: Region, scale: float, cell: Cell, members: list, near: np.ndarray,
            k: int, r: float) -> tuple[float, float] | None:
    """Where in the cell a copy of item k at rotation r clears every copy of the lattice (the
    cells' `members`, item, rotation and offset, at the translations `near`) and its own copies
    in the other cells: the point of its largest pocket farthest from them, its box inside the
    cell's. None where it fits nowhere."""
    depth = POCKET_DEPTH * inst.length_scale
    own = rotated_box(inst, k, r)
    lo, hi = cell.box[:2] - own[:2], cell.box[2:] - own[2:]
    if (hi - lo <= 2 * depth).any():
        return None
    blocked = []
    for km, rm, om in members:
        nfp = nfp_region(km, rm, k, r)
        x0, y0, x1, y1 = np.asarray(nfp.bounds()) / scale
        blocked += [(nfp, (dx, dy)) for dx, dy in near + om
                    if x0 + dx < hi[0] and x1 + dx > lo[0] and y0 + dy < hi[1] and y1 + dy > lo[1]]
    box = np.array([lo, (hi[0], lo[1]), hi, (lo[0], hi[1])])
    free = _shapely(region([box], scale) - _union(blocked, scale), scale)
    if free.is_empty:
        return None
    piece = max(getattr(free, "geoms", [free]), key=lambda g: g.area)
    centre, edge = np.asarray(shapely.maximum_inscribed_circle(piece, depth / 10).coords)
    others = near[np.any(near != 0, axis=1)]
    own_nfp = _shapely(nfp_region(k, r, k, r), scale)   # the filler's copies in the other cells must clear it
    if np.hypot(*(edge - centre)) < depth or shapely.contains_xy(own_nfp, *others.T).any():
        return None
    return float(centre[0]), float(centre[1])


def filled_cells(inst: Instance, cache: NFPCache, cells: Sequence[Cell], rotations: Sequence[Sequence[float]],
                 should_stop: Callable[[], bool] = lambda: False) -> list[Cell] | None:
    """The cells whose pockets take copies of smaller items (at `rotations[item]`), with up to
    FILLERS of them each, larger items first, each where `_pocket` puts it (clear of the
    members and the earlier fillers in every neighbouring cell). Reads NFPs only. None once
    `should_stop()`, asked before each pocket tried: a kit of 150 outlines tries half a
    million of them (640 s of one worker)."""
    region = _regions(cache)
    out = []
    for cell in cells:
        host = inst.items[cell.item]
        smaller = sorted((k for k, it in enumerate(inst.items) if k != cell.item and it.quantity and it.area < host.area),
                         key=lambda k: -inst.items[k].area)
        members = [(cell.item, float(r), tuple(o)) for r, o in zip(cell.rotations, cell.offsets)]
        near = _neighbours(cell)
        # what the members leave of the cell's box: a filler's outline must fit in it
        spare = float(np.prod(cell.box[2:] - cell.box[:2])) - len(cell.rotations) * host.area
        fillers = []
        while len(fillers) < FILLERS:
            found = None
            for k, r in ((k, float(r)) for k in smaller if inst.items[k].area < spare for r in rotations[k]):
                if should_stop():
                    return None
                if (p := _pocket(inst, region, cache.scale, cell, members, near, k, r)) is not None:
                    found = (k, r, p)
                    break
            if found is None:
                break
            members.append(found)
            fillers.append(found)
            spare -= inst.items[found[0]].area
        if fillers:
            out.append(replace(cell, fillers=tuple(fillers)))
    return out


def _rows(cell: Cell, count: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """Each row's x offset (its lattice shift, in turn or wrapped into one pitch) and number of
    cells."""
    cells = -(-count // len(cell.rotations))
    rows = -(-cells // cols)
    lengths = np.full(rows, cols)
    lengths[-1] = cells - (rows - 1) * cols
    shifts = (np.arange(rows) % 2) * cell.shift if cell.zigzag else (np.arange(rows) * cell.shift) % cell.pitch
    return shifts, lengths


def _block_box(cell: Cell, count: int, cols: int) -> np.ndarray:
    """The box of `count` copies in rows of `cols` cells (each cell's box whole)."""
    shifts, lengths = _rows(cell, count, cols)
    return np.array([(shifts + cell.box[0]).min(), cell.box[1],
                     (shifts + (lengths - 1) * cell.pitch + cell.box[2]).max(),
                     (len(lengths) - 1) * cell.rise + cell.box[3]])


def _origins(cell: Cell, count: int, cols: int) -> np.ndarray:
    """Where each of the cells of `count` copies in rows of `cols` cells lies."""
    shifts, lengths = _rows(cell, count, cols)
    return np.array([(shifts[row] + col * cell.pitch, row * cell.rise)
                     for row, n in enumerate(lengths) for col in range(n)])


def _block(cell: Cell, count: int, cols: int, fills: Sequence[int]) -> list[tuple[int, float, np.ndarray]]:
    """`count` copies of the cell's item in rows of `cols` cells, and fills[f] copies of its
    filler f in the first cells: (item, rotation, translation) of each."""
    m = len(cell.rotations)
    origins = _origins(cell, count, cols)
    copies = [(cell.item, cell.rotations[c % m], cell.offsets[c % m] + origins[c // m]) for c in range(count)]
    for (k, r, offset), n in zip(cell.fillers, fills):
        copies += [(k, r, np.asarray(offset) + origin) for origin in origins[:n]]
    return copies


def _shapes(cell: Cell, count: int) -> list[tuple[Cell, int, np.ndarray]]:
    """The block's shapes worth trying: for every number of rows, as few cells per row as fill
    them (so only the last row is short, by less than a row); (cell, cells per row, box)."""
    cells = -(-count // len(cell.rotations))
    return [(cell, c, _block_box(cell, count, c)) for c in sorted({-(-cells // rows) for rows in range(1, cells + 1)})]


def _shelves(sizes: list[np.ndarray], width: float, gap: float) -> tuple[np.ndarray, float, float]:
    """Boxes of `sizes` (w, h) in shelves at most `width` wide, tallest first: their lower-left
    corners and the whole's width and height."""
    corners = np.zeros((len(sizes), 2))
    x = y = shelf = used = 0.0
    for b in sorted(range(len(sizes)), key=lambda b: -sizes[b][1]):
        w, h = sizes[b]
        if x > 0 and x + w > width * (1 + 1e-12):
            x, y, shelf = 0.0, y + shelf + gap, 0.0
        corners[b] = x, y
        used, x, shelf = max(used, x + w), x + w + gap, max(shelf, h)
    return corners, used, y + shelf


def _fills(cell: Cell, count: int, left: dict[int, int]) -> list[int]:
    """How many copies of each of the cell's fillers a block of `count` copies holds, with
    `left[item]` copies of each item still unplaced."""
    room = -(-count // len(cell.rotations))
    taken: dict[int, int] = {}
    fills = []
    for f, _, _ in cell.fillers:
        fills.append(min(room, left[f] - taken.get(f, 0)))
        taken[f] = taken.get(f, 0) + fills[-1]
    return fills


def lattice_layout(inst: Instance, cells: Sequence[Sequence[Cell]]) -> Layout | None:
    """Each item's copies in rows of one of its cells (`cells[item]`: the options), the blocks
    in shelves tallest first, `spacing` apart. At a shelf width each item, largest first, takes
    the cell and row length whose block fits it in the least shelf area (width x block height),
    less the lattice area of the smaller items' copies its cell's fillers take (their blocks
    shrink); the width is the one of least panel cost among every block's
    own widths (a block filling its shelf wastes nothing at its side; an even share of them on a
    kit of many items, SHELF_TRIALS) and SHELF_WIDTHS from one column to one row (blocks side by
    side), where the panel admits it. None where nothing fits."""
    gap = _gap(inst)
    room_w = inst.panel.room(inst.margin)[0]
    items = sorted((k for k, it in enumerate(inst.items) if it.quantity), key=lambda k: -inst.items[k].area)
    shaped: dict[tuple[int, int], tuple[list, np.ndarray, np.ndarray]] = {}

    def shapes(k: int, count: int) -> tuple[list, np.ndarray, np.ndarray]:
        """Item k's block shapes for `count` copies, their sizes and the index of each one's cell
        in cells[k]."""
        if (k, count) not in shaped:
            per_cell = [_shapes(cell, count) for cell in cells[k]]
            options = [s for own in per_cell for s in own]
            shaped[k, count] = (options, np.array([box[2:] - box[:2] for _, _, box in options]),
                                np.repeat(np.arange(len(per_cell)), [len(own) for own in per_cell]))
        return shaped[k, count]

    # each item's lattice area per copy in its densest cell: what a filler copy saves
    spread = {k: min(c.pitch * c.rise / len(c.rotations) for c in cells[k]) for k in items}
    full = [shapes(k, inst.items[k].quantity)[1] for k in items]
    narrowest = max(float(size[:, 0].min()) for size in full)
    one_row = sum(float(size[:, 0].max()) + gap for size in full)
    own = np.unique(np.concatenate([size[:, 0] for size in full]))
    own_tried = max(SHELF_TRIALS // len(items) - SHELF_WIDTHS, 1)   # per item, besides SHELF_WIDTHS
    if len(own) > own_tried:
        own = own[np.linspace(0, len(own) - 1, own_tried).round().astype(int)]
    widths = np.unique(np.concatenate([own, np.geomspace(narrowest, max(one_row, narrowest), SHELF_WIDTHS)]))
    best, best_cost = None, math.inf
    for width in widths:
        width = min(float(width), room_w)
        left = {k: inst.items[k].quantity for k in items}
        chosen = []
        for k in items:
            if not left[k]:
                continue
            options, size, of_cell = shapes(k, left[k])
            fits = size[:, 0] <= width * (1 + 1e-12)
            if fits.any():   # least shelf area, less the lattice area its fillers take off other blocks
                area = np.where(fits, width * size[:, 1], np.inf)
                taken = [sum(n * spread[f] for (f, _, _), n in zip(cell.fillers, _fills(cell, left[k], left)))
                         for cell in cells[k]]   # one per cell, not per shape: thousands at 10^5 copies
                pick = int(np.argmin(area - np.asarray(taken)[of_cell]))
            else:
                pick = int(np.argmin(size[:, 0]))
            cell, cols, box = options[pick]
            fills = _fills(cell, left[k], left)
            for (f, _, _), n in zip(cell.fillers, fills):
                left[f] -= n
            chosen.append((cell, left[k], cols, box, fills))
        corners, w, h = _shelves([box[2:] - box[:2] for *_, box, _ in chosen], width, gap)
        cost = float(panel_cost(inst.panel, inst.margin, w, h, inst.length_scale))
        if cost < best_cost:
            best, best_cost = (chosen, corners), cost
    if best is None:
        return None
    chosen, corners = best
    poses: list[list[tuple[float, np.ndarray]]] = [[] for _ in inst.items]
    for (cell, count, cols, box, fills), corner in zip(chosen, corners):
        for k, r, t in _block(cell, count, cols, fills):
            poses[k].append((r, t + corner - box[:2]))
    return Layout(np.array([r for item in poses for r, _ in item]),
                  np.array([t for item in poses for _, t in item]).reshape(-1, 2))


def shelf_layout(inst: Instance, rotations: Sequence[float] | None = None) -> Layout | None:
    """A valid layout without a single no-fit polygon: each item's copies at `rotations[item]`
    (default: its first allowed angle) in rows and columns of their boxes (`lattice_layout` of
    `box_cell`s). The search's start when its budget ends before anything else."""
    if rotations is None:
        rotations = [float(inst.allowed_rotations(k)[0]) for k in range(len(inst.items))]
    return lattice_layout(inst, [[box_cell(inst, k, r)] for k, r in enumerate(rotations)])

