"""Write the example KiCad boards examples/kicad/*.kicad_pcb (deterministic): the boards the
KiCad import and the KiKit round trip are tested on, in the KiCad 6 file format that KiCad 6-9
all open.

- rounded_holes: a 50 x 30 mm board with 3 mm rounded corners (lines and arcs) and four 3.2 mm
  mounting holes (circles);
- l_board: an L-shaped board of lines, with a mounting hole drawn inside a footprint turned by
  90 degrees (Edge.Cuts graphics in footprints);
- round_tab: a 40 mm round board with a 10 x 6 mm tab (an arc and three lines).

    python scripts/make_kicad_boards.py [--out examples/kicad]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAYERS = """  (layers
    (0 "F.Cu" signal)
    (31 "B.Cu" signal)
    (32 "B.Adhes" user "B.Adhesive")
    (33 "F.Adhes" user "F.Adhesive")
    (34 "B.Paste" user)
    (35 "F.Paste" user)
    (36 "B.SilkS" user "B.Silkscreen")
    (37 "F.SilkS" user "F.Silkscreen")
    (38 "B.Mask" user)
    (39 "F.Mask" user)
    (40 "Dwgs.User" user "User.Drawings")
    (41 "Cmts.User" user "User.Comments")
    (42 "Eco1.User" user "User.Eco1")
    (43 "Eco2.User" user "User.Eco2")
    (44 "Edge.Cuts" user)
    (45 "Margin" user)
    (46 "B.CrtYd" user "B.Courtyard")
    (47 "F.CrtYd" user "F.Courtyard")
    (48 "B.Fab" user)
    (49 "F.Fab" user)
  )"""


def _xy(p) -> str:
    """Our (x, y up) as KiCad's (x, y down), mm."""
    return f"{p[0]:.4f} {-p[1]:.4f}"


def line(a, b, prefix="gr") -> str:
    return f'  ({prefix}_line (start {_xy(a)}) (end {_xy(b)}) (layer "Edge.Cuts") (width 0.1))'


def arc(a, mid, b, prefix="gr") -> str:
    return f'  ({prefix}_arc (start {_xy(a)}) (mid {_xy(mid)}) (end {_xy(b)}) (layer "Edge.Cuts") (width 0.1))'


def circle(c, r, prefix="gr") -> str:
    return f'  ({prefix}_circle (center {_xy(c)}) (end {_xy((c[0] + r, c[1]))}) (layer "Edge.Cuts") (width 0.1))'


def rounded_holes() -> list[str]:
    w, h, r = 50.0, 30.0, 3.0
    s = r * (1 - 1 / math.sqrt(2))   # a corner arc's midpoint, inset from the corner
    out = [line((r, 0), (w - r, 0)), arc((w - r, 0), (w - s, s), (w, r)),
           line((w, r), (w, h - r)), arc((w, h - r), (w - s, h - s), (w - r, h)),
           line((w - r, h), (r, h)), arc((r, h), (s, h - s), (0, h - r)),
           line((0, h - r), (0, r)), arc((0, r), (s, s), (r, 0))]
    out += [circle((x, y), 1.6) for x in (4.0, w - 4.0) for y in (4.0, h - 4.0)]
    return out


def l_board() -> list[str]:
    pts = [(0, 0), (40, 0), (40, 18), (18, 18), (18, 40), (0, 40)]
    out = [line(a, b) for a, b in zip(pts, pts[1:] + pts[:1])]
    # a mounting-hole footprint at (9, 31) turned by 90 degrees: its hole drawn 2 mm off its origin
    out.append(f'  (footprint "MountingHole" (layer "F.Cu") (at {_xy((9.0, 31.0))} 90)\n'
               f'  {circle((2.0, 0.0), 1.6, prefix="fp")}\n  )')
    return out


def round_tab() -> list[str]:
    r, tw, tl = 20.0, 6.0, 10.0     # radius; the tab's width and how far it reaches past the circle
    y = tw / 2
    x = math.sqrt(r * r - y * y)    # where the tab's sides meet the circle
    return [arc((x, y), (-r, 0.0), (x, -y)), line((x, -y), (r + tl, -y)),
            line((r + tl, -y), (r + tl, y)), line((r + tl, y), (x, y))]


BOARDS = {"rounded_holes": rounded_holes, "l_board": l_board, "round_tab": round_tab}


def board_file(graphics: list[str]) -> str:
    return "\n".join(['(kicad_pcb (version 20211014) (generator pcbnew)', '  (general (thickness 1.6))',
                      '  (paper "A4")', LAYERS, '  (setup (pad_to_mask_clearance 0))', '  (net 0 "")',
                      *graphics, ')']) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "examples" / "kicad"))
    out = Path(ap.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    for name, make in BOARDS.items():
        (out / f"{name}.kicad_pcb").write_text(board_file(make()))
        print(out / f"{name}.kicad_pcb")


if __name__ == "__main__":
    main()
