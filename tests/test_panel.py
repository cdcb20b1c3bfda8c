"""Panel constraints: conveyor bounds, margins, strip mode; unsatisfiable kits are input errors."""

import json
import subprocess
import sys

import pytest

from conftest import EXAMPLES
from hybridnest import InputError, load_instance, solve
from hybridnest.layout import Layout
from hybridnest.solution import make_solution

BOARDS = [{"id": "a", "outline": [[0, 0], [40, 0], [40, 25], [0, 25]], "quantity": 2},
          {"id": "l", "outline": [[0, 0], [30, 0], [30, 10], [10, 10], [10, 30], [0, 30]], "quantity": 2}]


def kit(**extra):
    return {"name": "k", "units": "mm", "items": BOARDS, **extra}


def run_cli(*argv):
    return subprocess.run([sys.executable, "-m", "hybridnest", *map(str, argv)], capture_output=True, text=True)


def test_bounds_and_margin_are_respected_and_reported():
    inst = load_instance(kit(panel={"max_width": 75, "max_height": 60, "min_height": 58}, margin=2))
    sol = solve(inst, moves=80, workers=1, seed=3)
    assert sol.problems() == []
    pw, ph = sol.panel
    assert sol.width + 4 <= 75 + 1e-6 and sol.height + 4 <= 60 + 1e-6
    assert pw == pytest.approx(sol.width + 4) and ph == pytest.approx(max(sol.height + 4, 58))
    assert sol.occupancy == pytest.approx(inst.total_area / (pw * ph))
    assert json.loads(sol.to_json())["panel"] == pytest.approx([pw, ph])


def test_strip_mode_minimizes_width_at_the_fixed_height(tmp_path):
    inst = load_instance(kit(panel={"height": 45}))
    sol = solve(inst, moves=80, workers=1, seed=1)
    assert sol.problems() == [] and sol.height <= 45 + 1e-6
    assert sol.panel == pytest.approx((sol.width, 45))
    # the same through the CLI flag, on a free kit; verify needs the same flag. The strip is taller
    # than all four boards stacked (at most 140), so the layout cannot fill it and the occupancy
    # over the strip differs from the one over the layout's own box
    path = tmp_path / "k.json"
    path.write_text(json.dumps(kit()))
    out = tmp_path / "s.json"
    p = run_cli("solve", path, "--strip-height", 200, "--moves", 40, "--workers", 1, "--out", out, "--quiet")
    assert p.returncode == 0, p.stderr
    assert json.loads(out.read_text())["panel"][1] == 200
    assert run_cli("verify", path, out, "--strip-height", 200).returncode == 0
    assert run_cli("verify", path, out).returncode == 1   # without it the reported occupancy is wrong


def test_jagua_strip_height_is_strip_mode():
    d = {"name": "j", "strip_height": 12, "items": [
        {"id": 0, "demand": 3, "allowed_orientations": [0, 90], "shape": {"type": "simple_polygon",
                                                                          "data": [[0, 0], [10, 0], [10, 5], [0, 5]]}}]}
    sol = solve(load_instance(d), moves=30, workers=1)
    assert sol.problems() == [] and sol.height <= 12 + 1e-9 and sol.panel[1] == 12


@pytest.mark.parametrize("extra, message", [
    ({"panel": {"max_width": 35, "max_height": 35}}, "item 'a': can never fit the panel"),
    ({"panel": {"max_width": 60, "max_height": 40}}, "exceeds the panel's room"),
    ({"panel": {"height": 20}}, "item 'a': can never fit"),
    ({"panel": {"max_width": 300, "max_height": 300}, "margin": 150}, "leaves no room"),
    ({"panel": {"min_width": 50, "max_width": 40}}, "larger than max_width"),
    ({"panel": {"height": 50, "max_width": 10}}, "excludes min/max"),
    ({"panel": {"depth": 3}}, "unknown"),
])
def test_unsatisfiable_or_bad_panels_are_input_errors(tmp_path, extra, message):
    with pytest.raises(InputError, match=message):
        load_instance(kit(**extra))
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(kit(**extra)))
    p = run_cli("solve", path, "--moves", 5)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_verify_flags_a_layout_outside_the_panel(tmp_path):
    inst = load_instance(kit(panel={"max_width": 200, "max_height": 40}))
    # the four boards in a row along y: 25 + 25 + 30 + 30 high
    import numpy as np

    layout = Layout(np.zeros(4), np.array([[0, 0], [0, 26], [0, 52], [0, 83]], float))
    assert any("exceeds the panel" in p for p in make_solution(inst, layout).problems())


def test_free_examples_still_report_the_bounding_box():
    sol = solve(load_instance(EXAMPLES / "pcb4.json"), moves=20, workers=1)
    assert sol.panel == pytest.approx((sol.width, sol.height))
