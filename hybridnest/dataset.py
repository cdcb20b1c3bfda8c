"""The polygon dataset of natural outlines (seed §3, DESIGN §8) and kits drawn from it.

Build (`hybridnest dataset build`): GSHHS land rings of every installed resolution, finest first,
projected to local planar coordinates, then the seed's preprocessing:
  1. drop rings that are not valid simple polygons;
  2. Douglas-Peucker simplification at SIMPLIFY_TOLERANCE x sqrt(area), keeping validity;
  3. drop rings with fewer than MIN_VERTICES or more than MAX_VERTICES vertices;
  4. the same island at a coarser resolution counts once (a finer ring centred within
     GEO_MATCH_DEG with an area within GEO_AREA_RATIO);
  5. near-duplicate shapes count once (equal quantized Fourier descriptors: invariant to
     translation, scale, rotation and the start vertex);
  6. rescale: every polygon is stored at unit area with an area factor in [1, SIZE_RATIO] given
     by the rank of its natural area, so sizes in a kit vary by at most SIZE_RATIO (seed: 10);
  7. split train / validation / test by a hash of the source ring's position (deterministic).
The output is one compressed .npz; its content checksum is printed and stored in it.
"""

from __future__ import annotations

import hashlib
import json
import math
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np
import shapely

from .geometry import oriented, signed_area
from .instance import Instance, Item

SIMPLIFY_TOLERANCE = 0.005     # of sqrt(area)
MIN_VERTICES = 4
MAX_VERTICES = 200
SIZE_RATIO = 10.0              # largest / smallest area factor
GEO_MATCH_DEG = 0.05
GEO_AREA_RATIO = 2.0
DESCRIPTOR_HARMONICS = 6       # |Z_k| for k = ±1..±6 of the arc-length resampled contour
DESCRIPTOR_STEP = 0.01         # quantization of the unit-area descriptor
DESCRIPTOR_SAMPLES = 64
SPLITS = ("train", "validation", "test")
SPLIT_PERCENT = (80, 10, 10)


def clean_polygon(points: np.ndarray) -> tuple[np.ndarray | None, str]:
    """Stages 1-3 for one ring: the simplified CCW ring, or None and the stage that dropped it."""
    if len(points) < 3 or not np.all(np.isfinite(points)):
        return None, "invalid"
    poly = shapely.Polygon(points)
    if not poly.is_valid or poly.area <= 0:
        return None, "invalid"
    s = poly.simplify(SIMPLIFY_TOLERANCE * math.sqrt(poly.area), preserve_topology=True)
    if s.geom_type != "Polygon" or not s.is_valid or s.area <= 0:
        return None, "invalid"
    ring = np.asarray(s.exterior.coords)[:-1]
    if len(ring) < MIN_VERTICES:
        return None, "too_few_vertices"
    if len(ring) > MAX_VERTICES:
        return None, "too_many_vertices"
    return oriented(ring, ccw=True), "kept"


def unit_area(ring: np.ndarray) -> np.ndarray:
    """The ring moved to its centroid and scaled to area 1."""
    c = np.asarray(shapely.Polygon(ring).centroid.coords[0])
    return (ring - c) / math.sqrt(abs(signed_area(ring)))


def shape_descriptor(ring: np.ndarray) -> tuple[int, ...]:
    """Quantized Fourier magnitudes of the unit-area contour resampled by arc length."""
    r = unit_area(ring)
    closed = np.vstack([r, r[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], DESCRIPTOR_SAMPLES, endpoint=False)
    z = np.interp(t, s, closed[:, 0]) + 1j * np.interp(t, s, closed[:, 1])
    mag = np.abs(np.fft.fft(z)) / DESCRIPTOR_SAMPLES
    k = np.r_[1:DESCRIPTOR_HARMONICS + 1, -DESCRIPTOR_HARMONICS:0]
    return tuple(np.round(mag[k] / DESCRIPTOR_STEP).astype(int).tolist())


def split_of(lon: float, lat: float) -> int:
    """0 train, 1 validation, 2 test: a stable hash of where the source ring is."""
    h = zlib.crc32(f"{lon:.3f},{lat:.3f}".encode()) % 100
    return 0 if h < SPLIT_PERCENT[0] else (1 if h < SPLIT_PERCENT[0] + SPLIT_PERCENT[1] else 2)


def area_factors(natural_area: np.ndarray) -> np.ndarray:
    """Stage 6: 10^(rank quantile) so the largest polygon is SIZE_RATIO times the smallest."""
    n = len(natural_area)
    if n == 1:
        return np.ones(1)
    rank = np.empty(n)
    rank[np.argsort(natural_area, kind="stable")] = np.arange(n) / (n - 1)
    return SIZE_RATIO ** rank


@dataclass
class Source:
    """One ring handed to the build: where it comes from and its planar points."""
    resolution: str
    index: int
    lon: float
    lat: float
    points: np.ndarray


@dataclass
class BuildReport:
    stages: Counter = field(default_factory=Counter)
    per_resolution: Counter = field(default_factory=Counter)


def build(sources: Iterable[Source]) -> tuple[dict[str, np.ndarray], BuildReport]:
    """Run stages 1-7 over the sources (finest resolution first); returns the arrays of the
    output file and the counts per stage."""
    report = BuildReport()
    geo: dict[tuple[int, int], list[tuple[str, float]]] = {}
    seen: set[tuple[int, ...]] = set()
    rings, natural, meta = [], [], []
    for src in sources:
        report.stages["read"] += 1
        ring, stage = clean_polygon(src.points)
        if ring is None:
            report.stages[stage] += 1
            continue
        area = abs(signed_area(ring))
        cell = (round(src.lon / GEO_MATCH_DEG), round(src.lat / GEO_MATCH_DEG))
        if any(res != src.resolution and 1 / GEO_AREA_RATIO <= area / a <= GEO_AREA_RATIO
               for dx in (-1, 0, 1) for dy in (-1, 0, 1)
               for res, a in geo.get((cell[0] + dx, cell[1] + dy), ())):
            report.stages["same_island_coarser"] += 1
            continue
        geo.setdefault(cell, []).append((src.resolution, area))
        key = shape_descriptor(ring)
        if key in seen:
            report.stages["near_duplicate"] += 1
            continue
        seen.add(key)
        rings.append(unit_area(ring).astype(np.float32))
        natural.append(area)
        meta.append((src.resolution, src.index, split_of(src.lon, src.lat)))
        report.stages["kept"] += 1
        report.per_resolution[src.resolution] += 1
    offsets = np.zeros(len(rings) + 1, np.int64)
    offsets[1:] = np.cumsum([len(r) for r in rings])
    arrays = {
        "coords": np.concatenate(rings) if rings else np.zeros((0, 2), np.float32),
        "offsets": offsets,
        "area_factor": area_factors(np.asarray(natural)).astype(np.float32),
        "split": np.array([m[2] for m in meta], np.uint8),
        "source_resolution": np.array([m[0] for m in meta], "U1"),
        "source_index": np.array([m[1] for m in meta], np.int64),
    }
    return arrays, report


def checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        if name not in ("checksum", "report"):
            h.update(name.encode())
            h.update(np.ascontiguousarray(arrays[name]).tobytes())
    return h.hexdigest()


def gshhs_sources(resolutions: str) -> Iterator[Source]:
    from .gshhs import land_rings

    for res in resolutions:
        for ring in land_rings(res):
            yield Source(ring.resolution, ring.index, ring.lon, ring.lat, ring.points)


def write(arrays: dict[str, np.ndarray], report: BuildReport, path: Path) -> str:
    """Write the .npz with its content checksum and the stage counts; returns the checksum."""
    digest = checksum(arrays)
    path.parent.mkdir(parents=True, exist_ok=True)
    counts = {"stages": dict(report.stages), "per_resolution": dict(report.per_resolution)}
    np.savez_compressed(path, checksum=np.array(digest), report=np.array(json.dumps(counts)), **arrays)
    return digest


class PolygonDataset:
    """The built dataset: unit-area CCW polygons with their area factor and split."""

    def __init__(self, path: str | Path):
        with np.load(path) as z:
            self.coords = z["coords"].astype(np.float64)
            self.offsets = z["offsets"]
            self.area_factor = z["area_factor"].astype(np.float64)
            self.split = z["split"]
            self.checksum = str(z["checksum"])
            self.report = json.loads(str(z["report"]))
        self.path = Path(path)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def vertex_counts(self) -> np.ndarray:
        return np.diff(self.offsets)

    def polygon(self, k: int, scaled: bool = True) -> np.ndarray:
        """Polygon k: unit area, or times sqrt(area factor) when scaled."""
        ring = self.coords[self.offsets[k]:self.offsets[k + 1]]
        return ring * math.sqrt(self.area_factor[k]) if scaled else ring.copy()

    def indices(self, split: str, min_vertices: int = MIN_VERTICES) -> np.ndarray:
        keep = (self.split == SPLITS.index(split)) & (self.vertex_counts() >= min_vertices)
        return np.flatnonzero(keep)

    def sample_kit(self, rng: np.random.Generator, split: str, n_items: int,
                   min_vertices: int = MIN_VERTICES, size: float = 10.0, name: str = "kit") -> Instance:
        """A kit of n_items distinct polygons of one split, free rotation; `size` is the linear
        scale of a unit-area-factor polygon."""
        pool = self.indices(split, min_vertices)
        picks = rng.choice(pool, size=n_items, replace=False)
        items = tuple(Item(id=f"p{int(k)}", outline=np.round(self.polygon(int(k)) * size, 4))
                      for k in picks)
        return Instance(name=name, items=items)
