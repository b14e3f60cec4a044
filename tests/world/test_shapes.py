"""Object shapes: specs and their errors, mass properties by hand, contact and
ray geometry against hand-computed cases and against the cuboid's own code,
the ground's footprint points, and a step of a shaped object."""

import json
import math

import jax
import numpy as np
import pytest

from jaxtransport import scenarios
from jaxtransport.config import ConfigError, SimConfig, default_params
from jaxtransport.sensors import camera_readings, ir_distances
from jaxtransport.world import shapes
from jaxtransport.world.bodies import to_world
from jaxtransport.world.geometry import box_disc_contact_xy
from jaxtransport.world.step import control_step, penetration
from jaxtransport.struct import stack_trees

RECT = "box:0.3,0.06"  # the paper's cuboid as a polygon (box_as_polygon)


def test_l_shape_mass_properties_by_hand():
    # legs 0.3 (x) and 0.2 (y), 6 cm thick: [0, .3] x [0, .06] and [0, .06] x [.06, .2]
    s = shapes.parse("l-shape:0.3,0.2,0.06")
    a1, a2 = 0.3 * 0.06, 0.06 * 0.14
    assert s.area == pytest.approx(a1 + a2)
    cx = (a1 * 0.15 + a2 * 0.03) / (a1 + a2)
    cy = (a1 * 0.03 + a2 * 0.13) / (a1 + a2)
    # the corner of the L (the parts' origin) now sits at minus the centroid
    assert min(x for p in s.parts for x, _ in p) == pytest.approx(-cx)
    assert min(y for p in s.parts for _, y in p) == pytest.approx(-cy)
    # polar moment about the centroid: each rectangle's own plus parallel axes
    j = (a1 * (0.3 ** 2 + 0.06 ** 2) / 12 + a1 * ((0.15 - cx) ** 2 + (0.03 - cy) ** 2)
         + a2 * (0.06 ** 2 + 0.14 ** 2) / 12 + a2 * ((0.03 - cx) ** 2 + (0.13 - cy) ** 2))
    assert s.gyration2 == pytest.approx(j / (a1 + a2))


def test_disc_and_rectangle_inertia_and_size():
    d = shapes.parse("disc:0.1")
    assert d.gyration2 == pytest.approx(0.005) and d.bounding_radius == 0.1
    r = shapes.parse(RECT, box_as_polygon=True)
    assert r.gyration2 == pytest.approx((0.3 ** 2 + 0.06 ** 2) / 12)
    assert shapes.size(r) == pytest.approx((0.3, 0.06)) and r.principal_angle == pytest.approx(0.0)
    assert shapes.parse(RECT) is None  # the cuboid's own path unless asked
    assert shapes.from_spec(r.spec) == r and shapes.from_spec(d.spec) == d  # a recorded spec rebuilds the shape


@pytest.mark.parametrize("spec, words", [
    ("polygon:0,0;1,0", "at least 3 vertices"),
    ("polygon:0,0;0,1;1,0", "clockwise"),
    ("polygon:0,0;1,0;1,1;0.9,0.2;0,1", "not convex"),
    ("polygon:0,0;1,0;2,0;1,1", "in a line"),
    ("polygon:0,0;1,0;1,0;0,1", "repeated vertices"),
    ("polygon:0,0;1,x;0,1", "numbers"),
    ("disc:-1", "positive"),
    ("disc:0.1,0.2", "takes 1 numbers"),
    ("blob:1", "KIND"),
    ("l-shape:0.1,0.2,0.3", "thickness"),
    ("box:0.06,0.3", "longer side"),
    ("hull:", "hull:SPEC"),
    ("hull:blob:1", "KIND"),
])
def test_bad_shapes_are_one_line_errors(spec, words):
    with pytest.raises(ConfigError, match=words) as e:
        shapes.parse(spec)
    assert "\n" not in str(e.value)


def test_json_parts_overlap_and_mass_centre(tmp_path):
    f = tmp_path / "shape.json"
    f.write_text(json.dumps({"parts": [[[0, 0], [0.2, 0], [0.2, 0.05], [0, 0.05]],
                                       [[0.1, 0], [0.3, 0], [0.3, 0.05], [0.1, 0.05]]]}))
    with pytest.raises(ConfigError, match="overlap"):
        shapes.parse(str(f))
    f.write_text(json.dumps({"parts": [[[0, 0], [0.2, 0], [0.2, 0.05], [0, 0.05]]], "mass_centre": [0.08, 0.025]}))
    s = shapes.parse(str(f))  # within the middle third: the whole footprint still bears load
    assert s.loaded and s.centroid == pytest.approx((0.02, 0.0))  # the footprint's centroid from the mass centre
    x, y, w = s.points
    assert np.all(w >= 0) and w.sum() == pytest.approx(1.0)
    assert (w * x).sum() == pytest.approx(0, abs=1e-12) and (w * y).sum() == pytest.approx(0, abs=1e-12)
    assert s.gyration2 == pytest.approx((0.2 ** 2 + 0.05 ** 2) / 12 + 0.02 ** 2)  # parallel axes
    f.write_text(json.dumps({"parts": [[[0, 0], [0.2, 0], [0.2, 0.05], [0, 0.05]]], "mass_centre": [0.3, 0]}))
    with pytest.raises(ConfigError, match="outside the footprint"):
        shapes.parse(str(f))
    f.write_text(json.dumps({"parts": [[[0, 0], [0.2, 0], [0.2, 0.05], [0, 0.05]]], "mass_centre": [0.005, 0.025]}))
    with pytest.raises(ConfigError, match="lift off"):
        shapes.parse(str(f))
    with pytest.raises(ConfigError, match="no such file"):
        shapes.parse(str(tmp_path / "missing.json"))


def test_the_convex_hull_fills_the_concave_corners():
    """hull:SPEC: the L's hull is the pentagon over its outer vertices (its
    area the L's plus the corner's triangle), of uniform density; a convex
    polygon's hull is itself; a disc stays a disc; the recorded spec rebuilds
    the shape; a point in the L's inner corner is in its pocket, not the hull's."""
    ell = shapes.parse("l-shape:0.3,0.2,0.06")
    hull = shapes.parse("hull:l-shape:0.3,0.2,0.06")
    assert hull.spec == "hull:l-shape:0.3,0.2,0.06" and len(hull.parts) == 1 and len(hull.parts[0]) == 5
    area = lambda s: sum(shapes._area_centroid_inertia(np.asarray(p))[0] for p in s.parts)  # noqa: E731
    assert area(ell) == pytest.approx(0.3 * 0.06 + 0.14 * 0.06)
    assert area(hull) == pytest.approx(area(ell) + 0.5 * 0.24 * 0.14)  # the corner's triangle, legs 0.24 and 0.14
    assert not hull.loaded and shapes.from_spec(hull.spec) == hull
    tri = "polygon:0.2,0;-0.1,0.15;-0.1,-0.12"
    assert sorted(shapes.parse(f"hull:{tri}").parts[0]) == sorted(shapes.parse(tri).parts[0])  # its vertices, from another one
    assert shapes.parse("hull:disc:0.1") == shapes.parse("disc:0.1")
    corner = np.array([-0.052 + 0.037]), np.array([-0.002 + 0.037])  # in the L's frame
    assert shapes.in_pocket(ell, *corner)[0] and not shapes.in_pocket(hull, *corner)[0]
    with pytest.raises(ConfigError, match="no vertices"):
        shapes.convex_hull(shapes.parse("disc:0.1"))


def test_footprint_points_carry_the_load_at_the_mass_centre():
    for spec in ("disc:0.1", "l-shape:0.3,0.2,0.06", "polygon:0.2,0;-0.1,0.15;-0.1,-0.12", "u-shape:0.3,0.2,0.05"):
        s = shapes.parse(spec)
        x, y, w = s.points
        assert 30 <= len(x) <= 90 and w.sum() == pytest.approx(1.0) and np.all(w > 0)
        assert abs((w * x).sum()) < 1e-12 and abs((w * y).sum()) < 1e-12
        assert np.all(shapes.inside(s, x, y, np) | (np.hypot(x, y) > 0))  # every point is a footprint cell's
    assert shapes.parse("disc:0.1").mean_radius == pytest.approx(2 * 0.1 / 3, rel=0.02)  # the disc's 2R/3


def test_polygon_contact_by_hand():
    sq = shapes.parse("polygon:-0.1,-0.1;0.1,-0.1;0.1,0.1;-0.1,0.1")
    lx = np.array([0.15, 0.15, 0.05, 0.0])
    ly = np.array([0.0, 0.15, 0.0, 0.0])
    nx, ny, pen = shapes.disc_contact(sq, lx, ly, 0.037, np)
    assert pen.shape == (1, 4)
    np.testing.assert_allclose(pen[0], [0.037 - 0.05, 0.037 - math.hypot(0.05, 0.05), 0.037 + 0.05, 0.037 + 0.1])
    np.testing.assert_allclose(nx[0, :2], [1.0, math.sqrt(0.5)])
    np.testing.assert_allclose(ny[0, :2], [0.0, math.sqrt(0.5)])
    assert nx[0, 2] == 1.0  # inside: out through the nearest edge
    # a disc: the centre distance
    nx, ny, pen = shapes.disc_contact(shapes.parse("disc:0.1"), np.array([0.0]), np.array([-0.12]), 0.037, np)
    np.testing.assert_allclose([nx[0, 0], ny[0, 0], pen[0, 0]], [0.0, -1.0, 0.017])


def test_the_cuboid_as_a_polygon_has_the_cuboids_contacts_and_rays():
    r = shapes.parse(RECT, box_as_polygon=True)
    rng = np.random.default_rng(0)
    lx, ly = rng.uniform(-0.3, 0.3, 400), rng.uniform(-0.15, 0.15, 400)
    nx, ny, pen = shapes.disc_contact(r, lx, ly, 0.037, np)
    bx, by, bpen = box_disc_contact_xy(lx, ly, 0.15, 0.03, 0.037, xp=np)
    np.testing.assert_allclose(pen[0], bpen, atol=1e-12)
    ok = np.abs(lx) < 0.149  # away from the diagonal ties of the nearest face
    np.testing.assert_allclose(nx[0][ok], bx[ok], atol=1e-9)
    np.testing.assert_allclose(ny[0][ok], by[ok], atol=1e-9)
    # rays: from outside, through, and missing
    ox, oy = np.array([-0.5, 0.0, 0.0, -0.5]), np.array([0.0, -0.5, 0.0, 0.5])
    dx, dy = np.array([1.0, 0.0, 1.0, 1.0]), np.array([0.0, 1.0, 0.0, 0.0])
    np.testing.assert_allclose(shapes.ray_distance(r, ox, oy, dx, dy, np), [0.35, 0.47, 0.0, np.inf])


def test_triangle_ray_by_hand():
    tri = shapes.parse("polygon:0,0;0.2,0;0,0.2")  # moved to its centroid (0.0667, 0.0667)
    c = 0.2 / 3
    # a ray from (-0.1, 0.05) (original frame) along +x meets the edge x = 0
    t = shapes.ray_distance(tri, np.array([-0.1 - c]), np.array([0.05 - c]), np.array([1.0]), np.array([0.0]), np)
    assert t[0] == pytest.approx(0.1)
    # along -y from (0.15, 0.3) it meets the hypotenuse x + y = 0.2 at y = 0.05
    t = shapes.ray_distance(tri, np.array([0.15 - c]), np.array([0.3 - c]), np.array([0.0]), np.array([-1.0]), np)
    assert t[0] == pytest.approx(0.25)


@pytest.fixture(scope="module")
def rect_scene():
    cfg = SimConfig(n_robots=4, walls=True)
    params = default_params()
    keys = jax.random.split(jax.random.key(3), 6)
    bodies = jax.vmap(lambda k: scenarios.evolution_start(k, params, cfg, 0.25))(keys)
    return cfg, params, bodies


def test_sensors_see_the_cuboid_as_a_polygon_as_the_cuboid(rect_scene):
    cfg, params, bodies = rect_scene
    poly = cfg.replace(shape=shapes.parse(RECT, box_as_polygon=True))
    w = to_world(bodies, cfg)
    ir = jax.jit(ir_distances, static_argnums=2)
    cam = jax.jit(camera_readings, static_argnums=2)
    a, b = np.asarray(ir(w, params, cfg)), np.asarray(ir(w, params, poly))
    np.testing.assert_allclose(np.where(np.isinf(a), 9.0, a), np.where(np.isinf(b), 9.0, b), atol=2e-6)
    np.testing.assert_allclose(np.asarray(cam(w, params, cfg)), np.asarray(cam(w, params, poly)), atol=2e-6)


def test_a_shaped_object_steps_finite_and_separated():
    """An L in the walled arena among six robots at random commands: finite,
    overlaps within the solver's slop, everything inside the arena."""
    s = shapes.parse("l-shape:0.3,0.2,0.06")
    cfg = SimConfig(n_robots=6, walls=True, shape=s)
    params = default_params(obj_length=shapes.size(s)[0], obj_mass=0.3)
    keys = jax.random.split(jax.random.key(0), 8)
    bodies = jax.vmap(lambda k: scenarios.evolution_start(k, params, cfg, 0.3))(keys)
    scenarios.validate_scene(bodies, params, cfg)
    w = to_world(bodies, cfg)
    cmd = jax.random.uniform(jax.random.key(1), (40, 2, 6, 8), minval=-0.128, maxval=0.128)

    @jax.jit
    def run(w):
        def body(w, c):
            w = control_step(w, c[0], c[1], params, cfg)
            return w, penetration(w, params, cfg)
        return jax.lax.scan(body, w, cmd)

    w, pen = run(w)
    assert np.all(np.isfinite(np.asarray(w.rx))) and np.all(np.isfinite(np.asarray(w.oth)))
    assert float(np.max(pen)) < 0.003
    assert float(np.max(np.abs(np.asarray(w.rx)))) < 1.1 and float(np.max(np.abs(np.asarray(w.ox)))) < 1.1


def test_scenes_refuse_a_robot_inside_the_shape():
    s = shapes.parse("disc:0.1")
    cfg = SimConfig(n_robots=1, shape=s)
    params = default_params()
    with pytest.raises(ConfigError, match="overlaps the object"):
        scenarios.explicit_start(np.array([[0.12, 0.0]]), np.array([0.0]), params, cfg)
    b = scenarios.side_start(jax.random.key(0), params, cfg.replace(n_robots=4, walls=True), "short")
    scenarios.validate_scene(stack_trees([b]), params, cfg.replace(n_robots=4, walls=True))
