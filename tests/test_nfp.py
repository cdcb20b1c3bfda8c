"""Property tests of the no-fit polygon engine against shapely (DESIGN §4)."""

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hybridnest.forbidden import sample_boundary
from hybridnest import nfp as nfp_module
from hybridnest.geometry import oriented, rotate, signed_area
from hybridnest.constants import MAX_SLABS, SLAB_VERTICES
from hybridnest.nfp import Shape, no_fit_polygon

from conftest import star

SCALE = 1e6
TOL = 1e-4  # lengths: the Clipper grid is 1e-6 here


def region(rings):
    outer = [shapely.Polygon(r) for r in rings if signed_area(r) > 0]
    holes = [shapely.Polygon(r) for r in rings if signed_area(r) < 0]
    u = shapely.unary_union(outer)
    return u.difference(shapely.unary_union(holes)) if holes else u


def poly(rings):
    return shapely.Polygon(rings[0], rings[1:])


def check_nfp(a_rings, b_rings, seed, samples=40, clipper_route=False):
    nfp = no_fit_polygon(Shape(a_rings), Shape(b_rings), SCALE, clipper_route)
    A, B = poly(a_rings), poly(b_rings)
    rng = np.random.default_rng(seed)
    pts = sample_boundary(nfp, samples, rng)
    assert len(pts) > 0
    for t in pts:
        moved = shapely.affinity.translate(B, *t)
        # on the boundary: touching, no overlap
        assert shapely.intersection(A, moved, grid_size=1e-7).area < TOL * max(A.length, B.length)
        assert A.distance(moved) < TOL
    # just inside the forbidden region: overlap; just outside: none
    F = region(nfp)
    for t in rng.uniform(np.array(F.bounds[:2]) - 1, np.array(F.bounds[2:]) + 1, size=(60, 2)):
        p = shapely.Point(t)
        if F.boundary.distance(p) < 1e-3:
            continue
        overlaps = A.intersection(shapely.affinity.translate(B, *t)).area > 1e-9
        assert overlaps == F.contains(p), (t, overlaps)


@settings(max_examples=25, deadline=None)
@given(st.integers(3, 150), st.integers(3, 100), st.integers(0, 10**6), st.floats(0, 360))
def test_boundary_touches_and_inside_overlaps(n, m, seed, angle):
    # up to 150 vertices: the longer outline is cut into slabs (SLAB_VERTICES)
    a = star(n, seed)
    b = rotate(star(m, seed + 1, 6.0), angle)
    check_nfp([a], [b], seed)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10**6), st.sampled_from([0.0, 90.0, 180.0, 33.0]))
@example(seed=0, angle=180.0)
def test_parallel_edges_and_holes(seed, angle):
    frame = [np.array([[0, 0], [20, 0], [20, 20], [0, 20]], float),
             np.array([[5, 5], [5, 15], [15, 15], [15, 5]], float)]
    u = np.array([[0, 0], [12, 0], [12, 10], [9, 10], [9, 3], [3, 3], [3, 10], [0, 10]], float)
    for clipper_route in (False, True):
        check_nfp(frame, [rotate(u * 0.6, angle)], seed, clipper_route=clipper_route)  # U fits the hole
        check_nfp([rotate(u * 0.6, angle)], frame, seed, clipper_route=clipper_route)  # the frame swallows U
        check_nfp([u], [rotate(u, angle)], seed, clipper_route=clipper_route)


@settings(max_examples=25, deadline=None)
@given(st.integers(12, 120), st.integers(3, 80), st.integers(0, 10**6), st.floats(0, 360), st.booleans())
def test_the_arrangement_and_the_clipper_route_agree(n, m, seed, angle, holed):
    """The reduced convolution's faces (the fast route) give the region, pockets included, that
    the full convolution's positive winding does (the exact fallback)."""
    a = [star(n, seed, 20.0)]     # its edges stay > 6.5 from the origin (n >= 12)
    if holed:   # a hole where the small stars fit: pockets
        t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
        a.append(oriented(np.column_stack([5 * np.cos(t), 5 * np.sin(t)]), ccw=False))
    b = [rotate(star(m, seed + 1, 2.5), angle)]
    fast = no_fit_polygon(Shape(a), Shape(b), SCALE)
    exact = no_fit_polygon(Shape(a), Shape(b), SCALE, clipper_route=True)
    F, E = region(fast), region(exact)
    assert F.symmetric_difference(E).area < 1e-6 * E.area
    big = lambda rings: sorted(round(-signed_area(r), 3) for r in rings if signed_area(r) < -1e-6)
    assert big(fast) == big(exact)


def test_a_symmetric_pair_takes_the_exact_route():
    """An outline against itself turned 180° makes coincident convolution segments whose float
    crossings fail the arrangement's Euler check: the NFP then comes from the Clipper2 route."""
    u = np.array([[0, 0], [12, 0], [12, 10], [9, 10], [9, 3], [3, 3], [3, 10], [0, 10]], float)
    a, b = Shape([u]), Shape([u]).rotated(180.0)
    assert nfp_module._sum_rings(a, b) is None
    fast, exact = no_fit_polygon(a, b, SCALE), no_fit_polygon(a, b, SCALE, clipper_route=True)
    assert region(fast).symmetric_difference(region(exact)).area < 1e-9 * region(exact).area


def test_a_leaking_arrangement_takes_the_exact_route():
    """trousers' pieces 0 and 16 (their collision shapes, to the last bit): the float
    arrangement passes its Euler check, but its outer face leaks inside (the outline traced
    there and back, of area 0.08). The Brunn-Minkowski bound sends it to the Clipper2 route,
    whose NFP is the true one."""
    a = np.array([[-0.0017724028033365663, 5.001772402803336], [-0.0017724028033365663, -0.001630846098729775],
                  [11.999205807545316, -1.0017123636277843], [13.999495297515338, -3.0020018535978066],
                  [24.000355409216205, -0.001743820087546883], [33.00013209620391, 0.9982313673555321],
                  [59.001772402803326, 1.9982944560708942], [59.001772402803326, 13.001772402803338],
                  [3.9982275971966637, 13.001772402803338], [3.9982275971966637, 8.000536640389099],
                  [1.9990514388061558, 5.001772402803336]])
    b = np.array([[-3.001924012093771, 6.0005825439886955], [-2.0015679799787276, 0.9988023834134779],
                  [0.0, -0.0019816065758858767], [2.0015679799787276, 0.9988023834134779],
                  [3.001924012093771, 6.0005825439886955], [2.00073415327913, 7.001772402803336],
                  [-2.00073415327913, 7.001772402803336]])
    assert nfp_module._sum_rings(Shape([a]), Shape([b])) is None
    least = (np.sqrt(signed_area(a)) + np.sqrt(signed_area(b))) ** 2
    assert region(no_fit_polygon(Shape([a]), Shape([b]), SCALE)).area >= least
    check_nfp([a], [b], 0)


@settings(max_examples=20, deadline=None)
@given(st.integers(30, 400), st.integers(0, 10**6), st.floats(0, 360))
@example(205, 143989, 124.62905402674414)   # a piece whose vertex touches its own edge (to 4e-15)
@example(342, 48, 0.0)                      # 106 pieces whose GEOS union loses 11 % of the area
def test_slabs_tile_the_outline(n, seed, angle):
    shape = Shape([star(n, seed)]).rotated(angle)
    slabs = [s.rings[0] for s in shape.slabs(SCALE)]
    assert len(slabs) >= min(MAX_SLABS, max(1, n // SLAB_VERTICES))  # every band holds vertices
    outline = shapely.Polygon(shape.rings[0])
    pieces = [shapely.Polygon(s) for s in slabs]
    # CCW, and simple up to vertices where a piece touches itself (Clipper2 keeps those as one path):
    # make_valid splits such a piece into its lobes and keeps their area, which a piece that truly
    # crosses itself (lobes of opposite orientation) would not match (buffer(0) can drop lobes)
    assert all(abs(shapely.make_valid(p).area - signed_area(s)) < 1e-9 * outline.area for p, s in zip(pieces, slabs))
    assert abs(sum(p.area for p in pieces) - outline.area) < 1e-9 * outline.area
    # inside the outline and pairwise disjoint, with the outline's area: a tiling (GEOS's
    # unary_union of ~100 pieces sharing cut edges can lose area, so no union here)
    assert all(p.difference(outline).area < 1e-9 * outline.area for p in pieces)
    left, right = shapely.STRtree(pieces).query(pieces, predicate="intersects")
    overlap = sum(pieces[i].intersection(pieces[j]).area for i, j in zip(left, right) if i < j)
    assert overlap < 1e-9 * outline.area


def test_pocket_is_a_hole_of_the_nfp():
    frame = [np.array([[0, 0], [20, 0], [20, 20], [0, 20]], float),
             np.array([[5, 5], [5, 15], [15, 15], [15, 5]], float)]
    sq = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    nfp = no_fit_polygon(Shape(frame), Shape([sq]), SCALE)
    holes = [r for r in nfp if signed_area(r) < 0]
    assert len(holes) == 1
    assert abs(abs(signed_area(holes[0])) - 36.0) < 1e-6   # (10-4)^2 free positions


def test_big_piece_covering_a_hole_overlaps():
    """B larger than A's hole, placed over it: the convolution's winding alone says 'free' (Euler
    characteristic 0); the hole-vertex cycles (Clipper2 route) and the face test (arrangement)
    must catch it."""
    frame = [np.array([[0, 0], [20, 0], [20, 20], [0, 20]], float),
             np.array([[8, 8], [8, 12], [12, 12], [12, 8]], float)]
    big = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    for clipper_route in (False, True):
        F = region(no_fit_polygon(Shape(frame), Shape([big]), SCALE, clipper_route))
        assert F.contains(shapely.Point(5, 5))   # big at (5,5)..(15,15) covers the hole


@settings(max_examples=15, deadline=None)
@given(st.integers(201, 900), st.integers(0, 10**6), st.sampled_from([0.0, 2.0]))
@example(n=201, seed=81, spacing=0.0)
def test_dense_outlines_get_simpler_collision_shapes_that_still_contain_them(n, seed, spacing):
    from hybridnest.constants import CLIPPER_RANGE, DENSE_OUTLINE
    from hybridnest.instance import instance_from_dict
    from hybridnest.nfp_cache import collision_rings

    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    wobble = 1 + 0.05 * np.sin(5 * t + seed % 7)   # a dense, smooth, slightly non-convex board
    outline = np.column_stack([30 * wobble * np.cos(t), 20 * wobble * np.sin(t)])
    hole = np.column_stack([5 * np.cos(-t), 5 * np.sin(-t)])
    inst = instance_from_dict({"name": "dense", "spacing": spacing, "items": [
        {"id": "a", "outline": outline.tolist(), "holes": [hole.tolist()]}]})
    rings = collision_rings(inst, 0, CLIPPER_RANGE / inst.length_scale)
    assert sum(len(r) for r in rings) <= DENSE_OUTLINE
    grown = shapely.Polygon(outline, [hole]).buffer(spacing / 2, quad_segs=32)
    assert shapely.Polygon(rings[0], rings[1:]).buffer(1e-9).contains(grown)


def gear(teeth: int, depth: float) -> np.ndarray:
    """A star of `teeth` sharp teeth, `depth` x its radius deep, CCW."""
    t = np.arange(2 * teeth) * (np.pi / teeth)
    r = np.where(np.arange(2 * teeth) % 2 == 0, 10.0, 10.0 * (1 - depth))
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


@pytest.mark.parametrize("teeth", [100, 150])
def test_a_gear_s_collision_shape_loses_teeth_until_its_nfp_is_cheap(teeth):
    # 100 deep teeth: 2e6 crossings in the NFP with itself, 11 s and 0.7 GB; 150: 72 s and 3 GB
    from hybridnest.constants import CLIPPER_RANGE, CROSSING_SAMPLES, NFP_CROSSINGS
    from hybridnest.instance import instance_from_dict
    from hybridnest.nfp_cache import NFPCache, collision_rings

    inst = instance_from_dict({"name": "gears", "spacing": 0.2, "items": [
        {"id": "gear", "outline": gear(teeth, 0.5).tolist(), "quantity": 2}]})
    rings = collision_rings(inst, 0, CLIPPER_RANGE / inst.length_scale)
    ring = np.ascontiguousarray(rings[0])
    assert nfp_module.convolution_crossings(ring, np.ascontiguousarray(-ring), CROSSING_SAMPLES) <= NFP_CROSSINGS
    assert len(ring) < 2 * teeth
    grown = shapely.Polygon(gear(teeth, 0.5)).buffer(0.1, quad_segs=32)
    assert shapely.Polygon(ring).buffer(1e-9).contains(grown)   # material only added
    cache = NFPCache(inst)
    check_nfp(cache.shapes[0].rings, cache.shapes[0].rotated(37.5).rings, seed=teeth)


def test_outlines_of_cheap_nfps_keep_their_collision_shapes():
    from hybridnest.constants import CLIPPER_RANGE
    from hybridnest.geometry import offset_polygon
    from hybridnest.instance import instance_from_dict
    from hybridnest.nfp_cache import collision_rings

    outlines = [star(120, 5), gear(40, 0.3), [[0, 0], [12, 0], [12, 4], [4, 4], [4, 12], [0, 12]]]
    inst = instance_from_dict({"name": "kit", "spacing": 0.5, "items": [
        {"id": str(k), "outline": np.asarray(o).tolist()} for k, o in enumerate(outlines)]})
    scale = CLIPPER_RANGE / inst.length_scale
    for k, it in enumerate(inst.items):
        plain = offset_polygon(it.outline, [], inst.spacing / 2 + 1e-6 * inst.length_scale, scale)
        assert [len(r) for r in collision_rings(inst, k, scale)] == [len(r) for r in plain]


@settings(max_examples=20, deadline=None)
@given(st.integers(3, 40), st.integers(3, 40), st.integers(0, 10**6), st.floats(-360, 360), st.floats(-360, 360))
def test_the_cache_turns_one_stored_nfp_into_every_pose_of_a_pair(n, m, seed, rot_a, rot_b):
    # NFPCache stores NFP(A, R_d B) for item a <= b only and turns it (R_a, or −R_b for a > b):
    # both orders must be the NFP of the turned collision shapes themselves
    from hybridnest.instance import instance_from_dict
    from hybridnest.nfp_cache import NFPCache

    inst = instance_from_dict({"name": "pair", "items": [
        {"id": "a", "outline": star(n, seed).tolist()}, {"id": "b", "outline": star(m, seed + 1, 6.0).tolist()}]})
    cache = NFPCache(inst)
    for a, ra, b, rb in ((0, rot_a, 1, rot_b), (1, rot_b, 0, rot_a)):
        got = cache.oriented(a, ra, b, rb)
        want = region(no_fit_polygon(cache.shapes[a].rotated(ra), cache.shapes[b].rotated(rb), cache.scale))
        assert region(got.rings).symmetric_difference(want).area < 1e-6 * want.area
        assert np.allclose(got.box, want.bounds, atol=1e-6 * inst.length_scale)
        ends = np.vstack([np.roll(r, -1, axis=0) for r in got.rings])
        assert np.array_equal(got.edges, np.hstack([np.vstack(got.rings), ends]))


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10**6), st.lists(st.tuples(st.integers(0, 2), st.floats(-360, 360)), min_size=1, max_size=6),
       st.integers(0, 2), st.floats(-360, 360))
def test_the_cache_turns_the_nfps_against_many_copies_as_each_alone(seed, fixed, b, rot_b):
    # `placed` and `packed` turn every fixed copy's NFP in one kernel call; each copy's rings,
    # edges and box must be those of its own NFP (`oriented`), moved to the copy's position
    from hybridnest.instance import instance_from_dict
    from hybridnest.nfp_cache import NFPCache

    inst = instance_from_dict({"name": "three", "items": [
        {"id": str(k), "outline": star(5 + 7 * k, seed + k).tolist()} for k in range(3)]})
    cache = NFPCache(inst)
    items, rotations = np.array([a for a, _ in fixed]), np.array([r for _, r in fixed])
    positions = np.random.default_rng(seed).uniform(-50, 50, (len(fixed), 2))
    alone = [cache.oriented(a, r, b, rot_b) for a, r in fixed]
    want = [ring + p for nfp, p in zip(alone, positions) for ring in nfp.rings]
    got = cache.placed(items, rotations, positions, b, rot_b)
    assert len(got) == len(want) and all(np.array_equal(g, w) for g, w in zip(got, want))
    edges, first, boxes = cache.packed(tuple(fixed), b, rot_b)
    assert np.array_equal(edges, np.vstack([nfp.edges for nfp in alone]))
    assert np.array_equal(first, np.cumsum([0] + [len(nfp.edges) for nfp in alone]))
    assert np.array_equal(boxes, np.array([nfp.box for nfp in alone]))
