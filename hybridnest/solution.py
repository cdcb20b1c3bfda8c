"""Solutions: the layout of an instance plus run statistics; JSON out and in (DESIGN §2).

`width`, `height` and `occupancy` are always recomputed from the placements.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .constants import INDENTED_JSON_COPIES, OCCUPANCY_DECIMALS
from .errors import InputError, SolutionMismatch, read_json
from .instance import Instance
from .layout import Layout, bounding_box, normalized, occupancy, panel_dims

FORMAT = "hybridnest-solution/1"


@dataclass
class Solution:
    instance: Instance
    layout: Layout
    stats: dict = field(default_factory=dict)

    @property
    def width(self) -> float:
        b = bounding_box(self.instance, self.layout)
        return float(b[2] - b[0])

    @property
    def height(self) -> float:
        b = bounding_box(self.instance, self.layout)
        return float(b[3] - b[1])

    @property
    def occupancy(self) -> float:
        return float(occupancy(self.instance, self.layout))

    @property
    def placements(self) -> list[dict]:
        ids = [self.instance.items[k].id for k in self.instance.copies]
        return [{"item": i, "rotation": float(r), "translation": [float(x), float(y)]}
                for i, r, (x, y) in zip(ids, self.layout.rotation, self.layout.translation)]

    @property
    def panel(self) -> tuple[float, float]:
        """Panel width and height: the bounding box plus margins, padded to the panel's minimum
        sizes; in strip mode the fixed height (hybridnest.panel)."""
        return panel_dims(self.instance, self.layout)

    def to_dict(self) -> dict:
        return {"format": FORMAT, "instance": self.instance.name, "width": self.width,
                "height": self.height, "panel": list(self.panel),
                "occupancy": round(self.occupancy, OCCUPANCY_DECIMALS),
                "placements": self.placements, "stats": self.stats}

    def to_json(self) -> str:
        indent = 1 if len(self.layout.rotation) <= INDENTED_JSON_COPIES else None
        return json.dumps(self.to_dict(), indent=indent)

    def to_svg(self) -> str:
        from .render import layout_svg

        return layout_svg(self.instance, self.layout)

    def problems(self) -> list[str]:
        from .verify import layout_problems

        return layout_problems(self.instance, self.layout)


def make_solution(inst: Instance, layout: Layout, stats: dict | None = None) -> Solution:
    """A solution whose layout's bounding box starts at the origin."""
    return Solution(inst, normalized(inst, layout), dict(stats or {}))


def solution_from_dict(inst: Instance, d: Any, where: str = "solution") -> Solution:
    """Read placements back (one per copy, matched to items by id)."""
    if not isinstance(d, dict) or not isinstance(d.get("placements"), list):
        raise InputError(f"{where}: expected an object with a 'placements' list")
    want = {it.id: it.quantity for it in inst.items}
    pools: dict[str, list] = {it.id: [] for it in inst.items}
    for n, p in enumerate(d["placements"]):
        try:
            item, rot, (x, y) = p["item"], float(p["rotation"]), p["translation"]
            x, y = float(x), float(y)
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{where}: placement {n}: expected item, rotation, translation [x, y]") from None
        if str(item) not in pools:
            raise SolutionMismatch(f"{where}: placement {n}: unknown item {item!r}")
        if not all(np.isfinite([rot, x, y])):
            raise InputError(f"{where}: placement {n}: non-finite number")
        pools[str(item)].append((rot, x, y))
    for item_id, q in want.items():
        if len(pools[item_id]) != q:
            raise SolutionMismatch(f"{where}: item {item_id!r} has {len(pools[item_id])} placements, needs {q}")
    rows = [pools[inst.items[k].id].pop(0) for k in inst.copies]
    arr = np.array(rows, dtype=np.float64).reshape(-1, 3)
    return Solution(inst, Layout(arr[:, 0] % 360.0, arr[:, 1:].copy()), dict(d.get("stats") or {}))


def load_solution(inst: Instance, path: str | Path) -> Solution:
    path = Path(path)
    return solution_from_dict(inst, read_json(path), str(path))


def check_solution_file(inst: Instance, path: str | Path) -> tuple[Solution | None, list[str]]:
    """Independent check of a solution file: every copy placed, no overlap or spacing breach,
    and the reported width, height and occupancy match the placements. Unreadable files raise
    InputError."""
    try:
        sol = load_solution(inst, path)
    except SolutionMismatch as e:
        return None, [str(e)]
    raw = read_json(path)
    problems = [f"{path}: {p}" for p in sol.problems()]
    for key, value in (("width", sol.width), ("height", sol.height), ("occupancy", sol.occupancy)):
        if key in raw:
            try:
                ok = abs(float(raw[key]) - value) <= 1e-6 * max(abs(value), 1e-12) + 1e-6
            except (TypeError, ValueError):
                ok = False
            if not ok:
                problems.append(f"{path}: reported {key} {raw[key]!r} but the placements give {value:.9g}")
    return sol, problems


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write via a temporary file and rename, so a reader never sees half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent or ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if isinstance(data, bytes) else "w") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
