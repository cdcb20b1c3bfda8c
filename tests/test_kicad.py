"""KiCad board import (.kicad_pcb): the shipped example boards' outlines and holes, footprint
graphics placed by their footprint, KiCad's y-down axis turned into ours, and the one-line
errors (no Edge.Cuts, an open outline, a file of another format)."""

import math
import subprocess
import sys

import numpy as np
import pytest
import shapely

from hybridnest.errors import InputError
from hybridnest.importers import import_kit
from hybridnest.kicad import _arc_points

from conftest import EXAMPLES

BOARDS = EXAMPLES / "kicad"


def board(kit: dict) -> shapely.Polygon:
    (item,) = kit["items"]
    return shapely.Polygon(item["outline"], item.get("holes", []))


def test_rounded_board_with_mounting_holes():
    kit = import_kit([str(BOARDS / "rounded_holes.kicad_pcb")], quantity=4, spacing=2.0)
    p = board(kit)
    corners = 4 * (3.0 ** 2 - math.pi * 3.0 ** 2 / 4)
    holes = 4 * math.pi * 1.6 ** 2
    assert p.is_valid and p.bounds == pytest.approx((0, 0, 50, 30), abs=1e-6)
    assert p.area == pytest.approx(50 * 30 - corners - holes, rel=1e-3)   # flattened to 0.01 mm
    centres = sorted(tuple(np.round(np.mean(h.coords[:-1], axis=0), 6)) for h in p.interiors)
    assert centres == [(4, 4), (4, 26), (46, 4), (46, 26)]
    assert kit["items"][0]["quantity"] == 4 and kit["spacing"] == 2.0 and kit["units"] == "mm"


def test_footprint_graphics_are_placed_by_their_footprint():
    # the hole is drawn 2 mm right of a footprint at (9, 31) turned by 90 degrees: on the board
    # it lies 2 mm above the footprint's origin (KiCad turns counter-clockwise on screen)
    p = board(import_kit([str(BOARDS / "l_board.kicad_pcb")]))
    (hole,) = p.interiors
    assert np.mean(hole.coords[:-1], axis=0) == pytest.approx([9, 33], abs=1e-6)
    assert p.exterior.is_ccw and p.area == pytest.approx(40 * 40 - 22 * 22 - math.pi * 1.6 ** 2, rel=1e-3)


def test_round_board_with_a_tab_turns_y_up():
    p = board(import_kit([str(BOARDS / "round_tab.kicad_pcb")]))
    x0, y0, x1, y1 = p.bounds
    assert (x1, y0, y1) == pytest.approx((30, -20, 20), abs=0.02) and x0 == pytest.approx(-20, abs=0.02)
    assert p.area == pytest.approx(math.pi * 400 + 6 * (30 - math.sqrt(400 - 9)), rel=2e-3)


def test_arcs_stay_within_the_tolerance_and_keep_their_ends():
    start, mid, end = np.array([10.0, 0.0]), np.array([0.0, 10.0]), np.array([-10.0, 0.0])
    pts = _arc_points(start, mid, end, 0.01)
    assert (pts[0] == start).all() and (pts[-1] == end).all() and (pts[:, 1] >= -1e-12).all()
    chords = (pts[:-1] + pts[1:]) / 2
    assert (10 - np.hypot(*chords.T)).max() <= 0.01 + 1e-12


def write(path, graphics: str):
    path.write_text(f'(kicad_pcb (version 20221018) (generator pcbnew)\n{graphics}\n)\n')
    return str(path)


def test_errors_are_one_line_with_exit_2(tmp_path):
    silk_only = write(tmp_path / "silk.kicad_pcb",
                      '(gr_line (start 0 0) (end 10 0) (layer "F.SilkS") (width 0.1))')
    with pytest.raises(InputError, match="no board outline.*Edge.Cuts"):
        import_kit([silk_only])
    open_edge = write(tmp_path / "open.kicad_pcb", "\n".join(
        f'(gr_line (start {a}) (end {b}) (layer "Edge.Cuts") (stroke (width 0.1) (type default)))'
        for a, b in (("0 0", "10 0"), ("10 0", "10 10"), ("10 10", "0 10.5"))))
    with pytest.raises(InputError, match=r"open outline.*\(0, 10\.5\).*gap"):   # KiCad's own coordinates
        import_kit([open_edge])
    dxf_text = tmp_path / "board.kicad_pcb"
    dxf_text.write_text("0\nSECTION\n2\nENTITIES\n0\nENDSEC\n0\nEOF\n")
    with pytest.raises(InputError, match="not a KiCad board"):
        import_kit([str(dxf_text)])
    broken = write(tmp_path / "broken.kicad_pcb", '(gr_line (start 0 0) (end 10 0)')
    with pytest.raises(InputError, match="cannot read the KiCad board"):
        import_kit([broken])
    short_curve = write(tmp_path / "curve.kicad_pcb",
                        '(gr_curve (pts (xy 0 0) (xy 5 5)) (layer "Edge.Cuts") (width 0.1))')
    bad_number = write(tmp_path / "number.kicad_pcb",
                       '(gr_line (start 0 zero) (end 10 0) (layer "Edge.Cuts") (width 0.1))')
    for malformed in (short_curve, bad_number):
        with pytest.raises(InputError, match="a malformed gr_"):
            import_kit([malformed])
    for path in (silk_only, open_edge, str(dxf_text), broken, short_curve, bad_number):
        p = subprocess.run([sys.executable, "-m", "hybridnest", "import", path, "-o", str(tmp_path / "k.json")],
                           capture_output=True, text=True, cwd=tmp_path)
        assert p.returncode == 2 and p.stderr.startswith("hybridnest: error:") and p.stderr.count("\n") == 1


def test_several_boards_into_one_kit_with_quantities(tmp_path):
    kit = import_kit([str(BOARDS / f"{b}.kicad_pcb") for b in ("rounded_holes", "l_board", "round_tab")],
                     quantity=3, spacing=2.0)
    assert [it["id"] for it in kit["items"]] == ["rounded_holes", "l_board", "round_tab"]
    assert all(it["quantity"] == 3 for it in kit["items"])
