"""DXF / SVG / GeoJSON / WKT import, export, and the round trip through a solve."""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import shapely

ezdxf = pytest.importorskip("ezdxf")

from hybridnest import load_instance  # noqa: E402
from hybridnest.errors import InputError  # noqa: E402
from hybridnest.importers import dxf_loops, import_kit, svg_loops  # noqa: E402


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hybridnest", *args], capture_output=True, text=True, cwd=cwd)


def dxf(path, build, units=4):
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = units
    build(doc.modelspace())
    doc.saveas(path)
    return path


def rounded_board(msp):
    # 40 x 20 with one rounded corner (bulge 1 = half circle? tan(90deg/4) for a quarter arc)
    b = math.tan(math.radians(90) / 4)
    msp.add_lwpolyline([(0, 0, 0), (35, 0, b), (40, 5, 0), (40, 20, 0), (0, 20, 0)], format="xyb", close=True)
    msp.add_circle((10, 10), 3)                       # a mounting hole


def chained_board(msp):
    # U outline from LINEs and one ARC, drawn in scrambled order and directions
    msp.add_line((0, 0), (30, 0))
    msp.add_line((30, 25), (30, 0))
    msp.add_arc((25, 25), 5, 0, 180)                  # (30,25) -> (20,25)
    msp.add_line((20, 25), (20, 10))
    msp.add_line((20, 10), (10, 10))
    msp.add_line((10, 10), (10, 30))
    msp.add_line((10, 30), (0, 30))
    msp.add_line((0, 30), (0, 0))


def spline_board(msp):
    pts = [(12 * math.cos(t), 8 * math.sin(t) + 2 * math.sin(3 * t)) for t in np.linspace(0, 2 * math.pi, 9)[:-1]]
    msp.add_spline(pts).closed = True


def test_dxf_import_entities_units_and_holes(tmp_path):
    doc = import_kit([str(dxf(tmp_path / "rounded.dxf", rounded_board)),
                      str(dxf(tmp_path / "chained.dxf", chained_board)),
                      str(dxf(tmp_path / "spline.dxf", spline_board))], quantity=2, spacing=1.5)
    items = {it["id"]: it for it in doc["items"]}
    assert set(items) == {"rounded", "chained", "spline"} and doc["units"] == "mm" and doc["spacing"] == 1.5
    r = shapely.Polygon(items["rounded"]["outline"], items["rounded"]["holes"])
    corner = 25 - 25 * math.pi / 4                     # the square corner minus the quarter disc
    assert r.area == pytest.approx(800 - corner - math.pi * 9, rel=2e-3)
    u = shapely.Polygon(items["chained"]["outline"])
    assert u.is_valid and u.area == pytest.approx(300 + 100 + 250 + 12.5 * math.pi, rel=1e-3)
    assert shapely.Polygon(items["spline"]["outline"]).is_valid
    assert all(it["quantity"] == 2 for it in items.values())
    # inches are read as millimetres
    inch = import_kit([str(dxf(tmp_path / "inch.dxf", lambda m: m.add_lwpolyline(
        [(0, 0), (2, 0), (2, 1), (0, 1)], close=True), units=1))])
    assert shapely.Polygon(inch["items"][0]["outline"]).area == pytest.approx(2 * 1 * 25.4 ** 2)


def test_dxf_errors(tmp_path):
    def open_chain(msp):
        msp.add_line((0, 0), (10, 0))
        msp.add_line((10, 0), (10, 10))
        msp.add_line((10, 10), (0, 10.5))

    def two_boards(msp):
        msp.add_lwpolyline([(0, 0), (10, 0), (10, 10), (0, 10)], close=True)
        msp.add_lwpolyline([(20, 0), (30, 0), (30, 10), (20, 10)], close=True)

    with pytest.raises(InputError, match="open outline.*gap"):
        import_kit([str(dxf(tmp_path / "open.dxf", open_chain))])
    two = str(dxf(tmp_path / "two.dxf", two_boards))
    with pytest.raises(InputError, match="2 disjoint outlines.*--split"):
        import_kit([two])
    assert [it["id"] for it in import_kit([two], split=True)["items"]] == ["two_1", "two_2"]
    bad = tmp_path / "bad.dxf"
    bad.write_text("not a dxf")
    for args in ([str(bad)], [str(tmp_path / "open.dxf")], [two], [str(tmp_path / "x.step")]):
        p = cli("import", *args, "-o", str(tmp_path / "k.json"), cwd=tmp_path)
        assert p.returncode == 2 and p.stderr.startswith("hybridnest: error:") and p.stderr.count("\n") == 1


def test_svg_geojson_wkt(tmp_path):
    svg = tmp_path / "b.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="50mm" height="30mm" viewBox="0 0 50 30">'
                   '<g transform="translate(5,5)"><path fill-rule="evenodd" d="M0 0 H40 V20 A4 4 0 0 1 36 24 H0 Z '
                   'M10 8 h6 v6 h-6 Z"/></g></svg>')
    loops = svg_loops(svg, 0.01)
    areas = sorted(abs(shapely.Polygon(lp).area) for lp in loops)
    assert areas[0] == pytest.approx(36, rel=1e-3)
    assert areas[1] == pytest.approx(40 * 24 - 16 + 4 * math.pi, rel=1e-3)   # mm, not px
    kit = import_kit([str(svg)])
    assert len(kit["items"][0]["holes"]) == 1
    gj = tmp_path / "g.geojson"
    gj.write_text(json.dumps({"type": "Polygon", "coordinates": [[[0, 0], [9, 0], [9, 9], [0, 9], [0, 0]],
                                                                   [[2, 2], [2, 4], [4, 4], [4, 2], [2, 2]]]}))
    assert len(import_kit([str(gj)])["items"][0]["holes"]) == 1
    wkt = tmp_path / "m.wkt"
    wkt.write_text("MULTIPOLYGON (((0 0, 5 0, 5 5, 0 5, 0 0)), ((9 0, 12 0, 12 3, 9 0)))")
    with pytest.raises(InputError, match="2 disjoint"):
        import_kit([str(wkt)])


def test_round_trip_import_solve_export(tmp_path):
    files = [str(dxf(tmp_path / "rounded.dxf", rounded_board)), str(dxf(tmp_path / "chained.dxf", chained_board))]
    kit = tmp_path / "kit.json"
    assert cli("import", *files, "--quantity", "2", "--spacing", "1", "-o", str(kit), cwd=tmp_path).returncode == 0
    sol = tmp_path / "kit.solution.json"
    p = cli("solve", str(kit), "--moves", "20", "--workers", "1", "--out", str(sol), "--quiet", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    inst = load_instance(kit)
    placed = json.loads(sol.read_text())["placements"]
    for ext in ("dxf", "svg", "csv"):
        out = tmp_path / f"panel.{ext}"
        p = cli("export", str(kit), str(sol), "-o", str(out), "--rails", "5", cwd=tmp_path)
        assert p.returncode == 0, p.stderr
    # re-import the exported drawings: every placed outline and hole, plus the panel (+ 2 rails)
    from hybridnest.layout import placed_rings
    from hybridnest.solution import load_solution

    s = load_solution(inst, sol)
    want = sorted(abs(shapely.Polygon(r).area) for c in range(len(inst.copies)) for r in placed_rings(inst, s.layout, c))
    panel = s.width * s.height
    got_dxf = sorted(abs(shapely.Polygon(lp).area) for lp in dxf_loops(tmp_path / "panel.dxf", 0.01))
    assert np.allclose(sorted(want + [panel, 5 * s.width, 5 * s.width]), got_dxf, rtol=1e-6)
    got_svg = sorted(abs(shapely.Polygon(lp).area) for lp in svg_loops(tmp_path / "panel.svg", 0.01))
    assert np.allclose(sorted(want + [panel]), got_svg, rtol=5e-6)   # svgelements: mm to px off by 5e-7
    rows = list(csv.DictReader(open(tmp_path / "panel.csv")))
    assert len(rows) == len(placed) == 4
    assert all(float(r["x"]) == pytest.approx(p["translation"][0], abs=1e-6) for r, p in zip(rows, placed))
    # exporting a solution that does not belong to the kit is refused
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"name": "o", "items": [{"id": "x", "outline": [[0, 0], [1, 0], [0, 1]]}]}))
    assert cli("export", str(other), str(sol), "-o", str(tmp_path / "o.csv"), cwd=tmp_path).returncode == 2
