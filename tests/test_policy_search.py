"""The policy as a proposal distribution inside the search: batching, modes, config, auto."""

import json

import numpy as np
import pytest
import torch

from conftest import EXAMPLES
from hybridnest import load_instance, solve
from hybridnest.api import resolve_policy
from hybridnest.construct import construct
from hybridnest.nfp_cache import NFPCache
from hybridnest.layout import layout_cost
from hybridnest.policy.actor_critic import ActorCritic, observation_batch, save_policy
from hybridnest.search.config import SearchConfig
from hybridnest.search.policy_proposals import PolicyProposer, shipped_checkpoint


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("ckpt") / "untrained.pt"
    save_policy(ActorCritic(), path)
    return path


def test_batched_inference_matches_one_by_one(checkpoint):
    inst = load_instance(EXAMPLES / "pcb4.json")
    cache = NFPCache(inst)
    rng = np.random.default_rng(0)
    allowed = [inst.allowed_rotations(k) for k in range(len(inst.items))]
    layouts = [construct(inst, cache, lambda k, _c, r: float(allowed[k][r.integers(len(allowed[k]))]), rng)
               for _ in range(5)]
    prop = PolicyProposer(inst, checkpoint, SearchConfig(), seed=0)
    progress, best = [0.1 * k for k in range(5)], [0.5 + 0.01 * k for k in range(5)]
    _, _, batched = prop.stage1_logits(layouts, progress, best)
    for k in range(5):
        _, _, alone = prop.stage1_logits([layouts[k]], [progress[k]], [best[k]])
        assert torch.allclose(batched.item_logits[k], alone.item_logits[0], atol=1e-4)
        assert torch.allclose(batched.rotation_logits[k], alone.rotation_logits[0], atol=1e-4)
    # and the same seed draws the same actions, batched
    a = PolicyProposer(inst, checkpoint, SearchConfig(), seed=3).propose(cache, layouts, progress, best,
                                                                         np.random.default_rng(1))
    b = PolicyProposer(inst, checkpoint, SearchConfig(), seed=3).propose(cache, layouts, progress, best,
                                                                         np.random.default_rng(1))
    assert [(c, r) for c, r, _ in a] == [(c, r) for c, r, _ in b]


def test_the_rotation_head_proposes_only_the_rotations_the_search_allows(checkpoint):
    # boards turn by quarter turns only (SearchConfig.quarter_turns): an untrained head's 720
    # bins are masked to the 4 that reach one of them (pcb4's round board turns freely)
    from hybridnest.search.proposals import RotationProposal

    inst = load_instance(EXAMPLES / "pcb4.json")
    cache = NFPCache(inst)
    rotations = RotationProposal(inst, SearchConfig())
    assert sorted(len(a) for a in rotations.allowed) == [4, 4, 4, 720]
    rng = np.random.default_rng(0)
    layouts = [construct(inst, cache, rotations.draw, rng) for _ in range(4)]
    prop = PolicyProposer(inst, checkpoint, SearchConfig(), seed=0, allowed=rotations.allowed)
    for _ in range(5):
        for c, rot, _ in prop.propose(cache, layouts, [0.5] * 4, [0.7] * 4, rng):
            assert np.min(np.abs((rotations.allowed[inst.copies[c]] - rot + 180) % 360 - 180)) < 1e-9


def test_inference_server_serves_the_same_actions(checkpoint):
    inst = load_instance(EXAMPLES / "holes.json")
    cfg = {"policy_stage2": "policy", "policy_episodes": 4, "policy_mix": 1.0}
    local = solve(inst, moves=24, workers=1, seed=1, config={**cfg, "policy_server": "off"}, policy=str(checkpoint))
    served = solve(inst, moves=24, workers=1, seed=1, config={**cfg, "policy_server": "on"}, policy=str(checkpoint))
    assert served.problems() == [] and served.placements == local.placements
    # two workers share one server and both finish
    both = solve(inst, moves=12, workers=2, seed=1, config={**cfg, "policy_server": "on"}, policy=str(checkpoint))
    assert both.problems() == [] and both.stats["moves"] == 24


def test_the_parent_does_not_import_torch_to_learn_there_is_no_gpu():
    # importing torch in the parent only to ask for CUDA delayed every worker's start by 2 s
    import subprocess
    import sys

    code = ("import sys; from hybridnest.search.config import SearchConfig; "
            "from hybridnest.search.workers import _torch_has_gpu_build, _wants_server; "
            "wants = _wants_server(SearchConfig(policy='p.pt')); "
            "print(_torch_has_gpu_build(), wants, 'torch' in sys.modules)")
    gpu_build, wants, imported = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                                check=True).stdout.split()
    assert wants == str(gpu_build == "True" and torch.cuda.is_available())
    assert imported == gpu_build   # torch is imported only where it was built for a GPU


@pytest.mark.parametrize("stage2, accept", [("exact", "improve"), ("policy", "always")])
def test_policy_guided_solve_is_valid_and_deterministic(checkpoint, stage2, accept):
    inst = load_instance(EXAMPLES / "holes.json")
    cfg = {"policy_stage2": stage2, "policy_accept": accept, "policy_episodes": 4, "policy_mix": 0.7}
    a = solve(inst, moves=40, workers=1, seed=2, config=cfg, policy=str(checkpoint))
    b = solve(inst, moves=40, workers=1, seed=2, config=cfg, policy=str(checkpoint))
    assert a.problems() == [] and a.stats["policy"] == str(checkpoint)
    assert a.occupancy == b.occupancy and a.placements == b.placements


def test_config_round_trip_and_validation(tmp_path):
    cfg = SearchConfig(policy_episodes=8, policy_mix=0.25, policy_stage2="policy", policy_temperature=0.7)
    assert SearchConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    for bad in ({"policy_stage2": "x"}, {"policy_accept": "x"}, {"policy_mix": 2}, {"final_share": 1.5},
                {"greedy_aspect": 0.5}, {"compress_moves": -1}, {"nope": 1}, {"pose_rotations": "3"},
                {"episode_patience": 1.5}, {"compress_ratio": True}, {"policy": 3}):
        with pytest.raises(ValueError):
            SearchConfig.from_dict(bad)


def test_auto_uses_a_shipped_checkpoint_only_when_it_helps():
    inst = load_instance(EXAMPLES / "pcb4.json")
    path = shipped_checkpoint(inst)
    if path is not None:
        assert path.exists()
    assert solve(inst, moves=5, workers=1, policy="none").stats["policy"] is None
    # "shipped" takes the tier's checkpoint whether or not auto would
    shipped = shipped_checkpoint(inst, only_if_better=False)
    if shipped is not None:
        assert resolve_policy(inst, "shipped") == str(shipped)
        assert path is None or path == shipped


def test_shipped_checkpoints_load_and_act():
    from hybridnest.search.policy_proposals import CHECKPOINT_DIR

    shipped = sorted(CHECKPOINT_DIR.glob("p[48].pt"))
    if not shipped:
        pytest.skip("no shipped checkpoint")
    inst = load_instance(EXAMPLES / "pcb4.json")
    for path in shipped:
        record = json.loads(path.with_suffix(".json").read_text())
        assert record["tier"] == path.stem and path.stat().st_size < 20e6
        sol = solve(inst, moves=24, workers=1, policy=str(path), config={"policy_episodes": 4, "policy_mix": 1.0})
        assert sol.problems() == [] and sol.stats["policy"] == str(path)


def test_the_prior_scores_every_allowed_rotation_and_ranks_the_heuristics_draws(checkpoint):
    from hybridnest.search.policy_proposals import PriorReading
    from hybridnest.layout import copy_boxes
    from hybridnest.search.proposals import RotationProposal, draw_move, pick_copy

    inst = load_instance(EXAMPLES / "pcb4.json")
    cfg = SearchConfig(prior_rotations=40, prior_copies=40)
    rotations = RotationProposal(inst, cfg)
    layout = construct(inst, NFPCache(inst), rotations.draw, np.random.default_rng(0))
    reading = PolicyProposer(inst, checkpoint, cfg, seed=0, allowed=rotations.allowed).prior(layout, 0.0, 0.6)
    assert reading.copy_score.shape == (len(inst.copies),) and abs(np.logaddexp.reduce(reading.copy_score)) < 1e-6
    for k, allowed in enumerate(rotations.allowed):
        scores = np.array([reading.rotation_score[k][float(a)] for a in allowed])
        assert np.all(scores <= 1e-9)
        if len(allowed) == 720:   # the round board: every relative bin reaches one allowed angle
            assert abs(np.logaddexp.reduce(scores)) < 1e-4
        copies = [c for c, item in enumerate(inst.copies) if item == k]
        if len(copies) == 1:   # a copy of its own: the item's pooled scores are the copy's
            assert reading.move_score[copies[0]] == pytest.approx(reading.rotation_score[k])
    # the mix's uniform branches take the best-scored of their draws: a board whose prior prefers
    # one quarter turn takes it in a start (no current rotation) ...
    board = next(k for k, a in enumerate(rotations.allowed) if len(a) == 4)
    favourite = float(rotations.allowed[board][1])
    scores = [{float(a): float(a == favourite) for a in allowed} for allowed in rotations.allowed]
    rotations.prior = PriorReading(np.arange(len(inst.copies), dtype=float), [scores[k] for k in inst.copies],
                                   scores)
    rotations.used[board] = []
    rng = np.random.default_rng(1)
    assert all(rotations.draw(board, None, rng) == favourite for _ in range(20))
    assert rotations.used[board] == [favourite]
    # ... while keeping the current rotation stays the heuristic's
    current = float(rotations.allowed[board][0])
    assert current in [rotations.draw(board, current, rng) for _ in range(20)]
    assert all(pick_copy(inst, layout, cfg, rng, prior=rotations.prior) == len(inst.copies) - 1 for _ in range(20))
    # a relocation ranked whole takes the move both heads score best, among the heuristic's draws
    copy = next(c for c, k in enumerate(inst.copies) if k == board)
    rotations.prior = None
    moves = [{a: (1.0 if c == copy and a == favourite else 0.0) for a in scores[k]} for c, k in enumerate(inst.copies)]
    reading = PriorReading(np.zeros(len(inst.copies)), moves, scores)
    boxes = copy_boxes(inst, layout)
    assert reading.best_move([(copy, current), (copy, favourite), (0, favourite)], rng) == 1
    for _ in range(5):
        assert draw_move(inst, rotations, layout, SearchConfig(prior_moves=200), rng, boxes, reading) == (copy, favourite)
    # with a temperature, the heuristic's draws are resampled by the scores' weights: e (score 1
    # against 0) at temperature 1, about 1 at a high one
    for temperature, odds in ((1.0, np.e), (100.0, 1.0)):
        reading.temperature = temperature
        picks = np.array([reading.best_move([(copy, current), (copy, favourite)], rng) for _ in range(4000)])
        assert picks.mean() / (1 - picks.mean()) == pytest.approx(odds, rel=0.15)


def test_a_solve_ranked_by_the_prior_is_valid_deterministic_and_differs_from_the_heuristic(checkpoint):
    inst = load_instance(EXAMPLES / "holes.json")
    cfg = {"policy_mix": 0.0, "prior_rotations": 3, "prior_copies": 2, "prior_moves": 3, "prior_elites": 3,
           "prior_every": 10,
           "episode_patience": 10}   # short episodes: restarts from the elites the critic picks
    a = solve(inst, moves=60, workers=1, seed=2, config=cfg, policy=str(checkpoint))
    b = solve(inst, moves=60, workers=1, seed=2, config=cfg, policy=str(checkpoint))
    alone = solve(inst, moves=60, workers=1, seed=2, policy="none")
    assert a.problems() == [] and a.placements == b.placements
    assert a.placements != alone.placements
    # the critic's pick among starts is the layout it values most, one by one or batched
    cache = NFPCache(inst)
    rng = np.random.default_rng(0)
    prop = PolicyProposer(inst, checkpoint, SearchConfig(), seed=0)
    allowed = [inst.allowed_rotations(k) for k in range(len(inst.items))]
    starts = [construct(inst, cache, lambda k, _c, r: float(allowed[k][r.integers(len(allowed[k]))]), rng)
              for _ in range(4)]
    assert [prop.best_start([lay]) for lay in starts] == [0] * 4 and prop.critic_fits
    values = []
    for lay in starts:
        ob = observation_batch([prop.view.observe(lay, 0.0, inst.total_area / layout_cost(inst, lay))])
        with torch.no_grad():
            h = prop.model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
            values.append(float(prop.model.value(h, ob["mask"], ob["scalars"])))
    assert prop.best_start(starts) == int(np.argmax(values))
    for bad in ({"prior_rotations": 0}, {"prior_moves": 0}, {"prior_elites": 0}, {"prior_every": 0},
                {"prior_temperature": -1.0}, {"elite_tournament": 0}, {"prior_slices": 0}, {"compress_axis": "x"}):
        with pytest.raises(ValueError):
            SearchConfig.from_dict(bad)


def test_slices_chosen_by_the_head_or_by_the_axis_record_make_valid_deterministic_solves(checkpoint):
    """`prior_slices` takes the slice the head scores best among its draws (one pass: the same
    pick as scoring them one by one); `compress_axis` "bandit" draws the axis from the
    episode's record. Both solve validly, repeatably, and differ from the uniform draw."""
    from hybridnest.search.separator import draw_slice

    inst = load_instance(EXAMPLES / "pcb8.json")
    alone = solve(inst, moves=400, workers=1, seed=1, policy="none")
    for cfg, policy in (({"prior_slices": 4}, str(checkpoint)), ({"compress_axis": "bandit"}, "none")):
        a = solve(inst, moves=400, workers=1, seed=1, config=cfg, policy=policy)
        b = solve(inst, moves=400, workers=1, seed=1, config=cfg, policy=policy)
        assert a.problems() == [] and a.placements == b.placements != alone.placements
    prop = PolicyProposer(inst, checkpoint, SearchConfig(), seed=0)
    rng = np.random.default_rng(0)
    layout = construct(inst, NFPCache(inst), lambda k, _c, r: 0.0, rng)
    cuts = [draw_slice(inst, layout, rng) for _ in range(5)]
    alone_scores = []
    for cut in cuts:
        assert prop.best_slice(layout, [cut]) == 0
        ob = observation_batch([prop.view.observe(layout, 0.0, inst.total_area / layout_cost(inst, layout))])
        ob["slices"] = torch.from_numpy(prop.view.slice_features(layout, [cut]))[None]
        ob["slice_mask"] = torch.ones(1, 1, dtype=torch.bool)
        with torch.no_grad():
            alone_scores.append(float(prop.model.slice_scores(ob)["score"][0, 0]))
    assert prop.best_slice(layout, cuts) == int(np.argmax(alone_scores)) and prop.has_slices
