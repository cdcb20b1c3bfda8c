"""Write the wide tier benchmarks/wide/ (deterministic): kits of many distinct outlines in one or
two copies each, as a user sends who nests a whole sheet of different parts. Every other tier
has at most 8 distinct outlines (P8, M); here the greedy's strips and the search's cost per
distinct item show (benchmarks/README.md, "Strips").

- wide_064: the 32 outlines of P8's kits p8_00-p8_03, two copies each;
- wide_120: the 120 outlines of all 15 P8 kits, one copy each;
- wide_228: 150 random star-shaped outlines of 6-39 vertices and 5-20 mm, 1-2 copies each
  (scripts/bench_budget.py's `many` kit, its budget check).

The natural ones are 0.2 apart, the stars 0.3 mm. No dataset needed: the P8 kits are read from
benchmarks/p8.

    python scripts/make_wide.py [--out benchmarks/wide]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
from bench_budget import many_kit  # noqa: E402
from make_orders import write_kit  # noqa: E402

P8 = ROOT / "benchmarks" / "p8"
SPACING = 0.2


def p8_outlines(kits: range) -> list[dict]:
    """The items of P8's kits `kits`, in order, ids made unique by their kit."""
    return [{"id": f"{k:02d}_{it['id']}", "outline": it["outline"]}
            for k in kits for it in json.loads((P8 / f"p8_{k:02d}.json").read_text())["items"]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "wide")
    out = ap.parse_args().out
    write_kit(out, {"name": "wide_064", "units": "", "spacing": SPACING,
                    "items": [{**it, "quantity": 2} for it in p8_outlines(range(4))]})
    write_kit(out, {"name": "wide_120", "units": "", "spacing": SPACING, "items": p8_outlines(range(15))})
    many_kit(out / "wide_228.json", "wide_228")


if __name__ == "__main__":
    main()
