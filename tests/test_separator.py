"""The separator: penetration depths match shapely, overlaps get resolved, compression only ever
returns valid, strictly smaller layouts."""

import json

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridnest import load_instance
from hybridnest.construct import construct
from hybridnest.layout import Layout, bounding_box, copy_boxes, layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import layout_problems
from hybridnest.search.config import SearchConfig
from hybridnest.search.proposals import RotationProposal
from hybridnest.search.pair_table import PairTable
from hybridnest.search.separator import (ROTATE_SHARE, Overlaps, _best_pose, _other_rotations, _search_pose,
                                         _spread_rotations, _translation_range, compress, draw_slice, least_overlap,
                                         reshape, separate, shrinkable_axes, swap_large)

from conftest import EXAMPLES, star


@settings(max_examples=20, deadline=None)
@given(st.integers(5, 40), st.integers(5, 40), st.integers(0, 10**6))
def test_depth_is_the_distance_to_the_no_fit_polygon_from_inside(na, nb, seed):
    a, b = star(na, seed), star(nb, seed + 1)
    inst = load_instance({"items": [{"outline": a.tolist()}, {"outline": b.tolist()}]})
    cache = NFPCache(inst)
    ov = Overlaps(inst, cache, Layout(np.zeros(2), np.zeros((2, 2))))
    nfp = cache.placed(np.array([0]), np.zeros(1), np.zeros((1, 2)), 1, 0.0)
    region = shapely.union_all([shapely.Polygon(r) for r in nfp if shapely.Polygon(r).exterior.is_ccw])
    region = region.difference(shapely.union_all([shapely.Polygon(r) for r in nfp if not shapely.Polygon(r).exterior.is_ccw]))
    pts = np.random.default_rng(seed).uniform(-25, 25, (200, 2))
    got = ov.depths(ov.target(1, 0.0), pts)[:, 0]
    for p, d in zip(pts, got):
        q = shapely.Point(p)
        want = region.boundary.distance(q) if region.contains(q) else 0.0
        if want > 1e-6:   # within the collision margin a depth reads as touching
            assert abs(d - want) < 1e-9 * max(1.0, want)
        else:
            assert d < 1e-6


def constructed(kit, seed: int):
    """A kit with its cache, rotation proposal, rng and a random constructive layout."""
    inst = load_instance(kit)
    rng = np.random.default_rng(seed)
    cache = NFPCache(inst)
    rotations = RotationProposal(inst, SearchConfig())
    return inst, cache, rotations, rng, construct(inst, cache, rotations.draw, rng)


def test_separate_resolves_overlapping_copies_inside_the_box():
    inst, cache, rotations, rng, feasible = constructed(EXAMPLES / "pcb8.json", 3)
    box = bounding_box(inst, feasible)
    box[2:] += 0.05 * (box[2:] - box[:2])   # some room, then every copy piled near the centre
    piled = feasible.copy()
    piled.translation = feasible.translation * 0.7 + 0.3 * (box[:2] + box[2:]) / 2
    assert Overlaps(inst, cache, piled).total() > 0
    out, moves = separate(inst, cache, rotations, piled, box, rng, lambda: False)
    assert out is not None and moves > 0
    assert layout_problems(inst, out) == []
    b = bounding_box(inst, out)
    assert (b[:2] >= box[:2] - 1e-9).all() and (b[2:] <= box[2:] + 1e-9).all()


def test_a_separation_gives_up_after_max_moves_copy_moves():
    inst, cache, rotations, _, feasible = constructed(EXAMPLES / "pcb8.json", 3)
    box = bounding_box(inst, feasible)
    box[2:] -= 0.15 * (box[2:] - box[:2])   # 72 % of the area: the copies cannot be separated in it
    _, overlap, unlimited = least_overlap(inst, cache, rotations, feasible, box, np.random.default_rng(0),
                                          lambda: False)
    assert overlap > 0 and unlimited > 4 * len(inst.copies)
    limit = unlimited // 4
    rounds = []
    _, overlap, moves = least_overlap(inst, cache, rotations, feasible, box, np.random.default_rng(0),
                                      lambda: False, max_moves=limit, on_round=lambda *row: rounds.append(row))
    assert overlap > 0 and limit <= moves < limit + len(inst.copies)   # it ends after the round that reaches it
    # told the start and each round's end: copy moves so far, total overlap, colliding copies
    made, totals, colliding = np.array(rounds).T
    assert made[0] == 0 and made[-1] == moves and (np.diff(made) > 0).all()
    assert totals.min() == pytest.approx(overlap, rel=1e-6) and (colliding >= 2).all()


def test_a_copy_move_tries_separator_rotations_other_rotations_a_share_of_the_time():
    inst = load_instance(EXAMPLES / "land4.json")
    rotations = RotationProposal(inst, SearchConfig(separator_rotations=3, keep_rotation=0.0))
    assert len(rotations.allowed[0]) > 4
    rng = np.random.default_rng(0)
    tries = [_other_rotations(rotations, 0, 0.0, rng) for _ in range(2000)]
    assert abs(np.mean([len(t) > 0 for t in tries]) - ROTATE_SHARE) < 0.03
    assert all(len(t) == len(set(t)) <= 3 and 0.0 not in t for t in tries)
    assert np.mean([len(t) for t in tries if t]) > 2.5


def test_a_pose_search_spreads_over_pose_rotations_of_the_items_cached_angles():
    inst = load_instance(EXAMPLES / "land4.json")
    rotations = RotationProposal(inst, SearchConfig(pose_rotations=3))
    rng = np.random.default_rng(0)
    assert _spread_rotations(rotations, 0, 0.0, rng) == []   # nothing cached yet
    rotations.used[0] = [0.0, 30.0]
    assert _spread_rotations(rotations, 0, 0.0, rng) == [30.0]
    rotations.used[0] = [0.0, 30.0, 60.0, 90.0, 120.0]
    spreads = [_spread_rotations(rotations, 0, 0.0, rng) for _ in range(200)]
    assert all(len(s) == len(set(s)) == 2 and 0.0 not in s and set(s) <= {30.0, 60.0, 90.0, 120.0} for s in spreads)
    assert len({a for s in spreads for a in s}) == 4


def test_pose_spread_prior_draws_the_cached_angles_by_the_angle_priors_weights():
    inst = load_instance(EXAMPLES / "land4.json")
    rotations = RotationProposal(inst, SearchConfig(pose_rotations=2, pose_spread="prior"))
    rotations.used[0] = [0.0, 30.0, 60.0, 90.0]
    rng = np.random.default_rng(0)
    weights = [np.full(len(a), 1.0 / len(a)) for a in rotations.allowed]
    weights[0][np.flatnonzero(np.isin(rotations.allowed[0], [30.0, 60.0, 90.0]))] = [0.6, 0.3, 0.1]
    rotations.angle_weights = weights
    picks = [_spread_rotations(rotations, 0, 0.0, rng)[0] for _ in range(3000)]
    assert [round(picks.count(a) / len(picks), 1) for a in (30.0, 60.0, 90.0)] == [0.6, 0.3, 0.1]


def test_pose_spread_bandit_favours_the_cached_angles_that_won_their_pose_searches():
    inst = load_instance(EXAMPLES / "land4.json")
    rotations = RotationProposal(inst, SearchConfig(pose_rotations=2, pose_spread="bandit"))
    rotations.used[0] = [0.0, 30.0, 60.0, 90.0]
    for _ in range(20):   # 30 wins every search it joins, 60 none, 90 is new
        rotations.record_spread(0, [30.0, 60.0], 30.0)
    assert rotations.spread_record[0] == {30.0: (20, 20), 60.0: (0, 20)}
    rng = np.random.default_rng(0)
    picks = [_spread_rotations(rotations, 0, 0.0, rng)[0] for _ in range(1000)]
    assert picks.count(60.0) < 20 and picks.count(30.0) > 600 and picks.count(90.0) > 0
    rotations.record_spread(0, [90.0], None)   # a search that found no pose: a try, no win
    assert rotations.spread_record[0][90.0] == (0, 1)


@pytest.mark.parametrize("count", [0, 9])
def test_pose_rotations_outside_one_to_the_kernels_tuple_is_refused(count):
    with pytest.raises(ValueError, match="pose_rotations"):
        SearchConfig.from_dict({"pose_rotations": count})


def test_a_copy_spanning_the_shrunk_box_is_turned_to_fit():
    # a 20 x 2 bar lying across a 10 x 25 box: it fits only turned (free rotation)
    bar = [[0, 0], [20, 0], [20, 2], [0, 2]]
    inst = load_instance({"items": [{"outline": bar}, {"outline": [[0, 0], [4, 0], [4, 4], [0, 4]]}]})
    cache = NFPCache(inst)
    rotations = RotationProposal(inst, SearchConfig())
    layout = Layout(np.zeros(2), np.array([[0.0, 0.0], [0.0, 10.0]]))
    box = np.array([0.0, 0.0, 10.0, 25.0])
    out, _ = separate(inst, cache, rotations, layout, box, np.random.default_rng(0), lambda: False)
    assert out is not None and layout_problems(inst, out) == []
    b = bounding_box(inst, out)
    assert (b[:2] >= box[:2] - 1e-9).all() and (b[2:] <= box[2:] + 1e-9).all()


def test_swap_moves_two_large_copies_of_different_items_centre_for_centre():
    inst, _, _, rng, layout = constructed(EXAMPLES / "pcb8.json", 1)
    boxes = copy_boxes(inst, layout)
    centre = (boxes[:, :2] + boxes[:, 2:]) / 2
    out = layout.copy()
    swap_large(inst, out, boxes, rng)
    moved = np.flatnonzero((out.translation != layout.translation).any(axis=1))
    assert len(moved) == 2 and inst.copies[moved[0]] != inst.copies[moved[1]]
    after = copy_boxes(inst, out)
    assert np.allclose((after[moved, :2] + after[moved, 2:]) / 2, centre[moved[::-1]])
    assert np.allclose(boxes, after)   # the boxes it was given follow the swap
    assert (out.rotation == layout.rotation).all()


def test_compression_returns_valid_smaller_layouts_or_nothing():
    inst, cache, rotations, rng, layout = constructed(EXAMPLES / "pcb8.json", 0)
    cost = layout_cost(inst, layout)
    shrunk = 0
    for _ in range(6):
        step, moves = compress(inst, cache, rotations, layout, cost, 0.01, rng, lambda: False)
        if step is None:
            continue
        layout, new_cost = step
        assert layout_problems(inst, layout) == []
        assert new_cost < cost and abs(new_cost - layout_cost(inst, layout)) <= 1e-9 * cost
        cost, shrunk = new_cost, shrunk + 1
    assert shrunk >= 1   # a fresh constructive layout has slack to take out


def test_only_axes_that_make_the_panel_cheaper_are_shrunk():
    square = {"outline": [[0, 0], [10, 0], [10, 10], [0, 10]], "quantity": 2}
    box = np.array([0.0, 0.0, 20.0, 10.0])
    free = load_instance({"items": [square]})
    strip = load_instance({"items": [square], "panel": {"height": 30}})
    padded, cache, rotations, rng, layout = constructed(
        {"items": [square], "panel": {"min_width": 100, "min_height": 100}}, 0)
    tall = load_instance({"items": [square], "panel": {"min_height": 100}})
    assert shrinkable_axes(free, box) == [0, 1]
    assert shrinkable_axes(strip, box) == [0]
    assert shrinkable_axes(padded, box) == []
    assert shrinkable_axes(tall, box) == [0]
    assert compress(padded, cache, rotations, layout, layout_cost(padded, layout), 0.01, rng,
                    lambda: False) == (None, 0)


def test_overlaps_read_only_pairs_whose_boxes_meet_and_match_every_pair():
    # a pile of 30 copies: the pruned loss matrix equals the one over all pairs
    inst, cache, rotations, rng, feasible = constructed(
        {"spacing": 0.5, "items": [{"outline": star(14, 5).tolist(), "quantity": 18},
                                   {"outline": star(9, 6).tolist(), "quantity": 12}]}, 2)
    piled = feasible.copy()
    piled.translation = feasible.translation * 0.6
    ov = Overlaps(inst, cache, piled)
    n = len(inst.copies)
    full = np.zeros((n, n))
    for c in range(n):
        *_, cols = target = ov.target(c, float(piled.rotation[c]))
        full[c, cols] = ov.losses(target, piled.translation[c][None], c)[0]
    assert ov.total() > 0
    np.testing.assert_allclose(ov.loss.dense(), np.maximum(full, full.T), rtol=1e-9, atol=1e-12)
    assert abs(ov.total() - np.triu(full, 1).sum()) <= 1e-9 * ov.total()


def random_weights(ov: Overlaps, rng: np.random.Generator, spread: float) -> None:
    n = len(ov.inst.copies)
    for a in range(n):
        for b in range(a + 1, n):
            ov.weight[a, b] = 1.0 + rng.random() * spread


def piled_overlaps(kit):
    """A constructive layout of `kit` pulled 40 % towards its box's centre, its overlaps with random
    pair weights: (instance, rotation proposal, rng, box, the piled layout, its Overlaps)."""
    inst, cache, rotations, rng, feasible = constructed(kit, 5)
    box = bounding_box(inst, feasible)
    piled = feasible.copy()
    piled.translation = feasible.translation * 0.6 + 0.4 * (box[:2] + box[2:]) / 2
    ov = Overlaps(inst, cache, piled)
    random_weights(ov, rng, 3)
    return inst, rotations, rng, box, piled, ov


def test_pose_search_kernel_scores_the_pose_it_returns_and_stays_in_the_box():
    # the numba pose search's weighted loss is the pair losses' weighted sum at its pose
    inst, rotations, rng, box, piled, ov = piled_overlaps(EXAMPLES / "pcb8.json")
    for c in range(len(inst.copies)):
        rot = float(piled.rotation[c])
        e, turned, t, cols, row = _best_pose(ov, c, [rot], box, rng)
        assert turned == rot
        span = _translation_range(inst, c, rot, box)
        assert (t >= span[:2] - 1e-12).all() and (t <= span[2:] + 1e-12).all()
        assert abs(e - row @ ov.weight.row(c, cols)) <= 1e-9 * max(1.0, e)
        stay = ov.target(c, rot)
        here = ov.losses(stay, piled.translation[c][None], c)[0] @ ov.weight.row(c, stay[-1])
        assert e <= here + 1e-9   # never worse than staying (the current pose is a sample)


def test_a_pose_search_over_several_rotations_scores_the_pose_and_rotation_it_returns():
    inst, rotations, rng, box, piled, ov = piled_overlaps(EXAMPLES / "land4.json")
    turned_away = 0
    for c in range(len(inst.copies)):
        rot = float(piled.rotation[c])
        rots = [rot, *(float(a) for a in rng.choice(rotations.allowed[inst.copies[c]], 3, replace=False) if a != rot)]
        e, turned, t, cols, row = _best_pose(ov, c, rots, box, rng)
        assert turned in rots
        span = _translation_range(inst, c, turned, box)
        assert (t >= span[:2] - 1e-12).all() and (t <= span[2:] + 1e-12).all()
        assert abs(e - row @ ov.weight.row(c, cols)) <= 1e-9 * max(1.0, e)
        there = ov.target(c, turned)   # the pair losses it reports are those of that rotation's NFPs
        assert np.allclose(np.delete(row, c), ov.losses(there, t[None], c)[0], rtol=1e-9, atol=1e-12)
        turned_away += turned != rot
    assert turned_away > 0
    # any number of rotations runs one compiled kernel (the warm-up before a budget compiles it)
    assert len(_search_pose.signatures) == 1


def test_pose_grid_reads_every_polygon_that_overlaps_a_pose():
    # the kernels' energy on the grid of NFP boxes equals the weighted sum over all copies,
    # at random poses anywhere in the range and on the grid's cell edges
    from hybridnest.search.separator import _energy, _grid

    inst, cache, rotations, rng, feasible = constructed(
        {"items": [{"outline": star(12, 7).tolist(), "quantity": 40},
                   {"outline": star(7, 8).tolist(), "quantity": 20}]}, 4)
    piled = feasible.copy()
    piled.translation = feasible.translation * 0.7
    ov = Overlaps(inst, cache, piled)
    random_weights(ov, rng, 1)
    box = bounding_box(inst, piled)
    for c in (0, 45):
        rot = float(piled.rotation[c])
        *packed, cols = ov.target(c, rot)
        lo, hi = box[:2], box[2:]
        grid = _grid(lo, hi, *packed[2:4], packed[4], -1)
        origin = grid[0]
        pts = np.vstack([lo + rng.random((300, 2)) * (hi - lo),
                         lo + np.floor(rng.random((50, 2)) * 5) * origin[2]])   # cell corners
        want = ov.losses(ov.target(c, rot), pts, c) @ ov.weight.row(c, cols)
        scale, eps = ov.shape(c, cols)
        got = [_energy(x, y, grid, *packed, ov.weight.row(c, cols) * scale, eps, ov.touching, np.inf) for x, y in pts]
        assert (want > 0).sum() > 20
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 9), st.sampled_from([0.0, 1.0]), st.lists(
    st.tuples(st.integers(0, 8), st.lists(st.tuples(st.integers(0, 8), st.sampled_from([0.0, 1.0, 2.5])),
                                          max_size=5)), max_size=12))
def test_pair_table_reads_as_the_symmetric_matrix_it_stands_for(n, default, writes):
    """Writes of single pairs and of whole rows, read back by pair, by row and as totals,
    against a dense symmetric matrix."""
    table, dense = PairTable(n, default), np.full((n, n), default)
    for step, (c, row) in enumerate(writes):
        c = c % n
        entries = {d % n: v for d, v in row if d % n != c}
        if step % 2:   # one pair at a time
            for d, v in entries.items():
                table[c, d] = dense[c, d] = dense[d, c] = v
        else:          # a whole row
            cols = np.array(sorted(entries), dtype=np.int64)
            table.set_row(c, cols, np.array([entries[d] for d in cols.tolist()]))
            dense[c, :] = dense[:, c] = default
            dense[c, cols] = dense[cols, c] = [entries[d] for d in cols.tolist()]
        np.fill_diagonal(dense, default)
        assert np.array_equal(table.dense(), dense)
        assert table.copy().dense().tolist() == dense.tolist()
        others = np.delete(np.arange(n), c)
        assert np.array_equal(table.row(c, others), dense[c, others])
        assert np.array_equal(table.row(c, others[::-1]), dense[c, others[::-1]])
        if default == 0:   # a total of the stored values: the separator's losses
            assert table.total() == pytest.approx(np.triu(dense, 1).sum(), abs=1e-12)
        assert table.held().tolist() == [a for a in range(n) if (np.delete(dense[a], a) != default).any()]


def test_a_stop_while_reading_the_overlaps_ends_the_separation():
    inst, cache, rotations, rng, feasible = constructed(EXAMPLES / "pcb8.json", 3)
    box = bounding_box(inst, feasible)
    piled = feasible.copy()
    piled.translation = feasible.translation * 0.7 + 0.3 * (box[:2] + box[2:]) / 2
    assert least_overlap(inst, cache, rotations, piled, box, rng, lambda: True) == (None, np.inf, 0)
    assert separate(inst, cache, rotations, piled, box, rng, lambda: True) == (None, 0)


def test_a_slice_taken_where_asked_is_the_one_drawn_there():
    """`slice_at` takes the slice a draw would take at that axis and position: the same result
    as the random rng draw it replaces, and nothing on an axis that may not shrink."""
    inst, cache, rotations, _, layout = constructed(EXAMPLES / "pcb8.json", 0)
    cost = layout_cost(inst, layout)
    for seed in range(4):
        rest = np.random.default_rng(seed)
        axis, at = draw_slice(inst, layout, rest)   # what compress draws first
        (step, moves) = compress(inst, cache, rotations, layout, cost, 0.01, np.random.default_rng(seed), lambda: False)
        (asked, asked_moves) = compress(inst, cache, rotations, layout, cost, 0.01, rest, lambda: False,
                                        slice_at=(axis, at))
        assert moves == asked_moves and (step is None) == (asked is None)
        if step is not None:
            assert step[1] == asked[1] and step[0].key() == asked[0].key()
    strip = load_instance({"items": [{"outline": [[0, 0], [10, 0], [10, 10], [0, 10]], "quantity": 2}],
                           "panel": {"height": 30}})
    two = Layout(np.zeros(2), np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert compress(strip, NFPCache(strip), RotationProposal(strip, SearchConfig()), two, layout_cost(strip, two),
                    0.01, np.random.default_rng(0), lambda: False, slice_at=(1, 0.5)) == (None, 0)


def test_reshape_puts_a_row_of_squares_in_a_square_box():
    """Four unit squares in a row, reshaped to a quarter of the aspect with 10 % more area: a
    valid layout inside a box of 2.1 x 2.1 (the row's 4 x 1 widened by sqrt(1/4), heightened by
    sqrt(4), both by sqrt(1.1))."""
    square = {"outline": [[0, 0], [1, 0], [1, 1], [0, 1]], "quantity": 4, "rotations": [0]}
    inst = load_instance({"items": [square]})
    row = Layout(np.zeros(4), np.array([[float(i), 0.0] for i in range(4)]))
    assert not layout_problems(inst, row)
    cache, rotations = NFPCache(inst), RotationProposal(inst, SearchConfig())
    step, moves = reshape(inst, cache, rotations, row, 0.25, 0.1, np.random.default_rng(0), lambda: False)
    assert step is not None and moves > 0
    layout, cost = step
    assert not layout_problems(inst, layout)
    box = bounding_box(inst, layout)
    side = 2 * np.sqrt(1.1)
    assert (box[2:] - box[:2] <= side + 1e-9).all() and (box[:2] >= -1e-9).all()
    assert cost == pytest.approx(layout_cost(inst, layout))


def test_stale_episodes_of_a_few_parts_go_on_once_in_another_box_shape(monkeypatch):
    """With reshape_share 1 every stale episode of an 8-part kit reshapes once (aspects within
    reshape_max either way) and the search stays valid (HYBRIDNEST_CHECKS asserts every step);
    a bounded panel never reshapes."""
    import hybridnest.search.driver as driver

    aspects = []

    def counted(inst, cache, rotations, layout, aspect, *rest):
        aspects.append(aspect)
        return reshape(inst, cache, rotations, layout, aspect, *rest)

    monkeypatch.setattr(driver, "reshape", counted)
    cfg = SearchConfig(reshape_share=1.0, episode_patience=8)
    inst = load_instance(EXAMPLES / "pcb8.json")
    res = driver.run_worker(inst, 0, 0, None, 2000, cfg)
    assert len(aspects) >= 2 and all(0.5 <= a <= 2.0 for a in aspects)
    assert not layout_problems(inst, res.layout)
    aspects.clear()
    bounded = load_instance({**json.loads((EXAMPLES / "pcb8.json").read_text()),
                             "panel": {"max_width": 1000, "max_height": 1000}})
    driver.run_worker(bounded, 0, 0, None, 200, cfg)
    assert not aspects


def test_an_unknown_pose_spread_is_refused():
    with pytest.raises(ValueError, match="pose_spread"):
        SearchConfig.from_dict({"pose_spread": "greedy"})
