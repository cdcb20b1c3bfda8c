"""Nested panels in KiKit: layout and tabs plugins for `kikit panelize`, and helpers for scripts.

KiKit builds a panel (rails, frame, tabs, cuts) from board files and leaves the layout to grids
or plugins; here hybridnest's solve decides where every copy goes and KiKit's `appendBoard`
puts it there. On the command line (README: Nested panels in KiKit):

    kikit panelize --layout "plugin; code: hybridnest.kikit_layout.NestedLayout;
                             arg: copies=6, budget=30s; space: 2mm"
                   --tabs "plugin; code: hybridnest.kikit_layout.NestedTabs; width: 3mm; spacing: 25mm"
                   ... board.kicad_pcb panel.kicad_pcb

The layout's `arg` takes comma-separated options: copies (required), budget (default 30s, the
search's wall clock), seed (0), workers (all cores), rotation-step (free rotation unless given:
90 allows 0/90/180/270, 0 none), max-width and max-height (mm: the boards' extent, e.g. a fab's
panel less the rails) and solution (where the solve's solution JSON and SVG go). KiKit's `space`
(the larger of its hspace and vspace) is the spacing between boards. From Python, `nest_boards`
nests several different boards into one `kikit.panelize.Panel`.

The kit is read from each board's Edge.Cuts by hybridnest's own importer (only the boards
inside KiKit's source area), so the outline hybridnest nests is the one KiKit places. A
placement (rotate by r counter-clockwise about our origin, then translate by t; our y is
KiCad's -y) becomes `appendBoard(destination=d, origin=Center, rotationAngle=r)`: KiKit turns
the board by r (counter-clockwise on screen, so also in ours) about the source area's centre o,
then moves o to d; the two agree when d = t + R(r) o, in our axes.

KiKit's tabs run from a board's edge to its partition line, and KiKit places both by bounding
boxes: right for grids, but nested boards' boxes overlap, so tabs cut into neighbours, hang in
gaps or miss the frame. The layout plugin draws each gap's middle line instead (the Voronoi
edges between points on the boards' outlines and on KiKit's stand-ins for the frame), and
NestedTabs puts tabs on those lines where a tab meets both sides with its whole width."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pcbnew
import shapely
from kikit.common import findBoardBoundingBox, fromDegrees, fromMm, toMm
from kikit.annotations import TabAnnotation
from kikit.panelize import Origin, Panel, expandRect, getOriginCoord, normalizePartitionLineOrientation
from kikit.plugin import LayoutPlugin, TabsPlugin
from kikit.substrate import Substrate

from .api import solve
from .budget import parse_budget
from .errors import InputError
from .geometry import rotate
from .importers import import_file
from .instance import instance_from_dict
from .solution import Solution

DEFAULT_BUDGET_S = 30.0
DEFAULT_TOLERANCE_MM = 1.0   # KiKit's own source tolerance: room for parts that overhang the edge
NET_PATTERN = REF_PATTERN = "Board_{n}-{orig}"   # KiKit's defaults
# The partition line is made of the Voronoi edges between points sampled on the
# boards' edges, SAMPLES_PER_GAP to a gap of the spacing (at least MIN_SAMPLE_GAP_MM), so the
# line follows the gap's middle; a board keeps the part within REACH x half the widest gap that
# tabs should bridge (the spacing, or the frame's distance).
SAMPLES_PER_GAP = 4
MIN_SAMPLE_GAP_MM = 0.5
REACH = 1.05
MM = 1e6   # KiCad's units (nm) in a millimetre


def _ours(box: pcbnew.BOX2I) -> tuple[float, float, float, float]:
    """A KiCad box (nm, y down) as (xmin, ymin, xmax, ymax) in our millimetres (y up)."""
    x0, x1 = toMm(box.GetX()), toMm(box.GetX() + box.GetWidth())
    y0, y1 = -toMm(box.GetY() + box.GetHeight()), -toMm(box.GetY())
    return x0, y0, x1, y1


def board_item(path: str | Path, area: pcbnew.BOX2I, copies: int, rotation_step: float | None) -> dict:
    """The kit item of the one board drawn on `path`'s Edge.Cuts inside `area`."""
    x0, y0, x1, y1 = _ours(area)
    found = [(o, h) for o, h in import_file(path, split=True)
             if o[:, 0].min() >= x0 and o[:, 0].max() <= x1 and o[:, 1].min() >= y0 and o[:, 1].max() <= y1]
    if len(found) != 1:
        raise InputError(f"{path}: {len(found)} board outlines inside the source area; KiKit places one")
    outline, holes = found[0]
    item = {"id": Path(path).stem, "outline": outline.tolist(), "holes": [h.tolist() for h in holes],
            "quantity": copies}
    if rotation_step is not None:
        item["rotations"] = [0.0] if rotation_step == 0 else \
            [k * rotation_step for k in range(max(1, round(360.0 / rotation_step)))]
    return item


def place_boards(panel: Panel, solution: Solution, files: Mapping[str, str | Path],
                 areas: Mapping[str, pcbnew.BOX2I], net_pattern: str = NET_PATTERN,
                 ref_pattern: str = REF_PATTERN) -> list[Substrate]:
    """Append every copy of `solution` to the panel: item id -> board file and source area. The
    panel inherits the design rules of the first board only: KiKit cannot merge several."""
    first = len(panel.substrates)
    rules_from = solution.placements[0]["item"]
    for p in solution.placements:
        area = areas[p["item"]]
        o = getOriginCoord(Origin.Center, area)
        dx, dy = map(float, p["translation"] + rotate(np.array([[toMm(o[0]), -toMm(o[1])]]), p["rotation"])[0])
        panel.appendBoard(str(files[p["item"]]), pcbnew.VECTOR2I(fromMm(dx), fromMm(-dy)), sourceArea=area,
                          origin=Origin.Center, rotationAngle=fromDegrees(p["rotation"]),
                          inheritDrc=p["item"] == rules_from,
                          netRenamer=lambda n, name: net_pattern.format(n=n, orig=name),
                          refRenamer=lambda n, name: ref_pattern.format(n=n, orig=name))
    return panel.substrates[first:]


def nest_boards(panel: Panel, boards: Mapping[str | Path, int], spacing: float = 2.0,
                budget: float = DEFAULT_BUDGET_S, seed: int = 0, workers: int | None = None,
                rotation_step: float | None = None, tolerance: float = DEFAULT_TOLERANCE_MM,
                out: str | Path | None = None, areas: Mapping[str | Path, pcbnew.BOX2I] | None = None,
                max_width: float | None = None, max_height: float | None = None,
                net_pattern: str = NET_PATTERN, ref_pattern: str = REF_PATTERN) -> list[Substrate]:
    """Nest `boards` (board file -> copies) with `spacing` mm between boards and append them to
    `panel`; returns their substrates, for KiKit's tabs, frame and cuts. Each board's source
    area is its Edge.Cuts bounding box grown by `tolerance` mm, unless `areas` gives it.
    max_width / max_height: bounds (mm) on the boards' extent. `out`: where the solve's solution
    JSON (and SVG) go."""
    files, picked, items = {}, {}, []
    for path, copies in boards.items():
        if areas is not None and path in areas:
            area = areas[path]
        else:
            area = expandRect(findBoardBoundingBox(pcbnew.LoadBoard(str(path))), fromMm(tolerance))
        item = board_item(path, area, copies, rotation_step)
        if item["id"] in files:
            raise InputError(f"two boards named {item['id']!r}; board file names must differ")
        files[item["id"]], picked[item["id"]] = path, area
        items.append(item)
    bounds = {k: v for k, v in (("max_width", max_width), ("max_height", max_height)) if v is not None}
    kit = instance_from_dict({"name": "kikit-panel", "units": "mm", "spacing": spacing, "items": items,
                              "panel": bounds})
    solution = solve(kit, budget=budget, seed=seed, workers=workers, out=out)
    return place_boards(panel, solution, files, picked, net_pattern, ref_pattern)


def _away(boards: shapely.Geometry, frame: shapely.Geometry) -> np.ndarray:
    """The unit axis vector from the boards towards a frame stand-in beside them."""
    bx0, by0, bx1, by1 = boards.bounds
    fx0, fy0, fx1, fy1 = frame.bounds
    gaps = {(1, 0): fx0 - bx1, (-1, 0): bx0 - fx1, (0, 1): fy0 - by1, (0, -1): by0 - fy1}
    return np.array(max(gaps, key=gaps.get), dtype=np.float64)


def build_partition_lines(panel: Panel, spacing: float, framing: Sequence[Substrate] = ()) -> None:
    """Set every board substrate's partition line (where KiKit's tabs end) to the edges between
    its Voronoi region and its neighbours' among the boards and the `framing` stand-ins (KiKit
    puts those twice the frame's distance away, so the line lies where the frame will), kept
    within reach of the boards `spacing` mm apart and of the frame: the middle of each gap that
    tabs bridge."""
    boards = panel.substrates
    shapes = [shapely.transform(s.substrates, lambda c: c / MM) for s in boards]
    union = shapely.union_all(shapes)
    step = max(spacing, MIN_SAMPLE_GAP_MM) / SAMPLES_PER_GAP
    frame = [shapely.transform(s.substrates, lambda c: c / MM) for s in framing]
    # each stand-in moved a step further out, so the line lies a little inside the frame and a
    # tab that reaches it overlaps the frame rather than stopping just short of it
    frame = [shapely.transform(g, lambda c, g=g: c + step * _away(union, g)) for g in frame]
    widest = max([spacing] + [shapely.distance(g, union) for g in frame])
    shapes += frame
    points, owner = [], []
    for k, g in enumerate(shapes):
        xy = shapely.get_coordinates(shapely.segmentize(g.boundary, step))
        points.append(xy)
        owner.append(np.full(len(xy), k))
    xy, first = np.unique(np.round(np.vstack(points), 6), axis=0, return_index=True)
    owner = np.concatenate(owner)[first]
    edges = shapely.get_parts(shapely.voronoi_polygons(shapely.multipoints(xy), only_edges=True))
    ends = shapely.get_coordinates(edges).reshape(-1, 2, 2)
    # the owners of the two cells an edge separates: the samples nearest a step to either side
    mid, d = ends.mean(axis=1), ends[:, 1] - ends[:, 0]
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
    tree = shapely.STRtree(shapely.points(xy))
    sides = [owner[tree.query_nearest(shapely.points(mid + sign * 1e-3 * step * normal), all_matches=False)[1]]
             for sign in (1, -1)]
    lo, hi = np.minimum(*sides), np.maximum(*sides)
    lines: list[list] = [[] for _ in boards]
    for board in boards:
        board.gaps = []   # (the neighbour's index, None for the frame; the gap's middle line)
    for a, b in sorted(set(zip(lo[lo != hi].tolist(), hi[lo != hi].tolist()))):
        if a >= len(boards):
            continue   # two frame stand-ins
        line = shapely.intersection(shapely.multilinestrings(edges[(lo == a) & (hi == b)]),
                                    shapely.buffer(shapes[a], REACH * widest / 2))
        line = shapely.transform(shapely.simplify(shapely.line_merge(line), step / 4), lambda c: c * MM)
        for piece in shapely.get_parts(line):
            if piece.geom_type == "LineString" and piece.length > 0:
                boards[a].gaps.append((b if b < len(boards) else None, piece))   # each gap once
                lines[a].append(piece)
                if b < len(boards):
                    lines[b].append(piece)
    for board, mine in zip(boards, lines):
        merged = shapely.line_merge(shapely.MultiLineString(mine)) if mine else shapely.MultiLineString()
        board.partitionLine = normalizePartitionLineOrientation(merged)   # empty: no neighbour near
    panel.backboneLines = []   # nested boards leave no straight backbone


def _tab_direction(p: shapely.Point, board: shapely.Geometry, width: float) -> np.ndarray | None:
    """The unit direction from `p` to `board` along which a tab `width` wide starting at p hits
    the board with its whole width (both its sides and its axis), or None where it would not
    (at a corner, say, or from inside the board)."""
    if board.contains(p):
        return None
    start = shapely.get_coordinates(p)[0]
    near = shapely.get_coordinates(shapely.shortest_line(p, board.boundary))[1]
    reach = np.hypot(*(near - start))
    if reach == 0:
        return None
    d = (near - start) / reach
    side = np.array([-d[1], d[0]]) * width / 2
    rays = [shapely.LineString([start + o, start + o + d * (reach + width)]) for o in (side, 0 * side, -side)]
    return d if all(board.intersects(r) for r in rays) else None


def build_tab_annotations(panel: Panel, width: float, spacing: float) -> None:
    """Tab annotations where nested boards face a neighbour or the frame (after
    build_partition_lines): on every gap's middle line, one tab per `spacing` (KiKit units) of
    its length and at least one, `width` wide, each at the point nearest its even share of the
    line where a tab from there meets the board (and the neighbour) with its whole width; a gap
    between two boards gets the same points from both sides, so the two halves meet."""
    boards = panel.substrates
    for k, board in enumerate(boards):
        for other, line in getattr(board, "gaps", ()):
            if line.length < width:
                continue   # no room for a tab
            count = max(1, int(line.length // spacing))
            targets = (np.arange(count) + 0.5) / count * line.length
            candidates = np.arange(width / 2, line.length - width / 2 + 1e-9, width / 2)
            used = set()
            for target in targets:
                for pos in sorted(candidates, key=lambda c: abs(c - target)):
                    if abs(pos - target) > line.length / (2 * count):
                        break   # past this tab's share of the line
                    if pos in used:
                        continue
                    p = shapely.line_interpolate_point(line, pos)
                    sides = [(j, _tab_direction(p, boards[j].substrates, width))
                             for j in ((k,) if other is None else (k, other))]
                    if all(d is not None for _, d in sides):
                        for j, d in sides:
                            boards[j].annotations.append(TabAnnotation(None, (p.x, p.y), tuple(d), width))
                        used.add(pos)
                        break


OPTIONS = {"copies": int, "budget": parse_budget, "seed": int, "workers": int,
           "rotation-step": float, "max-width": float, "max-height": float, "solution": str}


def parse_arg(arg: str) -> dict:
    """The plugin's `arg`: comma-separated key=value options (see the module docstring)."""
    out = {}
    for part in filter(None, (p.strip() for p in arg.split(","))):
        key, sep, value = (s.strip() for s in part.partition("="))
        if not sep or key not in OPTIONS:
            raise InputError(f"hybridnest layout arg: {part!r}: expected key=value with key one of "
                             f"{', '.join(OPTIONS)}")
        try:
            out[key] = OPTIONS[key](value)
        except ValueError:
            raise InputError(f"hybridnest layout arg: {key}: {value!r} is not a valid value") from None
    if out.get("copies", 0) < 1:
        raise InputError("hybridnest layout arg: copies=N (N >= 1) is required")
    step = out.get("rotation-step")
    if step is not None and not (step == 0 or 0 < step <= 360):
        raise InputError("hybridnest layout arg: rotation-step must be 0 (no rotation) or in (0, 360]")
    return out


class NestedLayout(LayoutPlugin):
    """KiKit layout plugin: `copies` copies of the input board, placed by hybridnest's solve."""

    @property
    def spacing(self) -> float:
        """KiKit's space between boards (the larger of hspace and vspace), mm."""
        return toMm(max(self.hspace, self.vspace))

    def buildLayout(self, panel: Panel, inputFile: str, sourceArea: pcbnew.BOX2I) -> list[Substrate]:
        opts = parse_arg(self.userArg or "")
        return nest_boards(panel, {inputFile: opts["copies"]}, spacing=self.spacing,
                           budget=opts.get("budget", DEFAULT_BUDGET_S), seed=opts.get("seed", 0),
                           workers=opts.get("workers"), rotation_step=opts.get("rotation-step"),
                           out=opts.get("solution"), areas={inputFile: sourceArea},
                           max_width=opts.get("max-width"), max_height=opts.get("max-height"),
                           net_pattern=self.netPattern, ref_pattern=self.refPattern)

    def buildPartitionLine(self, panel: Panel, framingSubstrates: Sequence[Substrate]) -> None:
        build_partition_lines(panel, self.spacing, framingSubstrates)


class NestedTabs(TabsPlugin):
    """KiKit tabs plugin for NestedLayout's panels: tabs where a board faces a neighbour or the
    frame (KiKit's own tab types place them by bounding boxes, which nested boards share).
    Reads the tabs section's `width` (hwidth) and `spacing`."""

    def buildTabAnnotations(self, panel: Panel) -> None:
        if not any(hasattr(s, "gaps") for s in panel.substrates):
            raise InputError("the NestedTabs plugin needs the NestedLayout layout plugin")
        build_tab_annotations(panel, self.preset["tabs"]["hwidth"], self.preset["tabs"]["spacing"])
