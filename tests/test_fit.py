"""Placements read back from a drawing (hybridnest.fit): a rigid motion of an outline is
recovered from a differently sampled copy of it, and `hybridnest verify KIT PANEL.kicad_pcb`
accepts a panel drawing of a valid layout and rejects one that misses or adds a board. (The
round trip through a real KiKit is tests/test_kikit.py.)"""

import subprocess
import sys

import numpy as np
from hypothesis import given, strategies as st

from hybridnest import load_instance, solve
from hybridnest.fit import fit_ring
from hybridnest.geometry import rotate
from hybridnest.layout import placed_rings

from conftest import star


def resampled(ring: np.ndarray, pieces: int, start: int) -> np.ndarray:
    """The same outline with every edge cut into `pieces`, starting at another vertex."""
    t = np.arange(pieces)[:, None] / pieces
    b = np.roll(ring, -1, axis=0)
    dense = (ring[:, None, :] * (1 - t) + b[:, None, :] * t).reshape(-1, 2)
    return np.roll(dense, -start * pieces, axis=0)


@given(seed=st.integers(0, 10_000), angle=st.floats(0, 360), dx=st.floats(-500, 500),
       dy=st.floats(-500, 500), pieces=st.integers(1, 4), start=st.integers(0, 11))
def test_fit_recovers_a_rigid_motion_from_another_sampling(seed, angle, dx, dy, pieces, start):
    item = star(12, seed)
    board = resampled(rotate(item, angle) + [dx, dy], pieces, start)
    rot, t, misfit = fit_ring(item, board)
    assert misfit < 1e-6
    assert np.abs(rotate(item, rot) + t - (rotate(item, angle) + [dx, dy])).max() < 1e-6


def kicad_panel(path, rings_per_board) -> None:
    """A minimal .kicad_pcb whose Edge.Cuts holds each board as polygons (KiCad's y down)."""
    polys = "".join(
        "  (gr_poly (pts " + " ".join(f"(xy {x:.9f} {-y:.9f})" for x, y in ring) + ') (layer "Edge.Cuts") (width 0.1))\n'
        for rings in rings_per_board for ring in rings)
    path.write_text(f"(kicad_pcb (version 20240108) (generator test)\n{polys})\n")


def verify(kit, panel) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hybridnest", "verify", str(kit), str(panel)],
                          capture_output=True, text=True)


def test_verify_reads_a_panel_drawing(small_kit, tmp_path):
    inst = load_instance(small_kit)
    sol = solve(inst, moves=300, workers=1, seed=0)
    boards = [placed_rings(inst, sol.layout, c) for c in range(len(inst.copies))]
    panel = tmp_path / "panel.kicad_pcb"
    kicad_panel(panel, [[r + [100.0, 50.0] for r in rings] for rings in boards])  # anywhere on the page
    r = verify(small_kit, panel)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"occupancy {sol.occupancy:.4%}" in r.stdout

    kicad_panel(panel, boards[1:])
    r = verify(small_kit, panel)
    assert r.returncode == 1 and "missing copies: 'a' x1" in r.stdout

    kicad_panel(panel, boards + [[boards[0][0] + [0.0, 500.0]]])
    r = verify(small_kit, panel)
    assert r.returncode == 1 and "more than 1 copies of 'a'" in r.stdout

    kicad_panel(panel, boards[:-1] + [[np.array([[0, 0], [7, 0], [7, 7], [0, 7.0]]) + [0.0, 500.0]]])
    r = verify(small_kit, panel)
    assert r.returncode == 1 and "is none of the kit's items" in r.stdout
