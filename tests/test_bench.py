"""`hybridnest bench`: a 2-kit, 1-seed, few-second run of both solvers, resume and tables."""

import csv
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT, script_module
from test_dataset import synthetic_npz
from hybridnest import bench, load_instance
from hybridnest.construct import construct
from hybridnest.layout import layout_cost
from hybridnest.nfp_cache import NFPCache
from hybridnest.search.compress_gate import FEATURES, CompressionGate
from hybridnest.search.config import SearchConfig
from hybridnest.search.proposals import RotationProposal


def run_cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hybridnest", *args], capture_output=True, text=True, cwd=cwd)


def test_bench_smoke_and_resume(tmp_path):
    solvers = "hybridnest,sparrow-grid"
    if importlib.util.find_spec("spyrrow") is None:
        solvers = "hybridnest"  # the Sparrow half needs the [baseline] extra
    kits = [str(EXAMPLES / "pcb4.json"), str(EXAMPLES / "rot90.json")]
    out = tmp_path / "r.csv"
    p = run_cli("bench", *kits, "--budget", "2s", "--seeds", "1", "--solvers", solvers, "--out", str(out),
                cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 * len(solvers.split(","))
    assert all(r["valid"] == "1" and 0.3 < float(r["occupancy"]) < 1 for r in rows), rows   # once flaky in CI
    assert "| examples | pcb4 |" in p.stdout
    if "sparrow-grid" in solvers:
        assert "| examples | hybridnest | 2 |" in p.stdout
    # resume: nothing left to run, the same tables come back
    again = run_cli("bench", *kits, "--budget", "2s", "--seeds", "1", "--solvers", solvers, "--out", str(out),
                    "--resume", cwd=tmp_path)
    assert again.returncode == 0 and len(list(csv.DictReader(out.open()))) == len(rows)
    assert again.stdout.split("\n", 1)[1] == p.stdout.split("\n", 1)[1]
    # refusing to overwrite, unknown solvers: one-line errors
    for extra in ([], ["--resume", "--solvers", "nope"]):
        bad = run_cli("bench", *kits, "--out", str(out), *extra, cwd=tmp_path)
        assert bad.returncode == 2 and bad.stderr.count("\n") == 1


def test_tables_gap_and_failures():
    rows = []
    for kit, ours, ref in (("a", [0.80, 0.84], [0.78, 0.79]), ("b", [0.70, None], [0.72, 0.73])):
        for seed in range(2):
            for solver, occ in (("hybridnest", ours[seed]), ("sparrow-grid", ref[seed])):
                rows.append({"tier": "p4", "kit": kit, "seed": str(seed), "solver": solver, "budget_s": "60.0",
                             "valid": "0" if occ is None else "1", "occupancy": "" if occ is None else str(occ)})
    md = bench.tables(rows, 60.0)
    # a: +3.5 pp mean, +5 pp best; b: -2.5 pp mean (one failed run), -3 pp best
    assert "| p4 | hybridnest | 2 | +0.50 | +1.00 | 1/1 | 1 |" in md
    assert "| p4 | b | 70.00 | — | 72.00 | 73.00 | 70.00 | 72.50 |" in md


def test_unknown_path_is_an_input_error(tmp_path):
    with pytest.raises(bench.InputError):
        bench.kit_files([str(tmp_path / "missing")])


def test_solver_with_its_own_budget():
    assert bench.split_spec("sparrow-grid@300s", 60.0) == ("sparrow-grid", 300.0, None)
    assert bench.split_spec("hybridnest-policy", 60.0) == ("hybridnest-policy", 60.0, None)
    assert bench.split_spec("hybridnest-policy:mix.json@20s", 60.0) == ("hybridnest-policy", 20.0, Path("mix.json"))
    cmd = bench.solver_command("sparrow-grid@5m", EXAMPLES / "pcb4.json", 60.0, 0, 2, EXAMPLES / "x.json")
    assert cmd[cmd.index("--budget") + 1] == "300"
    cmd = bench.solver_command("hybridnest-policy", EXAMPLES / "pcb4.json", 60.0, 0, 2, EXAMPLES / "x.json")
    assert cmd[-2:] == ["--policy", "shipped"]
    with pytest.raises(bench.InputError):
        bench.solver_command("nope@60s", EXAMPLES / "pcb4.json", 60.0, 0, 2, EXAMPLES / "x.json")
    config = EXAMPLES / "pcb4.json"     # any existing file: only solve reads it
    cmd = bench.solver_command(f"hybridnest-policy:{config}", EXAMPLES / "pcb4.json", 60.0, 0, 2, EXAMPLES / "x.json")
    assert cmd[-4:] == ["--policy", "shipped", "--config", str(config.resolve())]
    for spec in (f"sparrow-grid:{config}", "hybridnest:missing.json"):
        with pytest.raises(bench.InputError):
            bench.solver_command(spec, EXAMPLES / "pcb4.json", 60.0, 0, 2, EXAMPLES / "x.json")
    # a 300 s column sits in the 60 s tables, against the 60 s reference
    rows = [{"tier": "p4", "kit": "a", "seed": "0", "solver": s, "budget_s": b, "valid": "1", "occupancy": o}
            for s, b, o in (("hybridnest", "60.0", "0.80"), ("sparrow-grid@300s", "300.0", "0.81"),
                            ("sparrow-grid", "60.0", "0.78"), ("sparrow-grid", "300.0", "0.99"))]
    md = bench.tables(rows, 60.0)
    assert "| p4 | sparrow-grid@300s | 1 | +3.00 | +3.00 | 1/0 | 0 |" in md
    assert "| p4 | hybridnest | 1 | +2.00 | +2.00 | 1/0 | 0 |" in md


def test_anytime_curves_read_each_run_s_history_and_resume(tmp_path):
    solvers = "hybridnest,sparrow-grid" if importlib.util.find_spec("spyrrow") else "hybridnest"
    script = ROOT / "scripts" / "bench_anytime.py"
    out = tmp_path / "anytime.csv"
    args = [sys.executable, str(script), "--budget", "3", "--checkpoints", "1,3", "--kits", "examples/pcb4.json",
            "--solvers", solvers, "--out", str(out)]
    p = subprocess.run(args, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(out.open()))
    assert [r["solver"] for r in rows] == solvers.split(",")
    for r in rows:   # the best by the budget's end is the final layout, and bests only grow
        assert float(r["at_3s"]) == pytest.approx(float(r["final"]), abs=1e-6)
        assert r["at_1s"] == "" or float(r["at_1s"]) <= float(r["at_3s"])
        kept = json.loads((tmp_path / "anytime" / f"pcb4.{r['solver']}.json").read_text())   # the layout is kept
        assert kept["occupancy"] == pytest.approx(float(r["final"]), abs=1e-6)
    again = subprocess.run(args, capture_output=True, text=True)
    assert again.returncode == 0 and again.stdout == p.stdout and len(list(csv.DictReader(out.open()))) == len(rows)


def test_portfolio_headroom_scores_each_seeds_pick_on_the_other_seed(tmp_path):
    script = script_module("portfolio_headroom")
    occupancy = {0: {"default": (0.70, 0.70), "compress": (0.69, 0.69), "relocate": (0.71, 0.71),
                     "elites": (0.70, 0.695)},
                 1: {"default": (0.72, 0.70), "compress": (0.70, 0.73), "relocate": (0.71, 0.70),
                     "elites": (0.70, 0.70)},
                 2: {"default": (0.50, 0.50)}}   # not solved by every configuration: left out
    path = tmp_path / "portfolio.csv"
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, script.FIELDS)
        w.writeheader()
        for kit, configs in occupancy.items():
            for config, per_seed in configs.items():
                for seed, occ in zip(script.SEEDS, per_seed):
                    w.writerow({"kit": kit, "name": f"k{kit}", "config": config, "seed": seed,
                                "occupancy": occ, "moves": 1})
    h = script.headroom(path)
    # kit 0: relocate is best on both seeds, +1 pp on the other; kit 1: seed 0's pick is the
    # default (0 pp on seed 1), seed 1's is compress (-2 pp on seed 0)
    assert h["kits"] == 2 and h["oracle"] == pytest.approx(0.0, abs=1e-9)
    assert (h["oracle_better"], h["oracle_worse"], h["agree"]) == (2, 1, 0.5)
    assert h["gap"]["relocate"] == pytest.approx(0.25) and (h["better"]["relocate"], h["worse"]["relocate"]) == (1, 1)


def test_worker_profile_covers_the_worker():
    """scripts/profile_worker.py reads the whole worker: run_worker's inclusive share is its wall
    time, and every share lies in 0-100 %."""
    script = ROOT / "scripts" / "profile_worker.py"
    p = subprocess.run([sys.executable, str(script), str(EXAMPLES / "pcb4.json"), "--budget", "1", "--top", "8"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    rows = [line.split() for line in p.stdout.splitlines()[2:]]
    assert len(rows) == 8 and rows[0][3] == "run_worker" and float(rows[0][0].rstrip("%")) >= 90
    assert all(0 <= float(r[1].rstrip("%")) <= float(r[0].rstrip("%")) <= 101 for r in rows)


@pytest.mark.skipif(importlib.util.find_spec("spyrrow") is None, reason="needs the [baseline] extra")
def test_sparrow_at_the_height_of_hybridnests_layouts(tmp_path):
    # a bench CSV's hybridnest row in, the same row and Sparrow's two runs out, verified
    ours = tmp_path / "r.csv"
    p = run_cli("bench", str(EXAMPLES / "pcb4.json"), "--budget", "2s", "--seeds", "1", "--solvers", "hybridnest",
                "--out", str(ours), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "s.csv"
    script = ROOT / "scripts" / "sparrow_at_height.py"
    p = subprocess.run([sys.executable, str(script), str(ours), "--budget", "1s", "--cores", "1",
                        "--kits", str(EXAMPLES.parent), "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(out.open()))
    assert [r["solver"] for r in rows] == ["hybridnest", "sparrow-at-height", "sparrow-at-width"]
    here = {r["solver"]: r for r in rows}
    assert all(r["valid"] == "1" and 0.3 < float(r["occupancy"]) < 1 for r in rows), rows
    # each Sparrow run within the strip it was given
    assert float(here["sparrow-at-height"]["height"]) <= float(here["hybridnest"]["height"]) * (1 + 1e-5)
    assert float(here["sparrow-at-width"]["height"]) <= float(here["hybridnest"]["width"]) * (1 + 1e-5)


def test_ranking_headroom_start_oracle_takes_the_least_cost_start():
    headroom = script_module("ranking_headroom")
    inst = load_instance(EXAMPLES / "land4.json")

    def fresh():   # the same draws from the same state
        return NFPCache(inst), RotationProposal(inst, SearchConfig()).draw, np.random.default_rng(5)

    cache, draw, rng = fresh()
    costs = [layout_cost(inst, construct(inst, cache, draw, rng)) for _ in range(3)]
    cache, draw, rng = fresh()
    best = headroom.oracle_construct(3)(inst, cache, draw, rng)
    assert len(set(costs)) > 1 and layout_cost(inst, best) == min(costs)


def test_ranking_headroom_abort_oracle_charges_a_failed_compression_one_move(monkeypatch):
    headroom = script_module("ranking_headroom")
    made = iter([(None, 37), ("step", 12), (None, 0)])
    monkeypatch.setattr(headroom.driver, "compress", lambda *args, **kwargs: next(made))
    compress = headroom.oracle_compress(1)
    # a failure's copy moves are refunded but one; a success and a compression with nothing to do are as they were
    assert [compress() for _ in range(3)] == [(None, 1), ("step", 12), (None, 0)]


def test_stop_headroom_records_each_compressions_rounds():
    headroom = script_module("stop_headroom")
    runs = headroom.record(load_instance(EXAMPLES / "land4.json"), 0, 400)
    assert runs and any(sep for sep, _, _ in runs)
    for sep, ratio, rounds in runs:
        assert rounds[0, 0] == 0 and (np.diff(rounds[:, 0]) > 0).all() and 0 < ratio < 1
        assert (rounds[-1, 1] == 0) == sep   # here every separation left a smaller layout


def test_train_compress_gate_smoke(tmp_path):
    out = tmp_path / "gate.json"
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "train_compress_gate.py"), str(synthetic_npz(tmp_path)),
                        "--kits", "3x2", "--per-spec", "2", "--moves", "400", "--jobs", "1", "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "| 3x2 |" in p.stdout and CompressionGate.load(out).weights.shape == (len(FEATURES),)


def test_ranking_headroom_smoke(tmp_path):
    kits = tmp_path / "tier"
    kits.mkdir()
    (kits / "land4.json").write_text((EXAMPLES / "land4.json").read_text())
    setting = tmp_path / "capped.json"
    setting.write_text(json.dumps({"compress_moves": 2}))
    out = tmp_path / "h.csv"
    script = ROOT / "scripts" / "ranking_headroom.py"
    p = subprocess.run([sys.executable, str(script), str(kits), "--decisions", "start,elites,abort,budget",
                        "--configs", str(setting), "--moves", "80", "--draws", "2", "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(out.open()))
    assert [r["solver"] for r in rows] == ["hybridnest", "oracle:start:best-of-2", "oracle:elites:best-of-2",
                                           "oracle:abort", "oracle:budget:x2", f"hybridnest:{setting}"]
    assert all(0.3 < float(r["occupancy"]) <= 1 for r in rows), rows
