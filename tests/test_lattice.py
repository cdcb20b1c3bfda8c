"""Lattice starts (hybridnest/lattice.py): the cells' lattices are the known densest ones where
they are known, and every lattice layout is valid."""

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hybridnest import load_instance
from hybridnest.geometry import axis_share, rotate
from hybridnest.lattice import box_cell, filled_cells, lattice_cells, lattice_layout, shelf_layout
from hybridnest.layout import layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import layout_problems

from conftest import star

DISC = [[15 * math.cos(t), 15 * math.sin(t)] for t in np.linspace(0, 2 * math.pi, 64, endpoint=False)]
U_BOARD = [[0, 0], [60, 0], [60, 30], [50, 30], [50, 10], [10, 10], [10, 30], [0, 30]]


def kit(*items, spacing=0.0):
    return load_instance({"spacing": spacing, "items": [{"outline": o, "quantity": q} for o, q in items]})


def test_discs_lie_hex_packed_and_boards_in_rows_and_columns():
    inst = kit((DISC, 20), ([[0, 0], [40, 0], [40, 25], [0, 25]], 12))
    cache = NFPCache(inst)
    disc = lattice_cells(inst, cache, 0, [0.0])[0]
    # a 64-gon's hex lattice: pi / (2 sqrt 3) of the plane, times the polygon's share of its disc
    hex_density = math.pi / (2 * math.sqrt(3)) * inst.items[0].area / (math.pi * 15 ** 2)
    assert abs(disc.density(inst) - hex_density) < 2e-3 * hex_density
    assert abs(disc.shift - disc.pitch / 2) < 1e-6 * disc.pitch
    boards = lattice_cells(inst, cache, 1, [0.0, 90.0])
    single = [c for c in boards if len(c.rotations) == 1][0]   # only the collision margin apart
    assert single.density(inst) > 0.999 and single.shift == 0.0


def test_zigzag_rows_keep_a_block_straight_and_valid():
    """Pairs of discs lie a quarter pitch apart row to row; rows shifted by +shift, -shift in
    turn stay within one shift of the block's side, and no copy overlaps."""
    inst = kit((DISC, 40), spacing=1.0)
    zigzag = [c for c in lattice_cells(inst, NFPCache(inst), 0, [0.0, 90.0]) if c.zigzag]
    assert zigzag
    layout = lattice_layout(inst, [zigzag[:1]])
    assert not layout_problems(inst, layout)
    firsts = layout.translation[::2][:, 0]   # each pair cell's first disc
    assert np.ptp(firsts[firsts < zigzag[0].pitch]) <= zigzag[0].shift * (1 + 1e-9)


def test_u_boards_pair_back_to_back_denser_than_alone():
    inst = kit((U_BOARD, 10), spacing=2.0)
    cells = lattice_cells(inst, NFPCache(inst), 0, [0.0, 90.0])
    single = max(c.density(inst) for c in cells if len(c.rotations) == 1)
    assert len(cells[0].rotations) == 2 and cells[0].density(inst) > 1.3 * single


def test_lattice_layouts_are_valid_and_beat_box_shelves_on_discs():
    inst = kit((DISC, 30), (U_BOARD, 9), ([[0, 0], [40, 0], [40, 25], [0, 25]], 7), spacing=2.0)
    cache = NFPCache(inst)
    cells = [lattice_cells(inst, cache, k, [0.0, 90.0]) for k in range(len(inst.items))]
    for choice in range(3):   # the densest cells and others
        layout = lattice_layout(inst, [c[min(choice, len(c) - 1):] for c in cells])
        assert layout is not None and not layout_problems(inst, layout)
    discs = kit((DISC, 100), spacing=2.0)   # a strip of squares is nearly as good as a hex block
    lattice = lattice_layout(discs, [lattice_cells(discs, NFPCache(discs), 0, [0.0])[:1]])
    assert layout_cost(discs, lattice) < 0.97 * layout_cost(discs, shelf_layout(discs))


def test_shelves_of_many_items_try_an_even_share_of_widths(monkeypatch):
    """On a kit of many items the shelf widths tried are capped (SHELF_TRIALS); the layout
    stays valid and nearly as good as with every width."""
    rng = np.random.default_rng(5)
    inst = kit(*(([[0, 0], [w, 0], [w, h], [0, h]], int(q)) for w, h, q in
                 zip(rng.uniform(5, 40, 60), rng.uniform(5, 40, 60), rng.integers(1, 4, 60))), spacing=1.0)
    monkeypatch.setattr("hybridnest.lattice.SHELF_TRIALS", 10 ** 9)   # every width
    every = layout_cost(inst, shelf_layout(inst))
    monkeypatch.setattr("hybridnest.lattice.SHELF_TRIALS", 60 * 30)
    capped = shelf_layout(inst)
    assert not layout_problems(inst, capped)
    assert layout_cost(inst, capped) <= 1.05 * every


@settings(max_examples=15, deadline=None)
@given(st.integers(5, 14), st.integers(0, 10_000), st.integers(2, 9), st.floats(0.0, 2.0))
@example(6, 120, 6, 2.0)   # GEOS's union_all dropped part of a pair cell's four NFPs (lattice._union)
def test_lattice_layouts_of_random_outlines_are_valid(n, seed, quantity, spacing):
    inst = kit((star(n, seed).tolist(), quantity), (star(n, seed + 1).tolist(), 1), spacing=spacing)
    cache = NFPCache(inst)
    cells = [lattice_cells(inst, cache, k, [0.0, 90.0]) or [box_cell(inst, k, 0.0)] for k in range(2)]
    layout = lattice_layout(inst, [c[seed % len(c):] for c in cells])
    assert layout is not None and not layout_problems(inst, layout)
    filled = [filled_cells(inst, cache, c, [[0.0, 90.0, 180.0, 270.0]] * 2) + c for c in cells]   # pockets taken
    layout = lattice_layout(inst, filled)
    assert layout is not None and not layout_problems(inst, layout)


def test_small_boards_fill_the_pockets_of_a_lattice():
    """Squares that fit a U board's slot ride in the U boards' lattice: the layout is valid,
    holds every copy, and is smaller than the U block beside a block of squares."""
    square = [[0, 0], [15, 0], [15, 15], [0, 15]]
    inst = kit((U_BOARD, 12), (square, 8), spacing=2.0)
    cache = NFPCache(inst)
    cells = [lattice_cells(inst, cache, k, [0.0, 90.0]) for k in range(2)]
    filled = filled_cells(inst, cache, cells[0], [[0.0, 90.0]] * 2)
    assert filled and all(k == 1 for c in filled for k, _, _ in c.fillers)
    layout = lattice_layout(inst, [filled + cells[0], cells[1]])
    assert not layout_problems(inst, layout) and len(layout.rotation) == 20
    assert layout_cost(inst, layout) < 0.98 * layout_cost(inst, lattice_layout(inst, cells))


def test_filling_pockets_stops_when_told():
    square = [[0, 0], [15, 0], [15, 15], [0, 15]]
    inst = kit((U_BOARD, 12), (square, 8), spacing=2.0)
    cache = NFPCache(inst)
    cells = lattice_cells(inst, cache, 0, [0.0, 90.0])
    asked = []
    assert filled_cells(inst, cache, cells, [[0.0, 90.0]] * 2, lambda: asked.append(1) or len(asked) > 2) is None
    assert len(asked) == 3   # asked before each pocket it tries, and nothing tried after


def test_axis_share_tells_boards_from_discs_at_any_angle():
    assert axis_share(rotate(np.array(U_BOARD, float), 17.0)) > 0.999
    assert axis_share(np.array(DISC)) < 0.1
