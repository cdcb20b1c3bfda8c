"""The KiKit round trip with a real KiCad: shipped .kicad_pcb boards -> hybridnest's layout plugin
(and the several-boards helper) -> a KiKit panel -> its Edge.Cuts read back board by board ->
`hybridnest verify` against the kit, with the spacing KiKit was given.

Needs KiCad's pcbnew and KiKit in the interpreter running the tests; CI installs both
(.ci/run), and there a missing pcbnew fails instead of skipping."""

import os
import re
import subprocess
import sys

import pytest

from conftest import EXAMPLES

try:
    import pcbnew  # noqa: F401
    import kikit.panelize  # noqa: F401
except ImportError as e:
    if os.environ.get("CI") == "true":
        raise RuntimeError(f"CI must run the KiKit round trip, but {e}: see .ci/run") from None
    pytest.skip(f"needs KiCad's pcbnew and KiKit ({e})", allow_module_level=True)

BOARDS = EXAMPLES / "kicad"
NAMES = ["rounded_holes", "l_board", "round_tab"]
PLUGIN = "hybridnest.kikit_layout.NestedLayout"


def hybridnest(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hybridnest", *args], capture_output=True, text=True)


def kikit_panelize(board, panel, layout: str, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", "from kikit.ui import cli; cli()", "panelize",
                           "--layout", layout, "--post", "reconstructarcs: true", *extra,
                           str(board), str(panel)], capture_output=True, text=True)


def numbers(verify_output: str) -> list[float]:
    """Width, height and occupancy (%) from `hybridnest verify`'s line."""
    return [float(x) for x in re.findall(r"[\d.]+(?=[ %,]|$)", verify_output.split("valid, ", 1)[1])]


def kit_of(tmp_path, names, copies: int, spacing: float):
    kit = tmp_path / "kit.json"
    r = hybridnest("import", *(str(BOARDS / f"{n}.kicad_pcb") for n in names), "-o", str(kit),
                   "--quantity", str(copies), "--spacing", str(spacing))
    assert r.returncode == 0, r.stderr
    return kit


@pytest.mark.parametrize("name", NAMES)
def test_layout_plugin_round_trip(tmp_path, name):
    panel = tmp_path / "panel.kicad_pcb"
    r = kikit_panelize(BOARDS / f"{name}.kicad_pcb", panel,
                       f"plugin; code: {PLUGIN}; arg: copies=4, budget=2s, seed=1; space: 2mm",
                       "--tabs", "type: none", "--cuts", "type: none", "--framing", "type: none")
    assert r.returncode == 0, r.stdout + r.stderr
    v = hybridnest("verify", str(kit_of(tmp_path, [name], 4, 2.0)), str(panel))
    assert v.returncode == 0 and "valid" in v.stdout, v.stdout + v.stderr


def test_quarter_turned_boards_read_back_at_their_allowed_rotations(tmp_path):
    """A board read back from a panel is fitted to ~3e-5 degrees; a kit that allows quarter turns
    only must still accept the quarter turns the plugin placed (rotation-step=90)."""
    import json

    panel = tmp_path / "panel.kicad_pcb"
    r = kikit_panelize(BOARDS / "rounded_holes.kicad_pcb", panel,
                       f"plugin; code: {PLUGIN}; arg: copies=6, budget=3s, seed=2, rotation-step=90; space: 2mm",
                       "--tabs", "type: none", "--cuts", "type: none", "--framing", "type: none")
    assert r.returncode == 0, r.stdout + r.stderr
    kit = kit_of(tmp_path, ["rounded_holes"], 6, 2.0)
    doc = json.loads(kit.read_text())
    for item in doc["items"]:
        item["rotations"] = [0, 90, 180, 270]
    kit.write_text(json.dumps(doc))
    v = hybridnest("verify", str(kit), str(panel))
    assert v.returncode == 0 and "valid" in v.stdout, v.stdout + v.stderr


def test_several_boards_in_one_panel(tmp_path):
    from kikit.panelize import Panel

    from hybridnest.kikit_layout import nest_boards

    panel_file = tmp_path / "mixed.kicad_pcb"
    panel = Panel(str(panel_file))
    substrates = nest_boards(panel, {BOARDS / f"{n}.kicad_pcb": 2 for n in NAMES}, spacing=2.0,
                             budget=2.0, out=tmp_path / "mixed.solution.json")
    panel.save(reconstructArcs=True)
    assert len(substrates) == 6
    kit = str(kit_of(tmp_path, NAMES, 2, 2.0))
    from_panel = hybridnest("verify", kit, str(panel_file))
    assert from_panel.returncode == 0, from_panel.stdout + from_panel.stderr
    # the panel holds the very layout the solve returned (to the fit's precision)
    from_solve = hybridnest("verify", kit, str(tmp_path / "mixed.solution.json"))
    assert numbers(from_panel.stdout) == pytest.approx(numbers(from_solve.stdout), rel=1e-5)
    # and a kit asking for other spacing or copies does not accept it
    assert hybridnest("verify", str(kit_of(tmp_path, NAMES, 2, 2.5)), str(panel_file)).returncode == 1
    assert hybridnest("verify", str(kit_of(tmp_path, NAMES, 3, 2.0)), str(panel_file)).returncode == 1


@pytest.mark.parametrize("seed", range(4))
def test_kikit_frame_tabs_and_cuts_hold_a_nested_layout_together(tmp_path, seed):
    from hybridnest.geometry import signed_area
    from hybridnest.importers import import_file

    panel = tmp_path / "framed.kicad_pcb"
    r = kikit_panelize(BOARDS / "l_board.kicad_pcb", panel,
                       f"plugin; code: {PLUGIN}; arg: copies=4, budget=2s, seed={seed}; space: 3mm",
                       "--tabs", "type: plugin; code: hybridnest.kikit_layout.NestedTabs; width: 3mm; spacing: 25mm",
                       "--cuts", "mousebites; drill: 0.5mm; spacing: 0.8mm",
                       "--framing", "railstb; width: 5mm; space: 3mm")
    assert r.returncode == 0, r.stdout + r.stderr
    # one piece: every board is tabbed to a neighbour or a rail (where the outlines face each
    # other, not where overlapping bounding boxes say) ...
    (outline, holes), = import_file(panel, split=True)
    # ... and no tab cut into a board: each board's mounting hole is whole
    (_, (hole,)), = import_file(BOARDS / "l_board.kicad_pcb")
    whole = [h for h in holes if abs(abs(signed_area(h)) - abs(signed_area(hole))) < 1e-3]
    assert len(whole) == 4


@pytest.mark.parametrize("arg, message", [("budget=2s", "copies=N"), ("copies=2, speed=3", "'speed=3'"),
                                          ("copies=two", "'two' is not a valid value")])
def test_bad_plugin_arguments_are_one_line_errors(tmp_path, arg, message):
    r = kikit_panelize(BOARDS / "l_board.kicad_pcb", tmp_path / "p.kicad_pcb",
                       f"plugin; code: {PLUGIN}; arg: {arg}; space: 2mm")
    assert r.returncode != 0 and message in r.stdout + r.stderr and "Traceback" not in r.stdout + r.stderr
