"""Strip exploration (hybridnest/search/strip.py): a trajectory that only ever hands out valid
layouts of shrinking length, and pools its failed separations to restart from."""

import numpy as np

from hybridnest import load_instance
from hybridnest.construct import construct
from hybridnest.geometry import diameter
from hybridnest.layout import Layout, copy_boxes, layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.verify import layout_problems
from hybridnest.search.config import SearchConfig
from hybridnest.search.proposals import RotationProposal
from hybridnest.search.strip import SHRINK_DOUBLINGS, SHRINK_STEP, StripExplorer, explore_strip

from conftest import EXAMPLES


def test_the_explorer_shrinks_the_strip_and_pools_its_failures():
    kit = load_instance(EXAMPLES / "pcb8.json")
    height = 1.5 * max(diameter(it.outline) for it in kit.items)
    inst = load_instance({"items": [{"id": it.id, "outline": it.outline.tolist(), "quantity": it.quantity}
                                    for it in kit.items], "panel": {"height": height}})
    rng = np.random.default_rng(0)
    cache, rotations = NFPCache(inst), RotationProposal(inst, SearchConfig())
    layout = construct(inst, cache, rotations.draw, rng)
    cost = layout_cost(inst, layout)
    ex = StripExplorer.starting(inst, layout, cost)
    length, found = ex.length, 0
    for _ in range(12):
        pooled, doubled = len(ex.pool), ex.shrink and ex.streak > 0
        step, moves = explore_strip(inst, cache, rotations, ex, rng, lambda: False)
        assert moves > 0
        if step is None and doubled:   # a doubled cut failed: back to the last feasible layout
            assert len(ex.pool) == pooled and ex.shrink and ex.length == ex.feasible_length
            continue
        if step is None:   # failed: the layout of least overlap joined the pool
            assert len(ex.pool) == pooled + 1 and not ex.shrink
            continue
        layout, new_cost = step
        assert layout_problems(inst, layout) == []
        assert new_cost < cost and abs(new_cost - layout_cost(inst, layout)) <= 1e-9 * cost
        boxes = copy_boxes(inst, layout)
        assert boxes[:, 2].max() - boxes[:, 0].min() <= ex.length * (1 + 1e-9)
        assert ex.pool == [] and ex.shrink
        cost, found = new_cost, found + 1
    assert found >= 1   # a constructive layout has slack
    assert ex.length <= length * (1 - SHRINK_STEP) * (1 + 1e-12)


def test_in_the_compression_phase_a_failure_goes_back_to_the_last_feasible_layout():
    inst = load_instance({"items": [{"outline": [[0, 0], [10, 0], [10, 10], [0, 10]], "quantity": 3}],
                          "panel": {"height": 10}})
    rng = np.random.default_rng(1)
    cache, rotations = NFPCache(inst), RotationProposal(inst, SearchConfig())
    tight = construct(inst, cache, rotations.draw, rng)   # three squares in a row: nothing to take out
    ex = StripExplorer.starting(inst, tight, layout_cost(inst, tight))
    step, moves = explore_strip(inst, cache, rotations, ex, rng, lambda: False, rounds=3, step=0.01,
                                disrupt=False)
    assert step is None and moves > 0
    assert ex.pool == [] and ex.shrink and ex.length == ex.feasible_length
    assert np.array_equal(ex.layout.translation, tight.translation)


def test_successes_in_a_row_double_the_cut_and_a_doubled_cut_that_fails_is_taken_back():
    inst = load_instance({"items": [{"outline": [[0, 0], [10, 0], [10, 10], [0, 10]], "quantity": 3}],
                          "panel": {"height": 10}})
    rng = np.random.default_rng(2)
    cache, rotations = NFPCache(inst), RotationProposal(inst, SearchConfig())
    sparse = Layout(np.zeros(3), np.array([[0.0, 0.0], [30.0, 0.0], [60.0, 0.0]]))   # 30 of 70 filled
    ex = StripExplorer.starting(inst, sparse, layout_cost(inst, sparse))
    for k in range(SHRINK_DOUBLINGS + 2):
        before = ex.length
        step, _ = explore_strip(inst, cache, rotations, ex, rng, lambda: False)
        assert step is not None and layout_problems(inst, step[0]) == []
        assert abs(ex.length - before * (1 - SHRINK_STEP * 2 ** min(k, SHRINK_DOUBLINGS))) <= 1e-9 * before
    tight = construct(inst, cache, rotations.draw, rng)   # three squares in a row: nothing to take out
    ex = StripExplorer.starting(inst, tight, layout_cost(inst, tight))
    ex.streak = 3
    step, _ = explore_strip(inst, cache, rotations, ex, rng, lambda: False, rounds=3)
    assert step is None and ex.streak == 0
    assert ex.pool == [] and ex.shrink and ex.length == ex.feasible_length
