"""Hand-computed contact and ray geometry."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.world import geometry as G


HALF = jnp.array([0.15, 0.03])


def test_disc_below_long_face():
    n, pen, pt = G.box_disc_contact(jnp.array([0.05, -0.03 - 0.037 - 0.002]), HALF, 0.037)
    np.testing.assert_allclose(n, [0.0, -1.0], atol=1e-6)
    assert float(pen) == pytest.approx(-0.002, abs=1e-6)
    np.testing.assert_allclose(pt, [0.05, -0.03], atol=1e-6)


def test_disc_near_corner_uses_corner_normal():
    c = jnp.array([0.15 + 0.03, 0.03 + 0.04])  # 3-4-5 triangle from the corner
    n, pen, pt = G.box_disc_contact(c, HALF, 0.037)
    np.testing.assert_allclose(n, [0.6, 0.8], atol=1e-6)
    assert float(pen) == pytest.approx(0.037 - 0.05, abs=1e-6)
    np.testing.assert_allclose(pt, [0.15, 0.03], atol=1e-6)


def test_disc_centre_inside_pushed_out_through_nearest_face():
    n, pen, _ = G.box_disc_contact(jnp.array([0.14, 0.0]), HALF, 0.037)
    np.testing.assert_allclose(n, [1.0, 0.0], atol=1e-6)  # 1 cm to the short face, 3 cm to the long ones
    assert float(pen) == pytest.approx(0.037 + 0.01, abs=1e-6)


def test_ray_box_hits_face_and_misses():
    t = G.ray_box(jnp.array([0.0, -0.1]), jnp.array([0.0, 1.0]), HALF)
    assert float(t) == pytest.approx(0.07, abs=1e-6)
    d = jnp.array([math.cos(math.radians(60)), math.sin(math.radians(60))])
    t = G.ray_box(jnp.array([0.0, -0.1]), d, HALF)
    assert float(t) == pytest.approx(0.07 / math.sin(math.radians(60)), abs=1e-6)
    assert np.isinf(float(G.ray_box(jnp.array([0.0, -0.1]), jnp.array([0.0, -1.0]), HALF)))
    assert np.isinf(float(G.ray_box(jnp.array([0.0, -0.1]), jnp.array([1.0, 0.0]), HALF)))  # parallel, outside slab
    assert float(G.ray_box(jnp.array([0.0, 0.0]), jnp.array([1.0, 0.0]), HALF)) == 0.0  # inside


def test_ray_circle_and_walls():
    t = G.ray_circle(jnp.array([0.0, 0.0]), jnp.array([1.0, 0.0]), jnp.array([0.5, 0.0]), 0.1)
    assert float(t) == pytest.approx(0.4, abs=1e-6)
    t = G.ray_circle(jnp.array([0.0, 0.0]), jnp.array([1.0, 0.0]), jnp.array([0.5, 0.2]), 0.1)
    assert np.isinf(float(t))
    t = G.ray_walls(jnp.array([0.5, 0.0]), jnp.array([1.0, 0.0]), 1.1)
    assert float(t) == pytest.approx(0.6, abs=1e-6)
    d = jnp.array([-math.sqrt(0.5), -math.sqrt(0.5)])
    t = G.ray_walls(jnp.array([0.0, -1.0]), d, 1.1)
    assert float(t) == pytest.approx(0.1 / math.sqrt(0.5), abs=1e-5)


def test_frames_round_trip():
    p = jnp.array([[0.3, -0.2]])
    loc = G.to_local(p, jnp.array([0.1, 0.1]), jnp.float32(0.7))
    back = G.to_world(loc, jnp.float32(0.7)) + jnp.array([0.1, 0.1])
    np.testing.assert_allclose(back, p, atol=1e-6)
    assert float(G.wrap_angle(jnp.float32(3 * math.pi / 2))) == pytest.approx(-math.pi / 2, abs=1e-6)
