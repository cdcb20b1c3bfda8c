"""The L2I environment and the PoT actor-critic: shapes, log-probabilities, ∂F placements,
the max-reward, checkpoints, and a smoke training that resumes exactly."""

import csv

import numpy as np
import pytest
import torch

from conftest import EXAMPLES, star
from hybridnest import load_instance
from hybridnest.env import NFP_TOKENS, PATCH, ROTATION_BINS, KitSource, LayoutView, NestingEnv, VecEnv
from hybridnest.instance import Instance, Item
from hybridnest.verify import layout_problems
from hybridnest.policy.actor_critic import ActorCritic, boundary_batch, load_policy, observation_batch, save_policy
from hybridnest.policy.ppo import Args, train
from hybridnest.search.teacher import heuristic_samples

torch.set_num_threads(1)


def star_kit(n: int, seed: int) -> Instance:
    """n star polygons with different vertex counts (5 .. 40)."""
    return Instance(f"stars{n}-{seed}", tuple(Item(f"s{k}", star(5 + (7 * k + seed) % 36, seed * 10 + k))
                                               for k in range(n)))


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return ActorCritic().eval()


def test_shapes_for_2_to_8_polygons(model):
    envs = [NestingEnv(10) for _ in range(3)]
    obs = [e.reset(star_kit(n, n), n) for e, n in zip(envs, (2, 5, 8))]
    ob = observation_batch(obs)
    assert ob["contours"].shape[:2] == (3, 8) and ob["mask"].sum(1).tolist() == [2, 5, 8]
    with torch.no_grad():
        h = model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
        s1 = model.stage1(h, ob["mask"])
        v = model.value(h, ob["mask"], ob["scalars"])
    assert h.shape == (3, 8, model.cfg.embed_dim) and v.shape == (3,)
    assert s1.item_logits.shape == (3, 8) and s1.rotation_logits.shape == (3, 8, model.cfg.rotation_bins)
    # padded polygons can never be chosen
    assert torch.all(torch.softmax(s1.item_logits, -1)[0, 2:] == 0)
    bounds = [e.boundary(0, 5) for e in envs]
    bb = boundary_batch(bounds)
    with torch.no_grad():
        place = model.stage2(h, ob["mask"], torch.zeros(3, dtype=torch.long), torch.full((3,), 5), **bb)
    assert place.shape == (3, NFP_TOKENS * model.cfg.subregions)
    probs = torch.softmax(place, -1).view(3, NFP_TOKENS, PATCH)
    assert torch.all(probs[~bb["nfp_valid"]] == 0)


def test_log_prob_is_the_sum_of_the_three_heads(model):
    env = NestingEnv(10)
    ob = observation_batch([env.reset(star_kit(4, 1), 0)])
    bb = boundary_batch([env.boundary(2, 100)])
    batch = {**ob, **bb, "item": torch.tensor([2]), "rotation": torch.tensor([100]), "place": torch.tensor([7])}
    with torch.no_grad():
        out = model.evaluate(batch)
        h = model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
        s1 = model.stage1(h, ob["mask"])
        pl = model.stage2(h, ob["mask"], batch["item"], batch["rotation"], **bb)
    manual = (torch.log_softmax(s1.item_logits, -1)[0, 2] + torch.log_softmax(s1.rotation_logits[0, 2], -1)[100]
              + torch.log_softmax(pl[0], -1)[7])
    assert torch.allclose(out["logp"], out["logp_item"] + out["logp_rot"] + out["logp_place"])
    assert torch.allclose(out["logp"][0], manual, atol=1e-5)


@pytest.mark.parametrize("kit", ["pcb4", "holes", "land4"])
def test_stage2_points_are_collision_free_touching_placements(kit):
    inst = load_instance(EXAMPLES / f"{kit}.json")
    env = NestingEnv(40)
    env.reset(inst, 3)
    rng = np.random.default_rng(0)
    moved = 0
    for _ in range(40):
        c, k = int(rng.integers(len(inst.copies))), int(rng.integers(720))
        b = env.boundary(c, k)
        valid_points = np.flatnonzero(np.repeat(b.valid, PATCH))
        before = env.layout.copy()
        env.place(int(rng.choice(valid_points)))
        assert not layout_problems(inst, env.layout)
        moved += not np.array_equal(before.translation, env.layout.translation)
    assert moved >= 30   # the verifier rejects (and the env skips) only rare rounding cases


def test_max_reward_pays_only_new_peaks():
    env = NestingEnv(30)
    obs = env.reset(load_instance(EXAMPLES / "pcb4.json"), 1)
    start = best = obs.occupancy
    rng = np.random.default_rng(2)
    total, done = 0.0, False
    while not done:
        env.boundary(int(rng.integers(4)), int(rng.choice([360, 359, 361, 180, 540])))
        reward, done = env.place(int(rng.integers(NFP_TOKENS * PATCH)))
        occ = env.occupancy
        assert reward >= 0.0
        assert reward == pytest.approx(max(0.0, occ - best), abs=1e-15)
        best = max(best, occ)
        total += reward
    assert total == pytest.approx(best - start) and env.observe().scalars[1] == pytest.approx(best)


def test_vec_env_workers_match_in_process():
    kits = [star_kit(3, s) for s in range(4)]
    seeds = [[0, s] for s in range(4)]
    a, b = VecEnv(4, 1, 5), VecEnv(4, 2, 5)
    try:
        oa, ob = a.reset(kits, seeds), b.reset(kits, seeds)
        assert all(np.array_equal(x.contours, y.contours) for x, y in zip(oa, ob))
        acts = [(0, 10), (1, 300), (2, 359), (0, 0)]
        ba, bb = a.boundary(acts), b.boundary(acts)
        assert all(np.array_equal(x.points, y.points) for x, y in zip(ba, bb))
        ra, rb = a.place([3, 50, 7, 0]), b.place([3, 50, 7, 0])
        assert [r[0] for r in ra] == [r[0] for r in rb]
    finally:
        b.close()


def test_a_fresh_model_tells_the_polygons_apart(model):
    """The per-polygon representation keeps the PoT's differences between polygons (residual)
    and the item head's last hidden layer sees them (orthogonal init): with PyTorch's default
    init both shrank ~100x and the item head stayed uniform through training."""
    env = NestingEnv(10)
    ob = observation_batch([env.reset(star_kit(6, 3), 0)])
    with torch.no_grad():
        cls = model.pot(ob["contours"], ob["mask"])
        h = model.represent_polygons(ob["contours"], ob["mask"], ob["scalars"])
        features = model.item_head[:-1](h)
    spread = lambda t: float(t[0].std(dim=0).mean())  # across the polygons of the layout
    assert spread(h) >= 0.5 * spread(cls) and spread(features) >= 0.1 * spread(cls)


def test_configs_saved_before_the_residual_load_without_it():
    from hybridnest.policy.pot import ModelConfig

    old = ModelConfig().to_dict()
    del old["residual"]
    assert ModelConfig.from_dict(old).residual is False and ModelConfig.from_dict(ModelConfig().to_dict()).residual


def test_checkpoint_round_trip(model, tmp_path):
    env = NestingEnv(10)
    ob = observation_batch([env.reset(star_kit(3, 4), 0)])
    save_policy(model, tmp_path / "m.pt")
    loaded, _ = load_policy(tmp_path / "m.pt")
    loaded.eval()
    with torch.no_grad():
        a = model.stage1(model.represent_polygons(**ob), ob["mask"]).rotation_logits
        b = loaded.stage1(loaded.represent_polygons(**ob), ob["mask"]).rotation_logits
    assert torch.equal(a, b)


def test_smoke_training_resumes_exactly(tmp_path):
    # with the imitation prior kept as an auxiliary loss: a resumed run rebuilds the same samples
    args = Args(total_steps=3 * 2 * 6, num_envs=2, env_workers=1, episode_steps=6, warmup_steps=2,
                minibatch_size=4, update_epochs=2, adv_filter=0.0, imitation_samples=8, imitation_epochs=1,
                imitation_coef=0.5)
    kits = KitSource([load_instance(EXAMPLES / "pcb4.json"), star_kit(3, 9)])
    quiet = {"log": lambda _: None, "teacher": heuristic_samples}
    straight = train(args, kits, tmp_path / "a.pt", **quiet)
    train(args, kits, tmp_path / "b.pt", stop_after_updates=1, **quiet)
    assert torch.load(tmp_path / "b.pt", weights_only=False)["update"] == 1
    resumed = train(args, kits, tmp_path / "b.pt", resume=tmp_path / "b.pt", **quiet)
    sa = torch.load(straight, weights_only=False)["model"]
    sb = torch.load(resumed, weights_only=False)["model"]
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    rows = list(csv.DictReader(open(str(resumed) + ".csv")))
    assert [int(r["update"]) for r in rows] == [0, 1, 2]
    assert all(float(r["entropy_item"]) > 0 and float(r["env_steps_per_s"]) > 0 for r in rows)
    assert all(float(r["imitation_loss"]) > 0 for r in rows)
    model, ckpt = load_policy(resumed)
    assert ckpt["update"] == 3 and isinstance(model, ActorCritic)


def test_evaluation_scores_the_best_occupancy_reached(model):
    from hybridnest.policy.evaluate import evaluate

    kits = [load_instance(EXAMPLES / "pcb4.json"), star_kit(3, 2)]
    out = evaluate(model, kits, episodes=2, steps=4, env_workers=1)
    assert len(out["per_kit"]) == 2 and out["mean_best_occupancy"] >= out["start_occupancy"] - 1e-12
    assert out["mean_episode_gain"] >= 0.0   # an episode's peak is never below its start
    assert out["polygon_spread"] > 0.0       # a fresh model tells the polygons of a layout apart


def test_imitation_learns_the_heuristic_choices():
    from hybridnest.env import rotation_bin
    from hybridnest.policy.imitation import imitate, imitation_batch

    assert rotation_bin(10.0, 10.0) == 360 and rotation_bin(350.0, 10.0) == 400
    kits = KitSource([load_instance(EXAMPLES / "pcb4.json")])
    samples = heuristic_samples(kits, 24, seed=0, episode_moves=12)
    assert len(samples) == 24
    for s in samples:   # the target point is a real ∂F point of a real patch
        assert s["bound"].valid[s["place"] // PATCH]
    # the improving-only moves are some of the same trajectories' moves, in order
    def key(s):
        return s["item"], s["rotation"], s["place"], hash(s["obs"].contours.tobytes())

    improving = [key(s) for s in heuristic_samples(kits, 4, seed=0, episode_moves=12, improving_only=True)]
    moves = [key(s) for s in heuristic_samples(kits, 200, seed=0, episode_moves=12)]
    positions = [moves.index(k) for k in improving]   # ValueError: a move the run never made
    assert positions == sorted(positions) and positions[-1] > 3
    torch.manual_seed(0)
    model = ActorCritic()
    losses = imitate(model, imitation_batch(samples), epochs=6, lr=1e-3, minibatch=8, seed=0, log=lambda _: None)
    assert losses[-1] < losses[0]


def test_data_parallel_training_with_torchrun_on_cpu(tmp_path):
    import shutil
    import subprocess
    import sys

    if shutil.which("torchrun") is None:
        pytest.skip("torchrun is not on PATH")
    script = tmp_path / "run.py"
    script.write_text(
        "import sys\nfrom pathlib import Path\n"
        f"sys.path.insert(0, {str(EXAMPLES.parent)!r})\n"
        "from hybridnest import load_instance\nfrom hybridnest.env import KitSource\n"
        "from hybridnest.policy.ppo import Args, train\nfrom hybridnest.search.teacher import heuristic_samples\n"
        "args = Args(total_steps=24, num_envs=2, env_workers=1, episode_steps=6, warmup_steps=2,\n"
        "            minibatch_size=4, update_epochs=2, adv_filter=0.0, imitation_samples=6, imitation_coef=0.5)\n"
        f"train(args, KitSource([load_instance({str(EXAMPLES / 'pcb4.json')!r})]), Path({str(tmp_path / 'ck.pt')!r}),"
        " log=lambda _: None, teacher=heuristic_samples)\n")
    p = subprocess.run(["torchrun", "--standalone", "--nproc_per_node", "2", str(script)], capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert torch.load(tmp_path / "ck.pt", weights_only=False)["update"] == 2   # gloo all-reduce on CPU


def test_train_cli_runs_a_configured_tiny_training(tmp_path):
    import json
    import subprocess
    import sys

    def train_cli(*extra):
        return subprocess.run([sys.executable, "-m", "hybridnest", "train", "--instances", str(EXAMPLES / "pcb4.json"),
                               "--envs", "2", "--env-workers", "1", "--out", str(tmp_path / "ck.pt"), *extra],
                              capture_output=True, text=True, timeout=600, cwd=EXAMPLES.parent)

    cfg = tmp_path / "ppo.json"
    cfg.write_text(json.dumps({"episode_steps": 6, "warmup_steps": 2, "minibatch_size": 4, "update_epochs": 1,
                               "learning_rate": 1e-3}))
    p = train_cli("--steps", "12", "--config", str(cfg))
    assert p.returncode == 0, p.stderr[-2000:]
    ckpt = torch.load(tmp_path / "ck.pt", weights_only=False)
    assert ckpt["update"] == 1 and ckpt["args"]["learning_rate"] == 1e-3 and ckpt["args"]["num_envs"] == 2
    # a resumed run keeps its own arguments; unknown ones are input errors (one line, exit 2)
    (tmp_path / "bad.json").write_text('{"learning_rat": 0.1}')
    for extra in (["--resume", str(tmp_path / "ck.pt"), "--config", str(cfg)], ["--config", str(tmp_path / "bad.json")]):
        p = train_cli("--steps", "24", *extra)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


def test_search_teacher_asks_for_the_way_back_to_the_search_best_layout():
    from hybridnest.policy.imitation import imitate, imitation_batch
    from hybridnest.search.teacher import search_samples

    kits = KitSource([load_instance(EXAMPLES / "pcb4.json")])
    samples = search_samples(kits, 12, seed=0, improving_only=True, moves=300)
    assert len(samples) == 12
    for s in samples:
        assert s["bound"].valid[s["place"] // PATCH]
        # improving only: the displaced layout is no better than the best one (float32 scalars)
        assert s["obs"].occupancy <= float(s["obs"].scalars[1]) + 1e-6
    # a fresh model learns the way back
    torch.manual_seed(0)
    model = ActorCritic()
    losses = imitate(model, imitation_batch(samples), epochs=6, lr=1e-3, minibatch=4, seed=0, log=lambda _: None)
    assert losses[-1] < losses[0]


def test_ranking_teacher_labels_the_heuristics_draws_and_a_model_learns_to_pick_the_best():
    from hybridnest.policy.imitation import imitate, imitation_batch
    from hybridnest.search.teacher import RANKING_CANDIDATES, ranking_samples

    inst = load_instance(EXAMPLES / "pcb4.json")
    samples = ranking_samples(KitSource([inst]), 40, seed=0, moves=200)
    assert len(samples) == 40
    for s in samples:
        cand, gain, best = s["candidates"], s["gain"], s["best"]
        assert cand.shape == (RANKING_CANDIDATES, 2) and np.all((0 <= cand[:, 0]) & (cand[:, 0] < len(inst.copies)))
        assert np.all((0 <= cand[:, 1]) & (cand[:, 1] < ROTATION_BINS))
        # informative: some candidate would be taken (not worse), the best are the ones of most gain
        assert gain.max() >= -1e-12 and best.any() and not best.all()
        assert gain[best].min() > gain[~best].max()
    # a fresh model learns to put the most score on the best of a state's candidates
    batch = imitation_batch(samples)
    assert torch.allclose(batch["target"].sum(1), torch.ones(40))
    torch.manual_seed(0)
    model = ActorCritic()

    def hit_rate() -> float:
        with torch.no_grad():
            top = model.candidate_scores(batch)["score"].argmax(1)
        return float(batch["target"][torch.arange(40), top].gt(0).float().mean())

    before = hit_rate()
    losses = imitate(model, batch, epochs=12, lr=1e-3, minibatch=8, seed=0, log=lambda _: None)
    assert losses[-1] < losses[0] and hit_rate() > before


def test_lookahead_teacher_judges_each_draw_by_where_the_next_moves_reach():
    """A draw's lookahead gain is what the heuristic's next moves reach from where it leads, the
    same random numbers after every draw: no worse than its one-step gain where it is taken,
    and one value for all the draws not taken (they all leave the layout as it was)."""
    from hybridnest.search.teacher import ranking_samples

    inst = load_instance(EXAMPLES / "pcb4.json")
    samples = ranking_samples(KitSource([inst]), 12, seed=0, moves=200, lookahead=8)
    assert len(samples) == 12
    for s in samples:
        gain, step, best = s["gain"], s["step"], s["best"]
        taken = step >= -1e-12
        assert np.all(gain >= -1e-12) and np.all(gain[taken] >= step[taken] - 1e-12)
        if (~taken).any():
            assert np.ptp(gain[~taken]) <= 1e-12
        assert best.any() and not best.all() and gain[best].min() > gain[~best].max()
    # the one-step teacher's gain is its step
    plain = ranking_samples(KitSource([inst]), 4, seed=0, moves=200)
    assert all(np.array_equal(s["gain"], s["step"]) for s in plain)


def test_elites_teacher_judges_each_elite_by_where_the_search_reaches_and_the_critic_learns_to_rank():
    """An `elites` choice holds the search's best elites (as the critic sees them when it picks:
    step 0, its own occupancy the best so far), each judged by the best occupancy the search
    reaches from it, which is never below its own; the best are those that reach most, not all
    of them. A fresh critic learns to put its softmax on them (the listwise loss on V)."""
    from hybridnest.policy.imitation import imitate, imitation_batch
    from hybridnest.search.teacher import elite_samples

    inst = load_instance(EXAMPLES / "pcb4.json")
    samples = elite_samples(KitSource([inst]), 6, seed=0, moves=2000, follow=60)   # 2000: a few episodes' elites
    assert len(samples) == 6
    for s in samples:
        reached, own, best = s["reached"], s["occupancy"], s["best"]
        assert 2 <= len(s["options"]) == len(reached) == len(own) <= 4
        assert np.all(reached >= own - 1e-12)
        assert best.any() and not best.all() and reached[best].min() > reached[~best].max()
        for o, occ in zip(s["options"], own):
            assert o.scalars[0] == 0.0 and abs(float(o.scalars[1]) - occ) < 1e-6
    batch = imitation_batch(samples)
    assert batch["contours"].shape[:2] == batch["option_mask"].shape == batch["target"].shape
    assert torch.allclose(batch["target"].sum(1), torch.ones(6))
    assert not batch["target"][~batch["option_mask"]].any()
    torch.manual_seed(0)
    model = ActorCritic()
    with torch.no_grad():
        first = model.option_scores(batch)["score"]
    # full batches at a small step: the loss falls steadily (minibatches of 3 at 1e-3 swing by 50 %)
    losses = imitate(model, batch, epochs=30, lr=3e-4, minibatch=6, seed=0, log=lambda _: None)
    assert losses[-1] < 0.6 * losses[0]
    with torch.no_grad():
        score = model.option_scores(batch)["score"]
    assert (score[~batch["option_mask"]] < -1e8).all() and not torch.equal(first, score)


def test_slices_teacher_scores_each_slice_by_its_compressions_and_the_head_learns_to_rank():
    """A `slices` sample holds a searched layout (step 0, its own occupancy), slices drawn where a
    compression takes them, how each copy lies to each (its centre beyond the cut: it shifts
    in) and the share of compressions at each that separated, not all alike. A fresh slice head
    learns to put its softmax where they separate (the listwise loss); a checkpoint saved
    before the head existed loads without one."""
    from hybridnest.layout import Layout
    from hybridnest.policy.imitation import imitate, imitation_batch
    from hybridnest.policy.pot import ModelConfig
    from hybridnest.search.teacher import SLICE_CANDIDATES, slice_samples

    inst = load_instance(EXAMPLES / "pcb8.json")
    samples = slice_samples(KitSource([inst]), 4, seed=0, moves=300, tries=2)
    assert len(samples) == 4
    for s in samples:
        assert s["obs"].scalars[0] == 0.0 and len(s["cuts"]) == len(s["separated"]) == SLICE_CANDIDATES
        assert s["separated"].min() < s["separated"].max() and set(s["separated"] * 2) <= {0, 1, 2}
        assert s["slices"].shape == (SLICE_CANDIDATES, len(inst.copies), 4)
    # two 10 x 10 squares side by side, the cut at x = 10: the second shifts in, edges in units
    # of half the box's longer side (10)
    two = load_instance({"items": [{"outline": [[0, 0], [10, 0], [10, 10], [0, 10]], "quantity": 2}]})
    side = Layout(np.zeros(2), np.array([[0.0, 0.0], [10.0, 0.0]]))
    features = LayoutView(two).slice_features(side, [(0, 0.5), (1, 0.25)])
    assert features[0].tolist() == [[-1.0, 0.0, -1.0, 1.0], [0.0, 1.0, 1.0, 1.0]]
    assert features[1].tolist() == [[-0.25, 0.75, 1.0, -1.0]] * 2
    batch = imitation_batch(samples)
    assert batch["slices"].shape[:2] == batch["slice_mask"].shape == batch["target"].shape
    assert torch.allclose(batch["target"].sum(1), torch.ones(4))
    torch.manual_seed(0)
    model = ActorCritic()
    losses = imitate(model, batch, epochs=15, lr=1e-3, minibatch=2, seed=0, log=lambda _: None)
    assert losses[-1] < losses[0]
    old = ModelConfig.from_dict({k: v for k, v in ModelConfig().to_dict().items() if k != "slice_features"})
    assert ActorCritic(old).slice_head is None


def test_angles_teacher_labels_the_best_layouts_angles_in_quarter_turns():
    """An `angles` sample shows the kit before the search and asks, for one copy, for the bins
    that turn it onto its best layout's angle or a quarter turn from it; a fresh model learns
    to put its angle prior's mass there."""
    from hybridnest.env import relative_rotation
    from hybridnest.policy.imitation import imitate, imitation_batch
    from hybridnest.search.teacher import ANGLE_SMOOTH, angle_samples

    inst = load_instance(EXAMPLES / "pcb4.json")
    samples = angle_samples(KitSource([inst]), 24, seed=0, moves=200)
    assert len(samples) == 24
    for s in samples:
        c = int(s["candidates"][0, 0])
        assert np.array_equal(s["candidates"][:, 1], np.arange(ROTATION_BINS))
        assert np.all(s["candidates"][:, 0] == c)
        best = np.flatnonzero(s["best"])
        # four quarter turns, each a run of 2 * ANGLE_SMOOTH + 1 bins (fewer where turns meet)
        assert 2 * ANGLE_SMOOTH + 1 <= len(best) <= 4 * (2 * ANGLE_SMOOTH + 1)
        assert s["obs"].scalars[0] == 0.0   # a kit layout, before the search: progress 0
        turns = {round(relative_rotation(int(k)) % 90.0, 6) for k in best}
        assert max(turns) - min(turns) <= 2 * ANGLE_SMOOTH * 360.0 / ROTATION_BINS + 1e-9 or \
            max(turns) - min(turns) >= 90.0 - 2 * ANGLE_SMOOTH * 360.0 / ROTATION_BINS - 1e-9
    batch = imitation_batch(samples)
    torch.manual_seed(0)
    model = ActorCritic()

    def mass() -> float:
        with torch.no_grad():
            score = model.candidate_scores(batch)["score"]
        return float((torch.softmax(score, 1) * batch["target"].gt(0)).sum(1).mean())

    before = mass()
    imitate(model, batch, epochs=10, lr=1e-3, minibatch=8, seed=0, log=lambda _: None)
    assert mass() > before


def test_angle_prior_is_a_distribution_over_each_items_allowed_angles(tmp_path):
    """PolicyProposer.angle_weights gives every item a probability per allowed angle, and a
    search with prior_angles draws from it and stays valid."""
    from hybridnest.search.config import SearchConfig
    from hybridnest.search.driver import run_worker
    from hybridnest.search.policy_proposals import PolicyProposer
    from hybridnest.search.proposals import RotationProposal

    inst = load_instance(EXAMPLES / "pcb4.json")
    torch.manual_seed(0)
    path = tmp_path / "p.pt"
    save_policy(ActorCritic(), path)
    cfg = SearchConfig(policy=str(path), prior_angles=1.0, keep_rotation=0, nudge_rotation=0,
                       aligned_rotation=0)
    rotations = RotationProposal(inst, cfg)
    weights = PolicyProposer(inst, path, cfg, 0, None, rotations.allowed).angle_weights(
        np.random.default_rng(0), rotations.aligned)
    assert len(weights) == len(inst.items)
    for w, allowed in zip(weights, rotations.allowed):
        assert w.shape == (len(allowed),) and np.all(w >= 0) and np.isclose(w.sum(), 1.0)
    rotations.angle_weights = weights
    rng = np.random.default_rng(0)
    assert all(rotations.draw(k, 0.0, rng) in rotations.allowed[k] for k in range(len(inst.items)) for _ in range(5))
    res = run_worker(inst, 0, 0, None, 60, cfg)
    assert not layout_problems(inst, res.layout)


def test_teach_stores_seeded_shards_that_resume_and_train(tmp_path):
    """`hybridnest teach` draws its samples in seeded shards: a lost shard is drawn again to the
    same bytes, a folder of other settings is refused (one line, exit 2), and `train
    --imitation-data` clones the stored samples."""
    import json
    import subprocess
    import sys

    from hybridnest.policy.imitation import stored_samples
    from hybridnest.search.teacher import SHARD

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "hybridnest", *args], capture_output=True, text=True,
                              timeout=600, cwd=EXAMPLES.parent)

    data = tmp_path / "teach"
    teach = ["teach", "--teacher", "heuristic", "--instances", str(EXAMPLES / "pcb4.json"), "--out", str(data)]
    p = cli(*teach, "--samples", str(SHARD + 1))
    assert p.returncode == 0, p.stderr[-2000:]
    shards = sorted(data.glob("shard_*.pkl"))
    assert len(shards) == 2 and len(stored_samples(data, SHARD + 1)) == SHARD + 1
    drawn = shards[1].read_bytes()
    shards[1].unlink()
    p = cli(*teach, "--samples", str(SHARD + 1))
    assert p.returncode == 0 and "1 of 2 shards" in p.stderr and shards[1].read_bytes() == drawn
    p = cli(*teach, "--samples", str(SHARD + 1), "--seed", "1")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    p = cli(*teach, "--samples", str(SHARD + 1), "--teacher-moves", "30")   # the heuristic teacher does not search
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    searched = ["teach", "--teacher", "angles", "--instances", str(EXAMPLES / "pcb4.json"), "--samples", "1",
                "--out", str(tmp_path / "angles")]
    p = cli(*searched, "--teacher-moves", "30")
    assert p.returncode == 0 and json.loads((tmp_path / "angles" / "teach.json").read_text())["moves"] == 30
    p = cli(*searched, "--teacher-moves", "40")   # a longer search is another folder's settings
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    cfg = tmp_path / "ppo.json"
    cfg.write_text(json.dumps({"episode_steps": 6, "warmup_steps": 2, "minibatch_size": 4, "update_epochs": 1,
                               "imitation_epochs": 1}))
    p = cli("train", "--instances", str(EXAMPLES / "pcb4.json"), "--envs", "2", "--env-workers", "1", "--steps", "12",
            "--imitation", str(SHARD + 1), "--imitation-data", str(data), "--config", str(cfg),
            "--out", str(tmp_path / "ck.pt"))
    assert p.returncode == 0 and "imitation epoch 1/1" in p.stderr, p.stderr[-2000:]
    assert torch.load(tmp_path / "ck.pt", weights_only=False)["args"]["imitation_data"] == str(data)
    p = cli("train", "--instances", str(EXAMPLES / "pcb4.json"), "--imitation", str(3 * SHARD),
            "--imitation-data", str(data), "--out", str(tmp_path / "more.pt"))   # more than stored
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
