"""Named constants of the engine, in one place (DESIGN §4).

Lengths marked "relative" are fractions of the instance's length scale
(`Instance.length_scale`: the sum of the item diameters plus spacing, an upper bound on any
layout's extent), so the same numbers serve millimetre PCB kits and ESICUP files alike.
"""

import os

DEFAULT_ROTATION_BINS = 720  # 0.5 degrees, the seed's resolution

# The most copies a kit may hold, 250 times the largest kit benchmarked (400): every copy is a row
# of the search's arrays, and 50,000 squares already took 7.3 s of a 5 s budget.
MAX_COPIES = 100_000

# The largest coordinate an outline may have (any unit): areas of larger ones overflow, and their
# digits leave the geometry's tolerances none to work with.
MAX_COORDINATE = 1e12

# Polygon booleans run in Clipper2 (through manifold3d), which rounds coordinates to 1e-8:
# lengths go in multiplied by CLIPPER_RANGE / length_scale, so a layout spans at most ~1e3 and
# the rounding stays ~1e-11 of the length scale, far below the collision margin.
CLIPPER_RANGE = 1e3

# The arrangement of a reduced convolution (hybridnest/arrangement.py) finds crossings on a
# uniform grid of about GRID_FACTOR^2 cells per segment (factors 1-4 measured within noise of
# each other on the benchmark's coastline pairs, 2 the best).
GRID_FACTOR = 2.0

# Faces of that arrangement smaller than POCKET_AREA x the sum's area are never pockets: float
# slivers, far below anything an item could use.
POCKET_AREA = 1e-12

# No-fit polygons cut the longer outline into slabs of about SLAB_VERTICES vertices (at most
# MAX_SLABS) along oblique parallel lines at SLAB_DEGREES, and union the slabs' sums
# (hybridnest/nfp.py; measured in scripts/bench_engine.py).
SLAB_VERTICES = 30
MAX_SLABS = 8
SLAB_DEGREES = 21.27

# Outlines denser than DENSE_OUTLINE vertices in all (finely flattened CAD arcs, full-resolution
# coastlines) get collision shapes simplified by adding material only (hybridnest/simplify.py)
# down to DENSE_OUTLINE vertices, or less far where that would add more than DENSE_INFLATION x
# their area or stray more than DENSE_DEVIATION x their diameter; they still contain the true
# outline grown by half the spacing, and layouts are verified on the true outlines. No-fit
# polygons cost in proportion to vertices, and on the dense tier the vertex count mattered more
# than the inflation (sparrow's poly_simpl_tolerance, an area bound of 0.1 %, leaves a coastline
# ~850 of its ~1,000 vertices): benchmarks/README.md, dense outlines. Outlines of the other
# tiers, <= 200 vertices, are untouched: there simplification did not pay (README at 936b4ce).
DENSE_OUTLINE = 200
DENSE_INFLATION = 5e-2
DENSE_DEVIATION = 2e-2

# A collision shape whose no-fit polygon with itself would have more than NFP_CROSSINGS crossing
# pairs of convolution segments (nfp.convolution_crossings, CROSSING_SAMPLES pairs drawn) is
# simplified further, the area and distance bounds doubling each round, until it has fewer: a
# star of 100 deep teeth (2e6 crossings) took 11 s and 150 teeth 72 s and 3 GB per NFP, and a
# solve of a 5 s budget ran for minutes. Every benchmark outline is below 4.2e4 (the dense
# tier's coastlines, at most 0.1 s per NFP), so none of them changes.
NFP_CROSSINGS = 1e5
CROSSING_SAMPLES = 20000

# Every collision shape is its outline offset outward by this (relative) margin, so placements
# that touch on a no-fit-polygon boundary still leave the true outlines strictly apart, far
# above Clipper2's rounding (see CLIPPER_RANGE). The verifier can then be strict.
COLLISION_MARGIN = 1e-6

# packs of turned NFPs for the separator's kernels (NFPCache.packed): one per moving item and rotation
PACKED_NFPS = 512

# Boxes of turned outlines remembered per instance (layout.rotated_box) before the memo restarts.
BOX_MEMO = 100_000

# The verifier accepts a spacing shortfall of at most this (relative) amount: float round-off.
VERIFY_TOLERANCE = 1e-9

# A copy's rotation is one its item's list allows when it lies within this many degrees of one:
# far below any step a list takes, far above the 3e-5 degrees a board read back from a KiCad
# panel is off by (hybridnest/fit.py)
ROTATION_TOLERANCE = 0.01

# Occupancy values in reports are rounded to this many decimals.
OCCUPANCY_DECIMALS = 6

# Expensive invariant checks (like Rust's debug_assert!): the search verifies every accepted
# layout exactly. Off by default; the test suite switches them on.
DEBUG_CHECKS = os.environ.get("HYBRIDNEST_CHECKS") == "1"

# Solution files of more copies than this are written without indentation: json's indenting
# encoder is pure Python (4.4 s at 100,000 copies, against 0.4 s compact).
INDENTED_JSON_COPIES = 2000
