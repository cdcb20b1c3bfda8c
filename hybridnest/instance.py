"""The problem: items (outline, holes, quantity, allowed rotations), spacing, rotation grid.

Reads the native instance JSON and the jagua-rs / sparrow / ESICUP JSON (DESIGN §2). Every
problem with the input raises `InputError` with a message naming the item and the place.
"""

from __future__ import annotations

import json
import math
import zlib
from functools import cached_property
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from .constants import DEFAULT_ROTATION_BINS, MAX_COORDINATE, MAX_COPIES
from .errors import InputError, read_json
from .geometry import Ring, convex_hull, diameter, oriented, rotate, self_crossing, signed_area
from .panel import Panel

NATIVE_KEYS = {"name", "units", "spacing", "rotation_bins", "items", "panel", "margin", "strip_height"}
NATIVE_ITEM_KEYS = {"id", "outline", "holes", "quantity", "rotations"}
JAGUA_KEYS = {"name", "items", "strip_height", "bin"}
JAGUA_ITEM_KEYS = {"id", "shape", "demand", "allowed_orientations", "dxf", "value", "base_quality", "min_quality"}


@dataclass(frozen=True)
class Item:
    id: str
    outline: Ring                      # CCW, no closing point
    holes: tuple[Ring, ...] = ()       # CW
    quantity: int = 1
    rotations: tuple[float, ...] | None = None   # None: free, on the instance's rotation grid

    @property
    def area(self) -> float:
        return signed_area(self.outline) + sum(signed_area(h) for h in self.holes)

    @property
    def rings(self) -> list[Ring]:
        return [self.outline, *self.holes]

    @property
    def vertices(self) -> int:
        """Vertices of the outline and the holes together."""
        return len(self.outline) + sum(len(h) for h in self.holes)


@dataclass(frozen=True)
class Instance:
    name: str
    items: tuple[Item, ...]
    spacing: float = 0.0
    rotation_bins: int = DEFAULT_ROTATION_BINS
    units: str = ""
    source: str = field(default="", compare=False)
    panel: Panel = Panel()
    margin: float = 0.0

    @cached_property
    def copies(self) -> tuple[int, ...]:
        """The item index of every copy to place, in order."""
        return tuple(k for k, it in enumerate(self.items) for _ in range(it.quantity))

    @cached_property
    def copies_array(self) -> np.ndarray:
        """`copies` as a read-only integer array, for vectorized lookups."""
        out = np.array(self.copies, dtype=np.int64)
        out.flags.writeable = False
        return out

    @cached_property
    def total_area(self) -> float:
        return sum(it.area * it.quantity for it in self.items)

    @cached_property
    def box_memo(self) -> dict[tuple[int, float], np.ndarray]:
        """layout.rotated_box's memo: (item, rotation) -> the turned outline's box."""
        return {}

    @cached_property
    def fingerprint(self) -> int:
        """A stable 32-bit digest of the items' geometry and quantities: the search seeds each
        kit's random stream with it, so a seed's luck is not one stream shared by every kit of a
        benchmark (hybridnest/policy/checkpoints/README.md, "The seed, above all")."""
        digest = 0
        for it in self.items:
            for ring in it.rings:
                digest = zlib.crc32(np.ascontiguousarray(ring, dtype=np.float64).tobytes(), digest)
            digest = zlib.crc32(str(it.quantity).encode(), digest)
        return digest

    @cached_property
    def item_diameters(self) -> np.ndarray:
        """Each item's diameter (its longest vertex-to-vertex distance)."""
        return np.array([diameter(it.outline) for it in self.items])

    @cached_property
    def item_hulls(self) -> tuple[Ring, ...]:
        """Each item's convex hull (counter-clockwise)."""
        return tuple(convex_hull(it.outline) for it in self.items)

    @cached_property
    def item_hull_areas(self) -> np.ndarray:
        """The area of each item's convex hull."""
        return np.array([signed_area(h) for h in self.item_hulls])

    @cached_property   # asked for by every placement check
    def length_scale(self) -> float:
        """An upper bound on any sensible layout's extent: the sum of copy diameters + spacing."""
        return sum((float(d) + self.spacing) * it.quantity for d, it in zip(self.item_diameters, self.items))

    def allowed_rotations(self, k: int) -> np.ndarray:
        """Absolute angles (degrees) item k may take."""
        rot = self.items[k].rotations
        if rot is None:
            return np.arange(self.rotation_bins) * (360.0 / self.rotation_bins)
        return np.asarray(rot, dtype=np.float64)

    def free_rotation(self) -> bool:
        return all(it.rotations is None for it in self.items)


def _fail(where: str, what: str) -> None:
    raise InputError(f"{where}: {what}")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(where, f"expected a number, got {json.dumps(value)[:40]}")
    if not math.isfinite(value):
        _fail(where, f"{value} is not a finite number")
    return float(value)


def parse_ring(data: Any, where: str) -> Ring:
    """A validated ring: finite, closing point and repeated points dropped, >= 3 distinct points,
    non-zero area, no self-crossing."""
    if not isinstance(data, list):
        _fail(where, "expected a list of [x, y] points")
    pts = []
    for v, p in enumerate(data):
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            _fail(f"{where} point {v}", f"expected [x, y], got {json.dumps(p)[:40]}")
        pts.append((_number(p[0], f"{where} point {v} x"), _number(p[1], f"{where} point {v} y")))
    ring = np.array(pts, dtype=np.float64).reshape(-1, 2)
    if len(ring) and np.abs(ring).max() > MAX_COORDINATE:
        _fail(where, f"a coordinate beyond ±{MAX_COORDINATE:g}")
    if len(ring) and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    if len(ring):
        keep = np.any(ring != np.roll(ring, 1, axis=0), axis=1)
        keep[0] = True
        ring = ring[keep]
    if len(np.unique(ring, axis=0)) < 3:
        _fail(where, f"needs at least 3 distinct points, has {len(np.unique(ring, axis=0))}")
    crossing = self_crossing(ring)
    if crossing is not None:
        i, j = crossing
        _fail(where, f"self-intersects: edge {i} {ring[i].tolist()}->{ring[(i + 1) % len(ring)].tolist()} "
                     f"crosses edge {j} {ring[j].tolist()}->{ring[(j + 1) % len(ring)].tolist()}")
    scale = float(np.abs(ring).max()) or 1.0
    if abs(signed_area(ring)) <= 1e-12 * scale * scale:
        _fail(where, "has zero area")
    return ring


def _check_holes(outline: Ring, holes: list[Ring], where: str) -> None:
    outer = shapely.Polygon(outline)
    polys = [shapely.Polygon(h) for h in holes]
    for h, poly in enumerate(polys):
        if not outer.contains(poly):
            _fail(f"{where} hole {h}", "is not inside the outline")
        for g in range(h):
            if poly.intersection(polys[g]).area > 0:
                _fail(f"{where} hole {h}", f"overlaps hole {g}")


def _rotations(value: Any, where: str) -> tuple[float, ...] | None:
    if value is None:
        return None
    if not isinstance(value, list) or not value:
        _fail(where, "expected null (free rotation) or a non-empty list of angles in degrees")
    return tuple(sorted({_number(a, f"{where}[{k}]") % 360.0 for k, a in enumerate(value)}))


def _quantity(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        _fail(where, f"expected a whole number >= 1, got {json.dumps(value)[:40]}")
    return value


def _item(item_id: str, outline: Any, holes: Any, quantity: int, rotations, where: str) -> Item:
    ring = oriented(parse_ring(outline, f"{where} outline"), ccw=True)
    if not isinstance(holes, list):
        _fail(f"{where} holes", "expected a list of rings")
    hole_rings = [oriented(parse_ring(h, f"{where} hole {k}"), ccw=False) for k, h in enumerate(holes)]
    _check_holes(ring, hole_rings, where)
    return Item(item_id, ring, tuple(hole_rings), quantity, rotations)


def _unknown(d: dict, allowed: set, where: str) -> None:
    extra = sorted(set(d) - allowed)
    if extra:
        _fail(where, f"unknown field {extra[0]!r} (allowed: {', '.join(sorted(allowed))})")


def _item_records(d: dict, keys: set, item_keys: set):
    """(id, record, where) for each item object, after the checks both dialects share."""
    _unknown(d, keys, "instance")
    for k, it in enumerate(d["items"]):
        if not isinstance(it, dict):
            _fail(f"item {k}", "expected an object")
        _unknown(it, item_keys, f"item {k}")
        item_id = str(it.get("id", k))
        yield item_id, it, f"item {item_id!r}"


def _parse_native(d: dict) -> Instance:
    items = []
    for item_id, it, where in _item_records(d, NATIVE_KEYS, NATIVE_ITEM_KEYS):
        if "outline" not in it:
            _fail(where, "missing field 'outline'")
        items.append(_item(item_id, it["outline"], it.get("holes") or [],
                           _quantity(it.get("quantity", 1), f"{where} quantity"),
                           _rotations(it.get("rotations"), f"{where} rotations"), where))
    spacing = _number(d.get("spacing", 0.0), "spacing")
    if spacing < 0:
        _fail("spacing", f"must be >= 0, got {spacing}")
    bins = d.get("rotation_bins", DEFAULT_ROTATION_BINS)
    if isinstance(bins, bool) or not isinstance(bins, int) or bins < 1:
        _fail("rotation_bins", f"expected a whole number >= 1, got {json.dumps(bins)[:40]}")
    margin = _number(d.get("margin", 0.0), "margin")
    if margin < 0:
        _fail("margin", f"must be >= 0, got {margin}")
    panel = _panel(d.get("panel"), d.get("strip_height"))
    return Instance(str(d.get("name", "instance")), tuple(items), spacing, bins, str(d.get("units", "")),
                    panel=panel, margin=margin)


PANEL_KEYS = {"min_width", "max_width", "min_height", "max_height", "height"}


def _panel(d: Any, strip_height: Any) -> Panel:
    """`panel: {min_width, max_width, min_height, max_height}` or `{height}` (strip mode), or the
    jagua-rs `strip_height`."""
    if d is None:
        d = {}
    if not isinstance(d, dict):
        _fail("panel", "expected an object like {\"max_width\": 300, \"max_height\": 250}")
    _unknown(d, PANEL_KEYS, "panel")
    vals = {k: _number(v, f"panel {k}") for k, v in d.items()}
    if strip_height is not None:
        if "height" in vals:
            _fail("strip_height", "given twice (also as panel height)")
        vals["height"] = _number(strip_height, "strip_height")
    for k, v in vals.items():
        if v < 0 or (k != "height" and k.startswith("min") and not math.isfinite(v)):
            _fail(f"panel {k}", f"must be a finite number >= 0, got {v}")
        if v == 0 and (k.startswith("max") or k == "height"):
            _fail(f"panel {k}", "must be positive")
    if "height" in vals and set(vals) - {"height"}:
        _fail("panel", "a fixed height (strip mode) excludes min/max bounds")
    for a, b in (("min_width", "max_width"), ("min_height", "max_height")):
        if a in vals and b in vals and vals[a] > vals[b]:
            _fail("panel", f"{a} {vals[a]} is larger than {b} {vals[b]}")
    return Panel(**vals)


def _parse_jagua(d: dict) -> Instance:
    items = []
    for item_id, it, where in _item_records(d, JAGUA_KEYS, JAGUA_ITEM_KEYS):
        shape = it.get("shape")
        if not isinstance(shape, dict) or "data" not in shape:
            _fail(f"{where} shape", "expected {\"type\": ..., \"data\": ...}")
        kind, data = shape.get("type"), shape["data"]
        if kind == "simple_polygon":
            outline, holes = data, []
        elif kind == "polygon" and isinstance(data, dict) and "outer" in data:
            outline, holes = data["outer"], data.get("inner") or []
        else:
            _fail(f"{where} shape", f"unsupported shape type {kind!r} (simple_polygon or polygon)")
        orient = it.get("allowed_orientations")
        items.append(_item(item_id, outline, holes,
                           _quantity(it.get("demand", 1), f"{where} demand"),
                           _rotations(orient if orient != [] else [0.0], f"{where} allowed_orientations"),
                           where))
    return Instance(str(d.get("name", "instance")), tuple(items), panel=_panel(None, d.get("strip_height")))


def _check_fit(inst: Instance) -> None:
    """An item that cannot fit the panel in any allowed rotation, a kit larger than the panel,
    or more copies than MAX_COPIES, is an input error (DESIGN §2), found before any search."""
    copies = sum(it.quantity for it in inst.items)
    if copies > MAX_COPIES:
        _fail("items", f"{copies} copies in all, more than the {MAX_COPIES} hybridnest solves")
    room_w, room_h = inst.panel.room(inst.margin)
    if room_w <= 0 or room_h <= 0:
        _fail("margin", f"{inst.margin} leaves no room in the panel")
    if not inst.panel.bounded:
        return
    slack = 1e-9 * inst.length_scale
    for k, it in enumerate(inst.items):
        best = None
        for a in inst.allowed_rotations(k):
            r = rotate(it.outline, float(a))
            w, h = np.ptp(r[:, 0]), np.ptp(r[:, 1])
            if w <= room_w + slack and h <= room_h + slack:
                break
            best = (w, h) if best is None or w * h < best[0] * best[1] else best
        else:
            _fail(f"item {it.id!r}", f"can never fit the panel: {best[0]:.6g} x {best[1]:.6g} at best, "
                                     f"room {room_w:.6g} x {room_h:.6g} (panel minus margins)")
    if math.isfinite(room_w) and inst.total_area > room_w * room_h * (1 + 1e-12):
        _fail("panel", f"the items' area {inst.total_area:.6g} exceeds the panel's room {room_w * room_h:.6g}")


def with_panel(inst: Instance, panel: Panel | None = None, margin: float | None = None) -> Instance:
    """The instance with another panel or margin (e.g. `--strip-height`), checked to fit."""
    out = replace(inst, panel=inst.panel if panel is None else panel,
                  margin=inst.margin if margin is None else margin)
    _check_fit(out)
    return out


def instance_from_dict(d: Any, source: str = "") -> Instance:
    if not isinstance(d, dict):
        _fail("instance", "expected a JSON object")
    if "items" not in d:
        _fail("instance", "missing field 'items'")
    if not isinstance(d["items"], list) or not d["items"]:
        _fail("items", "expected a non-empty list")
    jagua = any(isinstance(it, dict) and "shape" in it for it in d["items"])
    inst = _parse_jagua(d) if jagua else _parse_native(d)
    ids = [it.id for it in inst.items]
    dup = next((i for i in ids if ids.count(i) > 1), None)
    if dup is not None:
        _fail(f"item {dup!r}", "id is used twice")
    inst = replace(inst, source=source)
    _check_fit(inst)
    return inst


def load_instance(path: str | Path | dict) -> Instance:
    """An instance from a JSON file (native or jagua-rs/ESICUP), or from an already-parsed dict.
    Errors carry the file name: `FILE: item 'x' outline: ...`."""
    if isinstance(path, dict):
        return instance_from_dict(path)
    path = Path(path)
    d = read_json(path)
    try:
        return instance_from_dict(d, str(path))
    except InputError as e:
        raise InputError(f"{path}: {e}") from None


def instance_to_dict(inst: Instance) -> dict:
    """The native JSON form (outlines as stored: CCW, holes CW)."""
    panel = {k: v for k, v in vars(inst.panel).items() if v is not None and v not in (0.0, math.inf)}
    extra = {"panel": panel} if panel else {}
    if inst.margin:
        extra["margin"] = inst.margin
    return {"name": inst.name, "units": inst.units, "spacing": inst.spacing,
            "rotation_bins": inst.rotation_bins, **extra,
            "items": [{"id": it.id, "outline": it.outline.tolist(),
                       "holes": [h.tolist() for h in it.holes], "quantity": it.quantity,
                       "rotations": None if it.rotations is None else list(it.rotations)}
                      for it in inst.items]}
