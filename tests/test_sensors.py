"""Hand-computed IR, camera and optic-flow readings."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import noise, sensors
from jaxtransport.config import SimConfig, default_params, noiseless
from jaxtransport.world.bodies import make_bodies, to_world

P = noiseless(default_params())
R = 0.037


def _world(b, cfg):
    """One trial's Bodies as a batch-minor World with a batch of one."""
    return to_world(jax.tree_util.tree_map(lambda x: x[None], b), cfg)


def ir_readings(b, p, cfg):  # (N, 8), per robot as a reader indexes them
    return np.asarray(sensors.ir_readings(_world(b, cfg), p, cfg))[..., 0].T


def camera_readings(b, p, cfg):  # (N, 3)
    return np.asarray(sensors.camera_readings(_world(b, cfg), p, cfg))[..., 0].T


def observe(key, b, p, cfg, mask=None):  # (N, 15), no optic flow
    w = _world(b, cfg)
    u = noise.uniform(noise.trial_seeds(key[None]), 0, (sensors.N_NOISE, cfg.n_robots))
    z = jnp.zeros((cfg.n_robots, 1))
    return np.asarray(sensors.observe(w, z, z, u, p, cfg, mask))[..., 0].T


def bodies(pos, theta, cfg):
    return make_bodies(pos, theta, jnp.zeros(2), 0.0, cfg)


def test_ir_front_sensors_see_the_long_face():
    cfg = SimConfig(n_robots=1)
    gap = 0.02  # robot surface 2 cm below the face, facing it
    b = bodies([[0.0, -0.03 - R - gap]], [math.pi / 2], cfg)
    ir = (ir_readings(b, P, cfg))[0]
    for idx, off in ((0, -17.0), (7, 17.0), (1, -46.0), (6, 46.0)):
        a = math.radians(90 + off)
        oy = -0.03 - R - gap + R * math.sin(a)
        t = (-0.03 - oy) / math.sin(a)
        assert ir[idx] == pytest.approx(max(0.0, 1 - t / 0.05), abs=1e-5)
    assert ir[2] == ir[5] == 0.0  # side sensors look along the face
    assert ir[3] == ir[4] == 0.0  # back sensors look away


def test_ir_sees_robots_and_walls():
    cfg = SimConfig(n_robots=2, walls=True)
    # robot 0 at the origin side of the arena, robot 1 1 cm to its left (sensor 6, +90 deg)
    b = make_bodies([[0.0, -0.8], [-(2 * R + 0.01), -0.8]], [math.pi / 2, 0.0], jnp.zeros(2), 0.0, cfg)
    b = b.replace(obj_pos=jnp.array([0.0, 0.6]))
    ir = (ir_readings(b, P, cfg))
    assert ir[0, 5] == pytest.approx(1 - 0.01 / 0.05, abs=1e-5)
    # robot 1 faces +x towards robot 0: sensors 1 and 8 (+-17 deg) hit it
    assert ir[1, 0] > 0 and ir[1, 7] > 0
    cfg1 = SimConfig(n_robots=1, walls=True)
    b = make_bodies([[0.0, -1.1 + R + 0.03]], [-math.pi / 2], jnp.zeros(2), 0.0, cfg1)
    ir = (ir_readings(b, P, cfg1))[0]
    c = math.cos(math.radians(17))
    gap = 0.03 + R * (1 - c)  # the sensor sits on the body surface, 17 deg off the heading
    assert ir[0] == pytest.approx(1 - gap / c / 0.05, abs=1e-4)


def test_camera_sectors():
    cfg = SimConfig(n_robots=1)
    b = bodies([[0.0, -0.5]], [math.pi / 2], cfg)
    cam = (camera_readings(b, P, cfg))[0]
    half_angle = math.degrees(math.atan2(0.15, 0.47))  # nearest corners span the widest angle
    third = 56.0 / 3
    assert cam[1] == pytest.approx(1.0, abs=1e-5)
    side = (half_angle - third / 2) / third
    assert cam[0] == pytest.approx(side, abs=1e-4)
    assert cam[2] == pytest.approx(side, abs=1e-4)
    b = bodies([[0.0, -0.5]], [-math.pi / 2], cfg)  # facing away
    assert np.all((camera_readings(b, P, cfg)) == 0)
    b = bodies([[-0.5, -0.5]], [math.pi / 2], cfg)  # object to the right, outside the field of view
    assert np.all((camera_readings(b, P, cfg)) == 0)


def test_optic_flow_signs():
    step = float(P.v_max * P.dt)
    flow = jnp.array([[step, 0.0], [-0.5 * step, 0.0], [0.0, 0.25 * step], [0.0, -2 * step]])
    of = np.asarray(sensors.optic_flow_readings(flow[:, 0:1], flow[:, 1:2], P))[..., 0].T
    np.testing.assert_allclose(of[0], [1, 0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(of[1], [0, 0.5, 0, 0], atol=1e-6)
    np.testing.assert_allclose(of[2], [0, 0, 0.25, 0], atol=1e-6)
    np.testing.assert_allclose(of[3], [0, 0, 0, 1], atol=1e-6)  # clipped


def test_noise_bounds_and_mask():
    cfg = SimConfig(n_robots=3)
    p = default_params()
    b = bodies([[0.0, -0.2], [0.3, 0.3], [-0.4, 0.0]], [1.0, 2.0, 3.0], cfg)
    x = observe(jax.random.key(0), b, p, cfg)
    clean = observe(jax.random.key(0), b, noiseless(p), cfg)
    assert x.shape == (3, 15)
    assert x.min() >= 0 and x.max() <= 1
    diff = np.abs(x - clean)
    assert diff[:, :11].max() <= 0.05 + 1e-6 and diff[:, 11:].max() <= 0.025 + 1e-6
    m = sensors.sensor_mask(("optic_flow",))
    xm = observe(jax.random.key(0), b, p, cfg, m)
    assert np.all(xm[:, 11:] == 0) and np.array_equal(xm[:, :11], x[:, :11])
    # the backward part of the flow alone (-X, input 13 of 15)
    mb = sensors.sensor_mask(("optic_flow_backward",))
    assert np.flatnonzero(np.asarray(mb) == 0).tolist() == [12]
    with pytest.raises(ValueError):
        sensors.sensor_mask(("sonar",))
