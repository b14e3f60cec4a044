"""world/drive.py: a blocked robot stalls, a free one reaches v_max."""

import math

import jax
import jax.numpy as jnp
import pytest

from jaxtransport import policies, scenarios
from jaxtransport.config import SimConfig, default_params, noiseless
from jaxtransport.rollout import run_batch

from tests.helpers import R, _stack


def test_blocked_robot_stalls_and_free_robot_reaches_vmax():
    cfg = SimConfig(n_robots=1, walls=True)
    p = noiseless(default_params())
    b = scenarios.make_bodies([[0.0, -1.1 + R + 0.001]], [-math.pi / 2], jnp.zeros(2), 0.0, cfg)  # facing the wall
    free = scenarios.make_bodies([[0.0, -0.5]], [0.0], jnp.zeros(2), math.pi / 2, cfg)
    keys = jax.random.split(jax.random.key(0), 2)
    final, tr = run_batch(keys, _stack(b, free), jnp.ones(2), p, cfg, policies.CONSTANT, 30, record=True)
    assert abs(float(final.bodies.robot_pos[0, 0, 1]) - (-1.1 + R)) < 0.003
    speed = float(jnp.linalg.norm(final.bodies.robot_vel[1, 0]))
    assert speed == pytest.approx(0.128, rel=0.01)
