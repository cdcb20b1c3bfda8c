"""Instance and solution I/O: both JSON dialects, round trips, one test per bad-input class."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hybridnest import InputError, load_instance
from hybridnest.instance import instance_to_dict
from hybridnest.layout import Layout
from hybridnest.solution import make_solution, solution_from_dict

from conftest import EXAMPLES

SQ = [[0, 0], [10, 0], [10, 10], [0, 10]]


def test_native_round_trip():
    inst = load_instance(EXAMPLES / "holes.json")
    again = load_instance(instance_to_dict(inst))
    assert [it.id for it in again.items] == [it.id for it in inst.items]
    assert all(np.allclose(a.outline, b.outline) for a, b in zip(inst.items, again.items))
    assert again.items[0].holes and again.total_area == pytest.approx(inst.total_area)


def test_jagua_format_with_holes_and_orientations():
    d = {"name": "j", "strip_height": 40, "items": [
        {"id": 0, "demand": 2, "allowed_orientations": [0, 180], "shape": {"type": "simple_polygon", "data": SQ}},
        {"id": 1, "demand": 1, "shape": {"type": "polygon", "data": {
            "outer": [[0, 0], [30, 0], [30, 30], [0, 30]], "inner": [[[10, 10], [20, 10], [20, 20], [10, 20]]]}}}]}
    inst = load_instance(d)
    assert inst.copies == (0, 0, 1)
    assert inst.items[0].rotations == (0.0, 180.0)
    assert inst.items[1].rotations is None and len(inst.items[1].holes) == 1
    assert inst.items[1].area == pytest.approx(800.0)
    assert inst.panel.height == 40   # strip mode


def test_orientation_and_closing_point_normalised():
    inst = load_instance({"items": [{"outline": SQ[::-1] + [SQ[-1]]}]})
    assert inst.items[0].area == pytest.approx(100.0) and len(inst.items[0].outline) == 4


def test_fingerprint_is_the_kit_not_the_file():
    """The search seeds each kit's random stream with it: the same kit read twice (or from its
    own dict) draws the same stream, another quantity or outline another."""
    inst = load_instance(EXAMPLES / "holes.json")
    assert load_instance(instance_to_dict(inst)).fingerprint == inst.fingerprint
    more = load_instance({"items": [{"outline": SQ, "quantity": 2}]})
    assert more.fingerprint != load_instance({"items": [{"outline": SQ}]}).fingerprint
    assert more.fingerprint != inst.fingerprint


def test_solution_round_trip():
    inst = load_instance(EXAMPLES / "quantities-spacing.json")
    n = len(inst.copies)
    lay = Layout(np.arange(n) * 10.0, np.arange(2 * n, dtype=float).reshape(n, 2) * 50)
    sol = make_solution(inst, lay, {"seed": 1})
    back = solution_from_dict(inst, json.loads(sol.to_json()))
    assert np.allclose(back.layout.rotation, sol.layout.rotation)
    assert np.allclose(back.layout.translation, sol.layout.translation)
    assert back.occupancy == pytest.approx(sol.occupancy)


BAD = {
    "invalid-json": "{not json",
    "missing-items": {"name": "x"},
    "missing-outline": {"items": [{"id": "a"}]},
    "unknown-field": {"items": [{"outline": SQ, "colour": "red"}]},
    "too-few-points": {"items": [{"outline": [[0, 0], [1, 1], [0, 0]]}]},
    "nan": {"items": [{"outline": [[0, 0], [1, 0], ["NaN", 1]]}]},
    "zero-area": {"items": [{"outline": [[0, 0], [1, 1], [2, 2]]}]},
    "self-intersection": {"items": [{"outline": [[0, 0], [10, 10], [10, 0], [0, 10]]}]},
    "hole-outside": {"items": [{"outline": SQ, "holes": [[[20, 20], [30, 20], [30, 30]]]}]},
    "bad-quantity": {"items": [{"outline": SQ, "quantity": 0}]},
    "negative-spacing": {"spacing": -1, "items": [{"outline": SQ}]},
    "huge-coordinate": {"items": [{"outline": [[0, 0], [1e300, 0], [1e300, 1e300]]}]},
    "too-many-copies": {"items": [{"outline": SQ, "quantity": 10**9}]},
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_exit_2(tmp_path, case):
    p = tmp_path / f"{case}.json"
    p.write_text(BAD[case] if isinstance(BAD[case], str) else json.dumps(BAD[case]).replace('"NaN"', "NaN"))
    with pytest.raises(InputError):
        load_instance(p)
    r = subprocess.run([sys.executable, "-m", "hybridnest", "solve", str(p), "--moves", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"hybridnest: error: {p}:"), r.stderr
    assert "Traceback" not in r.stderr


def test_bad_input_is_one_line_on_a_cold_kernel_cache(tmp_path):
    """A fresh install's first run compiles the kernels and says so, but only once the input
    has been read: bad input stays one line there too (an empty NUMBA_CACHE_DIR is that install;
    reading an outline runs a kernel, so the self-crossing check compiles one first)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    cold = subprocess.run([sys.executable, "-c", "from hybridnest.search.warmup import needs_compiling; "
                           "print(needs_compiling())"], capture_output=True, text=True, env=env, timeout=120)
    assert cold.stdout.strip() == "True", cold.stderr
    p = tmp_path / "self-intersection.json"
    p.write_text(json.dumps(BAD["self-intersection"]))
    r = subprocess.run([sys.executable, "-m", "hybridnest", "solve", str(p), "--moves", "1"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith(f"hybridnest: error: {p}:")


@pytest.mark.parametrize("argv", [["solve", "B"], ["verify", "K", "B"], ["solve", "K", "--config", "B"],
                                  ["import", "B", "-o", "OUT"]])
def test_a_binary_file_is_one_line(small_kit, tmp_path, argv):
    binary = tmp_path / "binary.json"
    binary.write_bytes(bytes(range(128, 256)))
    names = {"B": str(binary), "K": str(small_kit), "OUT": str(tmp_path / "kit.json")}
    r = subprocess.run([sys.executable, "-m", "hybridnest", *(names.get(a, a) for a in argv)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.strip() == f"hybridnest: error: {binary}: not a UTF-8 text file", r.stderr


def test_self_intersection_says_where():
    with pytest.raises(InputError, match=r"item '0' outline: self-intersects: edge 0"):
        load_instance(BAD["self-intersection"])


@pytest.mark.parametrize("argv", [["solve", "K", "--bogus"], ["solve", "K", "--budget", "soon"],
                                  ["solve", "K", "--workers", "0"], ["frobnicate"],
                                  ["solve", "K", "--out", "K/under-a-file.json"],
                                  ["solve-many", "K", "--budget", "1s", "--out", "K/under-a-file"],
                                  ["solve", "K", "--seed", "-1"], ["solve", "K", "--config", "K"]])
def test_bad_options_exit_2(small_kit, argv):
    argv = [a.replace("K", str(small_kit), 1) if a.startswith("K") else a for a in argv]
    r = subprocess.run([sys.executable, "-m", "hybridnest", *argv], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith("hybridnest: error:")
