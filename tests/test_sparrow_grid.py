"""The Sparrow-grid baseline's plan fits its budget (the runs themselves need spyrrow: test_bench.py)."""

import math

import pytest

from hybridnest.sparrow_grid import COARSE_HEIGHTS, MIN_RUN_S, RUN_OVERHEAD_S, plan


@pytest.mark.parametrize("share_s", [1.0, 1.5, 5.0, 13.0, 29.7, 150.0])
@pytest.mark.parametrize("cores", [1, 2, 4])
@pytest.mark.parametrize("overhead_s", [RUN_OVERHEAD_S, 1.7])
def test_plan_fits_the_share(share_s, cores, overhead_s):
    seconds = plan(COARSE_HEIGHTS, cores, share_s, overhead_s)
    rounds = seconds[::cores]   # a round's runs take the same seconds
    assert 1 <= len(seconds) <= COARSE_HEIGHTS and min(seconds) >= MIN_RUN_S
    assert all(seconds[k] == rounds[k // cores] for k in range(len(seconds)))
    assert max(rounds) - min(rounds) <= 1
    used = sum(rounds) + len(rounds) * overhead_s
    if share_s >= MIN_RUN_S + overhead_s:   # else one shortest round, the least there is
        assert share_s - 1 < used <= share_s


def test_plan_runs_the_whole_grid_when_there_is_time():
    assert plan(COARSE_HEIGHTS, 2, 30.0) == [5] * 6 + [4] * 6                  # 60 s: 30 s of 30
    assert plan(COARSE_HEIGHTS, 2, 5.0) == [1] * 6                             # 10 s: the rounds that fit
    assert len(plan(COARSE_HEIGHTS, 2, 100.0)) == COARSE_HEIGHTS
    assert math.ceil(len(plan(5, 2, 100.0)) / 2) == 3                          # a last round of one run
