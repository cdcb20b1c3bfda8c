"""End-to-end solving: validity, determinism, warm start, anytime file, signals, verify."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridnest import load_instance, load_solution, solve
from hybridnest.constants import VERIFY_TOLERANCE
from hybridnest.errors import InputError
from hybridnest.instance import instance_from_dict
from hybridnest.layout import Layout, placed_rings
from hybridnest.solution import make_solution
from hybridnest.verify import _boxes_near, box_pairs, layout_problems, pair_problem

from conftest import EXAMPLES


def run_cli(*argv, timeout=300):
    return subprocess.run([sys.executable, "-m", "hybridnest", *map(str, argv)],
                          capture_output=True, text=True, timeout=timeout)


def run_python(code: str, *argv: str, timeout: float) -> subprocess.CompletedProcess:
    """`code` in a fresh interpreter (a process of its own kernels, threads and modules); it must exit 0."""
    p = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, p.stderr[-2000:]
    return p


@pytest.mark.parametrize("name", ["holes", "quantities-spacing", "rot90", "pcb4"])
def test_examples_solve_valid(name):
    inst = load_instance(EXAMPLES / f"{name}.json")
    sol = solve(inst, moves=60, workers=1, seed=1)
    assert sol.problems() == []
    assert 0.3 < sol.occupancy <= 1.0
    if inst.items[0].rotations is not None:
        for p, k in zip(sol.placements, inst.copies):
            assert p["rotation"] in inst.items[k].rotations


def test_moves_make_runs_deterministic(small_kit, tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}.json"
        r = run_cli("solve", small_kit, "--moves", 80, "--workers", 2, "--seed", 3, "--out", out, "--quiet")
        assert r.returncode == 0, r.stderr
        outs.append(json.loads(out.read_text()))
    assert outs[0]["placements"] == outs[1]["placements"]


def test_warm_start_never_worse(small_kit, tmp_path):
    inst = load_instance(small_kit)
    first = solve(inst, moves=40, workers=1, seed=0)
    again = solve(inst, moves=5, workers=1, seed=9, warm_start=first)
    assert again.occupancy >= first.occupancy - 1e-9


def test_invalid_warm_start_is_one_line(small_kit, tmp_path):
    """An overlapping warm start is bad input (the search would keep it as its best layout)."""
    inst = load_instance(small_kit)
    n = len(inst.copies)
    stacked = tmp_path / "stacked.json"
    stacked.write_text(make_solution(inst, Layout(np.zeros(n), np.zeros((n, 2)))).to_json())
    r = run_cli("solve", small_kit, "--moves", 5, "--warm-start", stacked, "--out", tmp_path / "s.json")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith(f"hybridnest: error: {stacked}: not a valid layout of this kit:")
    with pytest.raises(InputError, match="not a valid layout"):
        solve(inst, moves=5, workers=1, warm_start=make_solution(inst, Layout(np.zeros(n), np.zeros((n, 2)))))


def test_verify_flags_a_rotation_the_item_does_not_allow():
    inst = load_instance(EXAMPLES / "rot90.json")
    sol = solve(inst, moves=20, workers=1)
    assert inst.items[inst.copies[0]].rotations == (0.0, 90.0, 180.0, 270.0)
    turned = sol.layout.copy()
    turned.rotation[0] = (turned.rotation[0] + 45.0) % 360.0
    assert any("not among its allowed rotations" in p for p in make_solution(inst, turned).problems())
    assert not any("allowed rotations" in p for p in sol.problems())


def test_verify_flags_overlap_and_misreport(small_kit, tmp_path):
    inst = load_instance(small_kit)
    n = len(inst.copies)
    stacked = make_solution(inst, Layout(np.zeros(n), np.zeros((n, 2))))
    bad = tmp_path / "bad.json"
    bad.write_text(stacked.to_json())
    r = run_cli("verify", small_kit, bad)
    assert r.returncode == 1 and "overlaps" in r.stdout
    good = tmp_path / "good.json"
    r = run_cli("solve", small_kit, "--moves", 30, "--workers", 1, "--out", good, "--quiet")
    assert r.returncode == 0 and run_cli("verify", small_kit, good).returncode == 0
    d = json.loads(good.read_text())
    d["occupancy"] = 0.99
    good.write_text(json.dumps(d))
    r = run_cli("verify", small_kit, good)
    assert r.returncode == 1 and "reported occupancy" in r.stdout
    d["placements"] = d["placements"][1:]
    good.write_text(json.dumps(d))
    r = run_cli("verify", small_kit, good)
    assert r.returncode == 1 and "placements, needs" in r.stdout


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 60), st.floats(0, 60), st.sampled_from([0.0, 30.0, 90.0])), min_size=2,
                max_size=12), st.sampled_from([0.0, 1.5]))
def test_the_verifier_reports_every_pair_the_exact_test_flags(poses, spacing):
    """The box prefilter of `layout_problems` drops no pair: its lines are those of the exact
    test on every pair, in the same order."""
    inst = instance_from_dict({"spacing": spacing, "items": [
        {"id": "l", "outline": [[0, 0], [20, 0], [20, 6], [6, 6], [6, 20], [0, 20]], "quantity": len(poses)}]})
    layout = Layout(np.array([r for _, _, r in poses]), np.array([(x, y) for x, y, _ in poses]))
    rings = [placed_rings(inst, layout, c) for c in range(len(poses))]
    tol = VERIFY_TOLERANCE * inst.length_scale
    every_pair = [f"l#{i + 1} and l#{j + 1}: {why}" for i in range(len(poses)) for j in range(i + 1, len(poses))
                  if (why := pair_problem(rings[i], rings[j], spacing, tol))]
    assert layout_problems(inst, layout) == every_pair


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(0, 30), st.floats(0, 30)),
                max_size=40), st.sampled_from([0.0, 2.0]))
def test_box_pairs_are_every_pair_of_boxes_within_reach(corners, reach):
    """The sweep finds exactly the pairs the all-pairs box test finds, in increasing order."""
    boxes = np.array([(x, y, x + w, y + h) for x, y, w, h in corners]).reshape(-1, 4)
    want = [(i, j) for i in range(len(boxes)) for j in range(i + 1, len(boxes))
            if _boxes_near(boxes[j:j + 1], boxes[i], reach)[0]]
    assert [tuple(p) for p in box_pairs(boxes, reach).tolist()] == want


def test_spacing_is_kept():
    inst = load_instance(EXAMPLES / "quantities-spacing.json")
    sol = solve(inst, moves=40, workers=1)
    import shapely
    polys = [shapely.Polygon(placed_rings(inst, sol.layout, c)[0]) for c in range(len(inst.copies))]
    gaps = [polys[i].distance(polys[j]) for i in range(len(polys)) for j in range(i)]
    assert min(gaps) >= inst.spacing - 1e-9


def test_the_budget_counts_from_started(small_kit):
    """The budget runs from `started` (the CLI passes its process's start): a budget already
    spent still returns a valid constructive layout, with no search move. How close the wall
    clock stays to the budget is measured by scripts/bench_budget.py, not here."""
    from hybridnest.search.warmup import ensure_compiled

    inst = load_instance(small_kit)
    ensure_compiled(lambda message: None)   # a cold compile would not count: budget left again
    sol = solve(inst, budget=5.0, workers=2, started=time.monotonic() - 5.0)
    assert sol.problems() == [] and sol.stats["moves"] == 0


def test_warmup_leaves_no_kernel_to_compile():
    """After the warm-up every kernel has a fresh cache, and solving every example, strip mode
    and a dense outline (a simplified collision shape) included, compiles nothing more (a fresh
    process, so numba's counters start at zero)."""
    code = (
        "import glob, math\n"
        "from hybridnest import load_instance, solve\n"
        "from hybridnest.instance import with_panel\n"
        "from hybridnest.panel import Panel\n"
        "from hybridnest.search import warmup\n"
        "warmup.ensure_compiled(lambda m: None)\n"
        "assert not warmup.needs_compiling()\n"
        "misses = lambda: sum(sum(f.stats.cache_misses.values()) for f in warmup.kernels())\n"
        "before = misses()\n"
        f"kits = [load_instance(p) for p in sorted(glob.glob({str(EXAMPLES / '*.json')!r}))]\n"
        "kits.append(with_panel(kits[0], Panel(height=200.0)))\n"
        "ring = [[20 * math.cos(t / 40), 10 * math.sin(t / 40)] for t in range(int(80 * math.pi))]\n"
        "kits.append(load_instance({'name': 'dense', 'items': [{'id': 'd', 'outline': ring, 'quantity': 2}]}))\n"
        "for inst in kits:\n"
        "    solve(inst, moves=150, workers=1)\n"
        "assert misses() == before, [f.__name__ for f in warmup.kernels() if f.stats.cache_misses]\n")
    run_python(code, timeout=600)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_writes_valid_solution(small_kit, tmp_path, sig, code):
    out = tmp_path / "anytime.json"
    p = subprocess.Popen([sys.executable, "-m", "hybridnest", "solve", str(small_kit), "--budget", "5m",
                          "--workers", "2", "--out", str(out), "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not out.exists() and time.time() < deadline:
        time.sleep(0.2)
    assert out.exists(), "no anytime file within 60 s"
    sent = time.time()
    p.send_signal(sig)
    _, err = p.communicate(timeout=30)
    assert time.time() - sent < 5
    assert p.returncode == code, err
    inst = load_instance(small_kit)
    sol = load_solution(inst, out)
    assert sol.problems() == []
    assert run_cli("verify", small_kit, out).returncode == 0


def test_ctrl_c_to_the_process_group_with_an_inference_server(small_kit, tmp_path):
    """Ctrl-C reaches every process of the group: workers, the policy server and its queues."""
    out, cfg = tmp_path / "anytime.json", tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"policy_server": "on", "policy_episodes": 4}))
    p = subprocess.Popen([sys.executable, "-m", "hybridnest", "solve", str(small_kit), "--budget", "5m",
                          "--workers", "2", "--out", str(out), "--quiet", "--policy", "shipped",
                          "--config", str(cfg)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 90
    while not out.exists() and time.time() < deadline and p.poll() is None:
        time.sleep(0.2)
    assert out.exists(), p.communicate()[1] if p.poll() is not None else "no anytime file within 90 s"
    time.sleep(1.0)
    sent = time.time()
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert time.time() - sent < 5
    assert p.returncode == 130, err
    assert run_cli("verify", small_kit, out).returncode == 0


@pytest.mark.parametrize("items", [
    [{"id": "only", "outline": [[0, 0], [30, 0], [30, 10], [0, 20]]}],
    [{"id": "pair", "outline": [[0, 0], [30, 0], [30, 10], [10, 10], [10, 30], [0, 30]], "quantity": 2}],
    [{"id": "fixed", "outline": [[0, 0], [20, 0], [0, 10]], "rotations": [45], "quantity": 3}],
])
def test_small_and_degenerate_kits(items):
    inst = load_instance({"name": "tiny", "items": items})
    sol = solve(inst, moves=30, workers=1)
    assert sol.problems() == [] and 0 < sol.occupancy <= 1
    if "rotations" in items[0]:
        assert all(p["rotation"] == 45.0 for p in sol.placements)


def test_history_records_every_new_best(small_kit):
    sol = solve(load_instance(small_kit), moves=60, workers=2)
    history = sol.stats["history"]
    assert history and all(a[0] <= b[0] and a[1] < b[1] for a, b in zip(history, history[1:]))
    assert history[-1][1] <= sol.occupancy + 1e-6   # the final layout is turned to its best whole rotation


def test_workers_fork_only_where_it_is_safe(small_kit):
    """Forked from a process of one thread without torch; from one with another thread alive,
    as fresh loky processes (a fork copies no other thread, and a lock it held stays held).
    Both find a valid layout."""
    from hybridnest.search import workers

    code = ("import threading, sys\n"
            "from hybridnest import load_instance, solve\n"
            "from hybridnest.search import workers\n"
            "if sys.argv[1] == 'thread':\n"
            "    threading.Thread(target=threading.Event().wait, daemon=True).start()\n"
            "print(workers.can_fork())\n"
            f"sol = solve(load_instance({str(small_kit)!r}), budget=5, workers=2)\n"
            "assert not sol.problems() and sol.stats['moves'] > 0\n")
    for mode, forks in (("alone", sys.platform == "linux"), ("thread", False)):
        assert run_python(code, mode, timeout=120).stdout.split()[0] == str(forks)
    assert workers.can_fork() == (sys.platform == "linux" and "torch" not in sys.modules
                                   and __import__("threading").active_count() == 1)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks")
def test_a_forked_workers_error_reaches_the_caller(tmp_path):
    """As the worker raised it (an input error found by a worker stays an exit-2 error); a worker
    that dies, or raises what does not pickle, says so."""
    code = ("import os, threading\n"
            "from pathlib import Path\n"
            "from hybridnest.errors import InputError\n"
            "from hybridnest.search import workers\n"
            "def boom(*args):\n"
            "    raise InputError('kit: no layout')\n"
            "def unpicklable(*args):\n"
            "    raise ValueError(lambda: 0)\n"
            f"shared = workers.Shared(Path({str(tmp_path)!r}), None, False)\n"
            "for target, expected in ((boom, InputError), (lambda *a: os._exit(3), RuntimeError),\n"
            "                         (unpicklable, RuntimeError)):\n"
            "    workers.worker_main = target\n"
            "    try:\n"
            "        workers._run_forked([()] * 2, None, threading.Event(), shared)\n"
            "    except expected as e:\n"
            "        print(type(e).__name__, e)\n")
    raised, died, unsent = run_python(code, timeout=60).stdout.splitlines()
    assert raised == "InputError kit: no layout"
    assert died == "RuntimeError internal error: a search worker died (exit code 3)"
    assert unsent.startswith("RuntimeError internal error: a search worker could not send ValueError: <function")


def test_a_forked_worker_whose_parent_is_gone_ends_quietly(monkeypatch):
    # its result does not pickle, and the parent is gone before the error that says so is sent
    from hybridnest.search import workers

    class GoneParent:
        sent = 0

        def send(self, obj):
            self.sent += 1
            if self.sent == 1:
                raise TypeError("cannot pickle 'generator' object")
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(workers, "worker_main", lambda *args: (x for x in ()))
    writer = GoneParent()
    workers._forked_worker(writer, ())
    assert writer.sent == 2


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_stop_when_the_parent_dies(small_kit, tmp_path):
    out = tmp_path / "anytime.json"
    p = subprocess.Popen([sys.executable, "-m", "hybridnest", "solve", str(small_kit), "--budget", "5m",
                          "--workers", "2", "--out", str(out), "--quiet"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while not out.exists() and time.time() < deadline:
        time.sleep(0.2)
    assert out.exists(), "no anytime file within 60 s"
    children = [int(c) for c in open(f"/proc/{p.pid}/task/{p.pid}/children").read().split()]
    assert children
    p.kill()
    p.wait()
    deadline = time.time() + 10
    while any(map(_running, children)) and time.time() < deadline:
        time.sleep(0.2)
    alive = [c for c in children if _running(c)]
    assert not alive, f"workers {alive} outlived their parent"


def _running(pid: int) -> bool:
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
