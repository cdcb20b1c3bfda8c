"""Lattice starts: each item's copies on a lattice, the lattices' blocks in shelves (issue 21).

Many copies of a few boards are what panel orders are; a person lays them in rows and columns,
hex-staggers round boards and pairs U boards back to back. A `Cell` is one copy (or a pair, the
second turned by 180 degrees) with two lattice steps: `a` along x, `b` to the next row. From
the cell's no-fit polygon with itself, F (the translations at which two cells overlap), `a` is
the first point of the +x ray outside F and `b`, for offsets bx in [0, |a|), the lowest point
above the row outside F + m·a for every m: for discs that is the hex lattice, for rectangles
rows and columns. Cells of plain boxes (`box_cell`, no NFP at all) give the shelf layout of
boxes the search hands out when its budget ends before anything else.

`lattice_layout` lays each item's copies in rows of its cell up to a width and packs the items'
blocks in shelves (tallest first), trying shelf widths for the least panel cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import shapely

from .constants import COLLISION_MARGIN
from .geometry import Ring, angle_gaps, signed_area
from .instance import Instance
from .layout import Layout, rotated_box
from .panel import panel_cost
from .nfp_cache import NFPCache

SHELF_WIDTHS = 24     # shelf widths tried besides the blocks' own, geometric from one column to one row
ROW_OFFSETS = 48      # offsets bx in [0, |a|) tried for the next row (even: the hex offset is one)
PAIR_OFFSETS = 8      # poses of a pair's turned copy tried: its NFP's vertices of least pair box
LATTICE_SLACK = 1e-7  # relative push off the NFP boundary a lattice step gets (float round-off)


@dataclass(frozen=True)
class Cell:
    """One or two copies of `item` (`rotations`, `offsets` within the cell) and the lattice
    steps a = (pitch, 0), b = (shift, rise); `box`: the members' outlines' box in the cell. With
    `zigzag` the rows shift by +shift and -shift in turn (both clear): a block's sides stay
    straight where a sheared lattice's would drift by a pitch."""
    item: int
    rotations: tuple[float, ...]
    offsets: np.ndarray
    pitch: float
    shift: float
    rise: float
    box: np.ndarray
    zigzag: bool = False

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


def _region(rings: list[Ring]) -> shapely.Geometry:
    """An NFP's rings (outer ones counter-clockwise, holes clockwise) as one shapely region."""
    outer = shapely.union_all([shapely.Polygon(r) for r in rings if signed_area(r) > 0])
    holes = [shapely.Polygon(r) for r in rings if signed_area(r) < 0]
    return shapely.difference(outer, shapely.union_all(holes)) if holes else outer


def _first_free(region: shapely.Geometry, origin: tuple[float, float], direction: tuple[float, float],
                length: float) -> float:
    """How far along the ray from `origin` the first point outside `region` lies (inf: none)."""
    o, d = np.asarray(origin), np.asarray(direction)
    free = shapely.LineString([o, o + d * length]).difference(region)
    starts = [float(np.dot(np.asarray(g.coords)[0] - o, d)) for g in getattr(free, "geoms", [free])
              if not g.is_empty]
    starts = [s for s in starts if s > LATTICE_SLACK * length]
    return min(starts, default=math.inf)


def _lattice(inst: Instance, region: Callable[[float, float], shapely.Geometry], k: int,
             rotations: tuple[float, ...], offsets: np.ndarray) -> Cell | None:
    """The cell's densest lattice with a along x (None where the rays find no free point);
    `region(ri, rj)`: the item's NFP at rotation ri for its copy at rj, as a shapely region."""
    overlap = shapely.union_all([shapely.affinity.translate(region(ri, rj), *(oi - oj))
                                 for ri, oi in zip(rotations, offsets) for rj, oj in zip(rotations, offsets)])
    x0, y0, x1, y1 = overlap.bounds
    slack = LATTICE_SLACK * inst.length_scale
    pitch = _first_free(overlap, (0.0, 0.0), (1.0, 0.0), 2 * (x1 - x0) + 1) + slack
    if not math.isfinite(pitch):
        return None
    reach = int(math.ceil((x1 - x0) / pitch)) + 1
    row = shapely.union_all([shapely.affinity.translate(overlap, m * pitch, 0.0) for m in range(-reach, reach + 1)])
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
    regions: dict[tuple[float, float], shapely.Geometry] = {}

    def region(ri: float, rj: float) -> shapely.Geometry:   # every pair pose reads the same four
        if (ri, rj) not in regions:
            regions[ri, rj] = _region(cache.oriented(k, ri, k, rj).rings)
        return regions[ri, rj]

    cells = []
    for r in rotations:
        r = float(r)
        single = _lattice(inst, region, k, (r,), np.zeros((1, 2)))
        if single is not None:
            cells.append(single)
        t = _turned(inst, k, r)
        if t is None or inst.items[k].quantity < 2:
            continue
        a, b = rotated_box(inst, k, r), rotated_box(inst, k, t)
        poses = np.vstack([ring for ring in cache.oriented(k, r, k, t).rings if signed_area(ring) > 0])
        pair_box = np.prod(np.maximum(a[2:], b[2:] + poses) - np.minimum(a[:2], b[:2] + poses), axis=1)
        for i in np.argsort(pair_box, kind="stable")[:PAIR_OFFSETS]:
            pair = _lattice(inst, region, k, (r, t), np.vstack([np.zeros(2), poses[i]]))
            if pair is not None:
                cells.append(pair)
    return sorted(cells, key=lambda c: -c.density(inst))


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


def _block(cell: Cell, count: int, cols: int) -> tuple[list[float], np.ndarray]:
    """`count` copies of the cell's item in rows of `cols` cells: rotations, translations."""
    m = len(cell.rotations)
    shifts, _ = _rows(cell, count, cols)
    rotations, translations = [], []
    for c in range(count):
        row, col = divmod(c // m, cols)
        rotations.append(cell.rotations[c % m])
        translations.append(cell.offsets[c % m] + (shifts[row] + col * cell.pitch, row * cell.rise))
    return rotations, np.array(translations)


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


def lattice_layout(inst: Instance, cells: Sequence[Sequence[Cell]]) -> Layout | None:
    """Each item's copies in rows of one of its cells (`cells[item]`: the options), the blocks
    in shelves tallest first, `spacing` apart. At a shelf width each item takes the cell and
    row length whose block fits it in the least shelf area (width x block height); the width
    is the one of least panel cost among every block's own widths (a block filling its shelf
    wastes nothing at its side) and SHELF_WIDTHS from one column to one row (blocks side by
    side), where the panel admits it. None where nothing fits."""
    gap = _gap(inst)
    room_w = inst.panel.room(inst.margin)[0]
    items = [k for k, it in enumerate(inst.items) if it.quantity]
    shapes = {k: [s for cell in cells[k] for s in _shapes(cell, inst.items[k].quantity)] for k in items}
    sizes = {k: np.array([s[2][2:] - s[2][:2] for s in shapes[k]]) for k in items}
    narrowest = max(float(sizes[k][:, 0].min()) for k in items)
    one_row = sum(float(sizes[k][:, 0].max()) + gap for k in items)
    widths = np.unique(np.concatenate([sizes[k][:, 0] for k in items] +
                                      [np.geomspace(narrowest, max(one_row, narrowest), SHELF_WIDTHS)]))
    best, best_cost = None, math.inf
    for width in widths:
        width = min(float(width), room_w)
        chosen = {}
        for k in items:
            w, h = sizes[k].T
            fits = w <= width * (1 + 1e-12)
            chosen[k] = shapes[k][int(np.argmin(np.where(fits, h, np.inf)) if fits.any() else np.argmin(w))]
        corners, w, h = _shelves([box[2:] - box[:2] for _, _, box in chosen.values()], width, gap)
        cost = float(panel_cost(inst.panel, inst.margin, w, h, inst.length_scale))
        if cost < best_cost:
            best, best_cost = (chosen, corners), cost
    if best is None:
        return None
    chosen, corners = best
    rotation, translation = np.zeros(len(inst.copies)), np.zeros((len(inst.copies), 2))
    first = np.concatenate([[0], np.cumsum([it.quantity for it in inst.items])])
    for (k, (cell, cols, box)), corner in zip(chosen.items(), corners):
        rot, trans = _block(cell, inst.items[k].quantity, cols)
        rotation[first[k]:first[k + 1]] = rot
        translation[first[k]:first[k + 1]] = trans + corner - box[:2]
    return Layout(rotation, translation)


def shelf_layout(inst: Instance, rotations: Sequence[float] | None = None) -> Layout | None:
    """A valid layout without a single no-fit polygon: each item's copies at `rotations[item]`
    (default: its first allowed angle) in rows and columns of their boxes (`lattice_layout` of
    `box_cell`s). The search's start when its budget ends before anything else."""
    if rotations is None:
        rotations = [float(inst.allowed_rotations(k)[0]) for k in range(len(inst.items))]
    return lattice_layout(inst, [[box_cell(inst, k, r)] for k, r in enumerate(rotations)])

