"""Search proposals: rotation priors and ruin-and-recreate keep layouts valid and never worse."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hybridnest import load_instance
from hybridnest.geometry import convex_hull, hull_edge_angles, rotate
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import layout_problems
from hybridnest.search.config import SearchConfig
from hybridnest.layout import bounding_box, layout_cost
from hybridnest.construct import construct
from hybridnest.forbidden import _candidates, best_placement
from hybridnest.layout import Layout, copy_boxes
from hybridnest.verify import placement_problem
from hybridnest.search.elite_buffer import EliteBuffer
from hybridnest.search.proposals import RotationProposal, heuristic_move, move_window, relocate, ruin_and_recreate

from conftest import EXAMPLES


def test_aligned_rotations_follow_the_item_axes():
    rect = rotate(np.array([[0, 0], [40, 0], [40, 10], [0, 10]], float), 30.0)
    inst = load_instance({"items": [{"outline": rect.tolist()}, {"outline": [[0, 0], [5, 0], [0, 5]]}]})
    aligned = RotationProposal(inst, SearchConfig()).aligned[0]
    assert sorted(round(a % 90.0, 6) for a in aligned) == [60.0] * 4  # -30 + k*90, on the grid


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 4))
def test_hull_edge_angles_lay_the_longest_hull_edges_flat(seed, count):
    points = np.random.default_rng(seed).normal(size=(12, 2)) * [3.0, 1.0]
    hull = convex_hull(points)
    lengths = np.sort(np.hypot(*(np.roll(hull, -1, axis=0) - hull).T))[::-1]
    angles = hull_edge_angles(points, count)
    assert len(angles) == 4 * min(count, len(hull))
    for i, a in enumerate(angles):
        turned = convex_hull(rotate(points, a))
        edges = np.roll(turned, -1, axis=0) - turned
        along = np.abs(edges).min(axis=1) <= 1e-9 * np.abs(edges).max()   # edges along an axis
        # each angle lays a hull edge of the (i // 4)-th longest length along an axis
        assert np.isclose(np.abs(edges[along]).max(axis=1), lengths[i // 4]).any()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.integers(3, 60))
@example(10, 18)   # three vertices collinear to a float cross product, not to GEOS
def test_convex_hull_is_convex_counter_clockwise_and_holds_every_point(seed, n):
    from hybridnest.geometry import signed_area

    points = np.round(np.random.default_rng(seed).normal(size=(n, 2)), 1)   # rounded: repeats, collinear runs
    hull = convex_hull(points)
    if len(hull) < 3:
        return
    # strictly convex, counter-clockwise: no collinear vertex kept; in exact arithmetic on the
    # doubles, as GEOS decides it (a float cross product rounds a near-collinear turn to 0)
    exact = [tuple(map(Fraction, p)) for p in hull.tolist()]
    for (ax, ay), (bx, by), (cx, cy) in zip(exact, exact[1:] + exact[:1], exact[2:] + exact[:2]):
        assert (bx - ax) * (cy - by) - (by - ay) * (cx - bx) > 0
    edges = np.roll(hull, -1, axis=0) - hull
    assert tuple(hull[0]) == min(map(tuple, points))   # starts at the lowest-x (then lowest-y) point
    inside = [(edges[:, 0] * (p[1] - hull[:, 1]) - edges[:, 1] * (p[0] - hull[:, 0]) >= -1e-9).all() for p in points]
    assert all(inside) and signed_area(hull) > 0


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 60), st.booleans())
def test_diameter_is_the_longest_distance_between_two_vertices(seed, n, rounded):
    from hybridnest.geometry import diameter

    points = np.random.default_rng(seed).normal(size=(n, 2)) * 10
    points = np.round(points) if rounded else points   # repeats, collinear runs, single points
    d = points[:, None, :] - points[None, :, :]
    assert np.isclose(diameter(points), np.sqrt((d ** 2).sum(-1).max()), rtol=1e-12, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(3, 60), st.booleans())
def test_the_minimum_rectangle_angle_gives_the_least_box_of_any_hull_edge(seed, n, rounded):
    from hybridnest.geometry import min_area_rect_angle

    points = np.random.default_rng(seed).normal(size=(n, 2)) * 10
    points = np.round(points) if rounded else points
    hull = convex_hull(points)
    if len(hull) < 3:
        return
    edges = np.roll(hull, -1, axis=0) - hull
    box = lambda degrees: np.prod(np.ptp(rotate(hull, degrees), axis=0))   # noqa: E731
    least = min(box(-np.degrees(np.arctan2(e[1], e[0]))) for e in edges)
    assert box(min_area_rect_angle(points)) <= least * (1 + 1e-9)


def test_layout_hull_is_the_hull_of_the_placed_outlines():
    from hybridnest.layout import layout_hull, placed_rings

    inst = load_instance(EXAMPLES / "pcb8.json")
    rng = np.random.default_rng(3)
    lay = Layout(rng.uniform(0, 360, len(inst.copies)), rng.uniform(0, 100, (len(inst.copies), 2)))
    placed = np.vstack([placed_rings(inst, lay, c)[0] for c in range(len(inst.copies))])
    assert np.allclose(layout_hull(inst, lay), convex_hull(placed), atol=1e-9)


def test_edge_rotations_draw_only_hull_edge_angles():
    inst = load_instance(EXAMPLES / "pcb8.json")
    rotations = RotationProposal(inst, SearchConfig(keep_rotation=0, nudge_rotation=0, aligned_rotation=0,
                                                    edge_rotation=1.0))
    rng = np.random.default_rng(0)
    for k in range(len(inst.items)):
        assert all(rotations.draw(k, 0.0, rng) in rotations.edges[k] for _ in range(10))


@pytest.mark.parametrize("side_ruin", [0.0, 1.0])   # neighbourhoods / whole sides of the box
def test_ruin_and_recreate_is_valid_and_never_worse(side_ruin):
    inst = load_instance(EXAMPLES / "pcb8.json")
    cfg = SearchConfig(side_ruin=side_ruin)
    rng = np.random.default_rng(0)
    cache = NFPCache(inst)
    rotations = RotationProposal(inst, cfg)
    layout = construct(inst, cache, rotations.draw, rng)
    area = layout_cost(inst, layout)
    accepted = 0
    for _ in range(40):
        step = ruin_and_recreate(inst, cache, rotations, layout, area, cfg, rng)
        if step is None:
            continue
        layout, new_area = step
        assert new_area <= area * (1 + 1e-12)
        assert abs(new_area - layout_cost(inst, layout)) <= 1e-9 * new_area
        assert layout_problems(inst, layout) == []
        area, accepted = new_area, accepted + 1
    assert accepted > 0


def test_a_ruin_move_keeps_the_least_cost_of_ruin_draws():
    """ruin_draws ruin-and-recreate moves from the same layout, the least cost of those not
    worse kept: as the same draws made one by one."""
    inst = load_instance(EXAMPLES / "pcb8.json")
    cfg = SearchConfig(ruin_rate=1.0, ruin_draws=3)
    cache = NFPCache(inst)
    layout = construct(inst, cache, RotationProposal(inst, cfg).draw, np.random.default_rng(0))
    cost = layout_cost(inst, layout)
    for seed in range(6):   # each from the same rotation proposals' state (they remember angles drawn)
        name, best = heuristic_move(inst, cache, RotationProposal(inst, cfg), layout, cost, cfg,
                                    np.random.default_rng(seed))
        rng, rotations = np.random.default_rng(seed), RotationProposal(inst, cfg)
        rng.random()   # the move's kind
        made = [ruin_and_recreate(inst, cache, rotations, layout, cost, cfg, rng) for _ in range(3)]
        costs = [m[1] for m in made if m is not None]
        assert name == "ruin_and_recreate"
        assert (best is None) == (not costs)
        if best is not None:
            assert best[1] == min(costs) and layout_problems(inst, best[0]) == []


def test_whole_layout_turns_to_its_minimum_rectangle():
    from hybridnest.layout import Layout, best_whole_rotation, occupancy

    rect = [[0, 0], [40, 0], [40, 10], [0, 10]]
    inst = load_instance({"items": [{"outline": rect, "quantity": 2}]})
    # two boards side by side, the pair turned by 30 degrees as a whole
    lay = Layout(np.array([30.0, 30.0]), rotate(np.array([[0.0, 0.0], [0.0, 10.0]]), 30.0))
    turned = best_whole_rotation(inst, lay)
    assert occupancy(inst, lay) < 0.6
    assert occupancy(inst, turned) > 0.999


@pytest.mark.parametrize("final_share, constructs", [(0.0, True), (1.0, False)])
def test_final_phase_starts_every_episode_from_the_best(monkeypatch, final_share, constructs):
    import hybridnest.search.driver as driver

    inst = load_instance(EXAMPLES / "pcb4.json")
    cfg = SearchConfig(final_share=final_share, elite_rate=0.0, episode_patience=5, compress_share=0.0,
                       lattice_starts=0.0)   # every fresh start a construction
    warm = construct(inst, NFPCache(inst), RotationProposal(inst, cfg).draw, np.random.default_rng(1))
    built = []
    real = driver.construct
    monkeypatch.setattr(driver, "construct", lambda *a: built.append(1) or real(*a))
    res = driver.run_worker(inst, seed=0, worker=0, budget_s=None, moves=100, cfg=cfg, warm=warm)
    assert res.episodes >= 5   # each ends after 5 moves without a new best
    assert bool(built) == constructs   # elite_rate 0: only the final phase keeps episodes on the best
    assert res.occupancy >= inst.total_area / layout_cost(inst, warm) * (1 - 1e-12)


@pytest.mark.parametrize("quantity, lattices", [(3, False), (4, True)])
def test_lattice_starts_only_where_an_item_has_lattice_copies(monkeypatch, quantity, lattices):
    """At 1-3 copies a lattice start's rows of pairs outlive the search (search/driver.py)."""
    import hybridnest.search.driver as driver

    ell = [[0, 0], [30, 0], [30, 8], [8, 8], [8, 20], [0, 20]]
    inst = load_instance({"items": [{"outline": ell, "quantity": quantity},
                                    {"outline": [[0, 0], [12, 0], [12, 7], [0, 7]], "quantity": 2}]})
    laid = []
    real = driver.lattice_layout
    monkeypatch.setattr(driver, "lattice_layout", lambda *a: laid.append(1) or real(*a))
    cfg = SearchConfig(lattice_starts=1.0, elite_rate=0.0, episode_patience=5, compress_share=0.0)
    res = driver.run_worker(inst, seed=0, worker=0, budget_s=None, moves=100, cfg=cfg)
    assert res.episodes >= 2 and bool(laid) == lattices
    assert not layout_problems(inst, res.layout)


@pytest.mark.parametrize("copies, capped", [(16, False), (17, True)])
def test_plain_greedy_starts_are_kept_from_strips_above_greedy_copies(monkeypatch, copies, capped):
    """On kits of more than greedy_copies copies the plain greedy pays for a box longer than
    greedy_aspect : 1 as for that box; at fewer a long box can be the best one (search/driver.py)."""
    import hybridnest.search.driver as driver

    inst = load_instance({"items": [{"outline": [[0, 0], [10, 0], [10, 7], [0, 7]], "quantity": copies}]})
    aims = []
    real = driver.construct
    monkeypatch.setattr(driver, "construct", lambda inst, cache, draw, rng, aspect=None, stop=None:
                        aims.append(aspect) or real(inst, cache, draw, rng, aspect, stop))
    cfg = SearchConfig(aspect_starts=0.0, lattice_starts=0.0, elite_rate=0.0, episode_patience=5,
                       compress_share=0.0)
    res = driver.run_worker(inst, seed=0, worker=0, budget_s=None, moves=60, cfg=cfg)
    assert aims and set(aims) == {(1.0, cfg.greedy_aspect) if capped else None}
    assert not layout_problems(inst, res.layout)


@pytest.mark.parametrize("stop_at", [1, 3, 20])
def test_a_worker_told_to_stop_stops_for_good(stop_at):
    """A stop is final, also where the next poll would say go on (a construction cut short by
    the deadline once handed the loop an episode of None)."""
    import hybridnest.search.driver as driver

    polls = []

    def should_stop() -> bool:   # only the stop_at-th poll says stop (and, lest a regression hang, the 200th)
        polls.append(1)
        return len(polls) in (stop_at, 200)

    inst = load_instance(EXAMPLES / "pcb4.json")
    res = driver.run_worker(inst, 0, 0, None, None, SearchConfig(), hooks=driver.Hooks(should_stop=should_stop))
    assert len(polls) == stop_at
    assert res.layout is not None and layout_problems(inst, res.layout) == []


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.1, 0.9), min_size=1, max_size=12), st.integers(1, 5), st.integers(0, 2**32 - 1))
def test_an_elite_tournament_takes_the_best_of_its_uniform_draws(occupancies, draws, seed):
    buffer = EliteBuffer(min_size=len(occupancies))
    for k, occ in enumerate(occupancies):   # distinct layouts (a copy at x = k)
        buffer.add(occ, Layout(np.zeros(1), np.array([[float(k), 0.0]])))
    ranked = buffer.entries()
    picks = np.random.default_rng(seed).integers(len(ranked), size=draws)
    chosen = buffer.sample(np.random.default_rng(seed), draws)
    assert chosen.translation[0, 0] == ranked[int(picks.min())][1].translation[0, 0]   # the best of the draws
    if draws == 1:   # the seed's uniform draw, with the random stream it always took
        assert int(picks[0]) == int(np.random.default_rng(seed).integers(len(ranked)))


def test_constructive_starts_keep_the_box_shape():
    # 20 copies: the least-area greedy alone grows a strip (a copy at the short end enlarges the
    # box least); aimed at aspect a it stays near a : 1, kept to aspects (1, a) no longer; all valid
    tri = [[0, 0], [10, 0], [7, 4], [2, 6]]
    inst = load_instance({"items": [{"outline": [[0, 0], [10, 0], [10, 7], [0, 7]], "quantity": 12},
                                    {"outline": tri, "quantity": 8}]})
    cache, rotations = NFPCache(inst), RotationProposal(inst, SearchConfig())

    def ratio(aspect, seed):
        layout = construct(inst, cache, rotations.draw, np.random.default_rng(seed), aspect)
        assert not layout_problems(inst, layout)
        x0, y0, x1, y1 = bounding_box(inst, layout)
        return max(x1 - x0, y1 - y0) / min(x1 - x0, y1 - y0)

    assert ratio(None, 1) > 4
    for seed in (1, 2):   # within 15 % of the aim
        assert ratio((1.0, 2.0), seed) < 2.3
        assert ratio((1.0, 1.0), seed) < 1.15
        assert 1.7 < ratio((2.0, 2.0), seed) < 2.3


@pytest.mark.parametrize("name", ["pcb8", "holes", "quantities-spacing", "rot90"])
def test_shelf_layout_is_valid_without_nfps(name):
    """The deadline's fallback: valid (spacing, rotations), in strip mode too."""
    from hybridnest.lattice import shelf_layout
    from hybridnest.instance import with_panel
    from hybridnest.panel import Panel

    inst = load_instance(EXAMPLES / f"{name}.json")
    for kit in (inst, with_panel(inst, Panel(height=2 * inst.length_scale / len(inst.copies) ** 0.5))):
        layout = shelf_layout(kit)
        assert layout is not None and not layout_problems(kit, layout)
        assert all(r in kit.allowed_rotations(k) for k, r in zip(kit.copies, layout.rotation))


def test_lattice_rows_of_many_copies():
    """Rows of boxes along the items' own axes, for 20 copies of a board plus 6 round ones:
    valid, at the row width of least cost far tighter than the greedy."""
    from hybridnest.lattice import box_cell, lattice_layout

    board = [[0, 0], [50, 0], [50, 30], [0, 30]]
    disc = [[15 + 15 * np.cos(t), 15 + 15 * np.sin(t)] for t in np.linspace(0, 2 * np.pi, 32, endpoint=False)]
    inst = load_instance({"spacing": 2.0, "items": [{"outline": rotate(np.array(board, float), 30.0).tolist(),
                                                     "quantity": 20}, {"outline": disc, "quantity": 6}]})
    rotations = RotationProposal(inst, SearchConfig())
    best = lattice_layout(inst, [[box_cell(inst, k, r) for r in rotations.aligned[k][:2]] for k in range(2)])
    assert not layout_problems(inst, best) and inst.total_area / layout_cost(inst, best) > 0.88
    greedy = construct(inst, NFPCache(inst), rotations.draw, np.random.default_rng(0))
    assert inst.total_area / layout_cost(inst, greedy) < 0.8


def test_windowed_moves_place_within_their_window_and_match_the_exact_move_when_it_covers_all():
    l_board = [[0, 0], [9, 0], [9, 4], [4, 4], [4, 7], [0, 7]]
    inst = load_instance({"spacing": 1.0, "items": [{"outline": l_board, "quantity": 30},
                                                  {"outline": [[0, 0], [5, 0], [5, 5], [0, 5]], "quantity": 20}]})
    cfg = SearchConfig()
    cache, rotations, rng = NFPCache(inst), RotationProposal(inst, cfg), np.random.default_rng(4)
    layout = construct(inst, cache, rotations.draw, rng)
    boxes = copy_boxes(inst, layout)
    for c in range(0, 50, 7):
        rot = rotations.draw(inst.copies[c], float(layout.rotation[c]), rng)
        window = move_window(inst, boxes, c, rot, cfg, rng)
        assert window is not None   # 50 copies > window_above
        p = best_placement(inst, cache, layout, c, rot, rng, window=window)
        if p is not None:
            assert (p.translation >= window[:2] - 1e-9).all() and (p.translation <= window[2:] + 1e-9).all()
            assert placement_problem(inst, layout, c, rot, p.translation) is None
        everywhere = np.array([-1e3, -1e3, 1e3, 1e3])
        exact = best_placement(inst, cache, layout, c, rot, np.random.default_rng(0))
        wide = best_placement(inst, cache, layout, c, rot, np.random.default_rng(0), window=everywhere)
        assert abs(wide.cost - exact.cost) <= 1e-9 * exact.cost
    cost = layout_cost(inst, layout)
    for _ in range(30):
        step = relocate(inst, cache, rotations, layout, cost, cfg, rng) or \
            ruin_and_recreate(inst, cache, rotations, layout, cost, cfg, rng)
        if step is not None:
            layout, cost = step
            assert layout_problems(inst, layout) == []
            assert abs(cost - layout_cost(inst, layout)) <= 1e-9 * cost


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(3, 12), min_size=1, max_size=4), st.integers(0, 10**6))
def test_placement_candidates_are_the_vertices_and_where_the_boxes_line_up(sizes, seed):
    """best_placement's candidates on the rings' edges: every vertex, then (x low, x high, y low,
    y high, each ring's edges in order) the inner points where the moving box's side lines up
    with the others' box, as a plain loop over the edges finds them."""
    rng = np.random.default_rng(seed)
    rings = [np.round(rng.random((n, 2)) * 20, 1) for n in sizes]   # repeated coordinates: edges along an axis
    box, others = np.array([-2.0, -1.0, 3.0, 2.5]), np.round(rng.random(4) * 20, 1)
    expected = [p for r in rings for p in r]
    for axis, side in ((0, 0), (0, 2), (1, 1), (1, 3)):
        target = others[side] - box[side]
        for r in rings:
            for a, b in zip(r, np.roll(r, -1, axis=0)):
                if b[axis] != a[axis] and 0 < (s := (target - a[axis]) / (b[axis] - a[axis])) < 1:
                    expected.append(a + s * (b - a))
    assert np.array_equal(_candidates(rings, box, others), np.array(expected))
