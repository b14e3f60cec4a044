"""world/contacts.py: force travels through chains of robots; random scenes stay finite and separated."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import policies, scenarios
from jaxtransport.config import SimConfig, default_params, noiseless
from jaxtransport.rollout import run_batch

from tests.helpers import R, _stack


def test_force_travels_through_a_chain_of_robots():
    """Two robots in a column (the back one pushing the front one) move a mass
    that one robot cannot, and the front robot alone cannot."""
    p = noiseless(default_params(obj_mass=1.6 * 0.175, success_distance=100.0))  # needs > 1.6 F_r
    y0 = -(0.03 + R + 0.001)
    col = SimConfig(n_robots=2)
    chain = scenarios.make_bodies([[0.0, y0], [0.0, y0 - 2 * R - 0.001]], [math.pi / 2] * 2, jnp.zeros(2), 0.0, col)
    one = SimConfig(n_robots=1)
    single = scenarios.make_bodies([[0.0, y0]], [math.pi / 2], jnp.zeros(2), 0.0, one)
    keys = jax.random.split(jax.random.key(0), 1)
    f2, _ = run_batch(keys, _stack(chain), jnp.ones(2), p, col, policies.CONSTANT, 150)
    f1, _ = run_batch(keys, _stack(single), jnp.ones(2), p, one, policies.CONSTANT, 150)
    assert float(jnp.linalg.norm(f2.bodies.obj_pos[0])) > 0.3
    assert float(jnp.linalg.norm(f1.bodies.obj_pos[0])) < 0.01

@pytest.mark.slow
def test_random_scenes_stay_finite_and_separated():
    """10^5 scene-steps (128 scenes x 800 steps) of 6 robots under random
    commands in a walled arena: finite, penetration <= 3 mm, all inside."""
    cfg = SimConfig(n_robots=6, walls=True)
    p = default_params(obj_mass=0.3, success_distance=100.0)
    n = 128
    keys = jax.random.split(jax.random.key(3), n)
    radius = jax.random.uniform(jax.random.key(4), (n,), minval=0.2, maxval=0.9)
    bodies = jax.vmap(lambda k, r: scenarios.evolution_start(k, p, cfg, r))(keys, radius)
    final, tr = run_batch(keys, bodies, jnp.zeros(2), p, cfg, policies.RANDOM, 800, record=True)
    assert np.all(np.isfinite(np.asarray(tr.robot_pos))) and np.all(np.isfinite(np.asarray(tr.obj_pos)))
    assert float(np.max(np.asarray(tr.penetration))) <= 0.003
    assert float(np.max(np.abs(np.asarray(tr.robot_pos)))) <= 1.1
    # friction never creates energy: with motors off, kinetic energy only decays
    cmd0 = jnp.zeros(2)
    f2, tr2 = run_batch(keys, final.bodies, cmd0, p, cfg, policies.CONSTANT, 20, record=True)
    ke = 0.5 * float(p.obj_mass) * np.sum(np.diff(np.asarray(tr2.obj_pos), axis=1) ** 2, -1)
    assert np.all(ke[:, -1] <= ke[:, 0] + 1e-12)
