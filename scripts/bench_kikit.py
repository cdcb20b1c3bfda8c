"""Nested KiKit panels against KiKit's own grid: the boards' panel area side by side.

For each shipped example board (examples/kicad/) and copy count, KiKit panelizes it twice with
the same spacing: as a grid (every rows x cols = copies, boards at 0 and at 90 degrees: the
best grid a user could ask for) and with hybridnest's
layout plugin at the given budget. Both panels are read back from their Edge.Cuts, verified
against the kit (`hybridnest verify`; for the grid with the spacing less GRID_SLACK_MM, since
KiKit spaces a grid's boxes exactly `space` apart and KiCad's nanometre rounding of a turned
board can take a nanometre off) and measured by the bounding box of their boards (no
frame: KiKit's rails would add the same strips to both).

    python scripts/bench_kikit.py --budget 30 --copies 6,12 --out benchmarks/results/kikit.csv
    python scripts/bench_kikit.py --budget 30 --copies 6,12 --max-side 200 --out benchmarks/results/kikit_200.csv

Without bounds the smallest box of a few boards is one long row; --max-side S keeps both sides
of the boards' extent within S mm (a fab's panel less its rails), for the grids and the plugin.

Needs KiCad's pcbnew and KiKit in this interpreter (README: Nested panels in KiKit).
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BOARDS = ["rounded_holes", "l_board", "round_tab"]
PLUGIN = "hybridnest.kikit_layout.NestedLayout"
GRID_SLACK_MM = 1e-4


def kikit(board: Path, panel: Path, layout: str) -> None:
    r = subprocess.run([sys.executable, "-c", "from kikit.ui import cli; cli()", "panelize", "--layout", layout,
                        "--tabs", "type: none", "--cuts", "type: none", "--framing", "type: none",
                        "--post", "reconstructarcs: true", str(board), str(panel)], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"kikit failed on {board.name}: {r.stdout[-500:]}{r.stderr[-500:]}")


def verified_area(kit: Path, panel: Path) -> tuple[float, float]:
    """(width, height) of the panel's boards, after `hybridnest verify` accepted them."""
    r = subprocess.run([sys.executable, "-m", "hybridnest", "verify", str(kit), str(panel)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{panel.name} does not verify: {r.stdout}{r.stderr}")
    w, h = r.stdout.split("valid, ", 1)[1].split(",", 1)[0].split(" x ")
    return float(w), float(h)


def grids(copies: int) -> list[tuple[int, int]]:
    """Every rows x cols of exactly `copies` boards: KiKit's grid fills all its cells."""
    return [(r, copies // r) for r in range(1, copies + 1) if copies % r == 0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--budget", type=float, default=30.0, help="hybridnest's search budget per panel (s)")
    ap.add_argument("--copies", default="6,12")
    ap.add_argument("--spacing", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-side", type=float, default=None, help="bound (mm) on both sides of the boards' extent")
    ap.add_argument("--out", default=None, help="CSV of the rows")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name in BOARDS:
            board = ROOT / "examples" / "kicad" / f"{name}.kicad_pcb"
            for copies in map(int, args.copies.split(",")):
                kit, grid_kit = (tmp / f"{name}_{copies}{tag}.json" for tag in ("", "_grid"))
                for path, spacing in ((kit, args.spacing), (grid_kit, args.spacing - GRID_SLACK_MM)):
                    subprocess.run([sys.executable, "-m", "hybridnest", "import", str(board), "-o", str(path),
                                    "--quantity", str(copies), "--spacing", str(spacing)], check=True,
                                   capture_output=True)
                best_grid = None
                for r, c in grids(copies):
                    for rotation in (0, 90):
                        panel = tmp / f"grid_{name}_{r}x{c}_{rotation}.kicad_pcb"
                        kikit(board, panel, f"grid; rows: {r}; cols: {c}; space: {args.spacing}mm; rotation: {rotation}deg")
                        w, h = verified_area(grid_kit, panel)
                        if args.max_side is not None and max(w, h) > args.max_side:
                            continue
                        if best_grid is None or w * h < best_grid[0]:
                            best_grid = (w * h, f"{r}x{c} at {rotation} deg", w, h)
                if best_grid is None:
                    raise SystemExit(f"no grid of {copies} {name} boards fits {args.max_side} mm")
                bounds = "" if args.max_side is None else f", max-width={args.max_side}, max-height={args.max_side}"
                nested = tmp / f"nested_{name}_{copies}.kicad_pcb"
                kikit(board, nested, f"plugin; code: {PLUGIN}; arg: copies={copies}, budget={args.budget}s, "
                                     f"seed={args.seed}{bounds}; space: {args.spacing}mm")
                w, h = verified_area(kit, nested)
                rows.append({"board": name, "copies": copies, "grid": best_grid[1],
                             "grid_mm2": round(best_grid[0], 1), "nested_mm2": round(w * h, 1),
                             "nested_size": f"{w:.1f} x {h:.1f}", "ratio": round(w * h / best_grid[0], 4)})
                print(rows[-1], flush=True)
    print(f"\n| board | copies | KiKit grid (best) | grid mm² | nested (hybridnest, {args.budget:g} s) | nested mm² | nested / grid |")
    print("|---|---:|---|---:|---|---:|---:|")
    for r in rows:
        print(f"| {r['board']} | {r['copies']} | {r['grid']} | {r['grid_mm2']:.0f} | {r['nested_size']} | "
              f"{r['nested_mm2']:.0f} | {r['ratio']:.3f} |")
    if args.out:
        with open(args.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
