"""world/step.py: static friction holds below the threshold; the substep jitted equals eager and agrees
with the reference step."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import policies, scenarios
from jaxtransport.config import SimConfig, default_params, noiseless
from jaxtransport.rollout import run_batch
from jaxtransport.world import step as world_step
from jaxtransport.world.bodies import from_world, to_world

from tests import reference_physics as ref
from tests.helpers import R, _stack


def test_object_at_rest_stays_at_rest_and_probe_below_threshold_holds():
    cfg = SimConfig(n_robots=1)
    p = noiseless(default_params(obj_mass=0.4, obj_length=0.4))
    mg = float(p.mu_object * p.obj_mass * p.gravity)
    far = scenarios.make_bodies([[5.0, 5.0]], [0.0], jnp.zeros(2), 0.3, cfg)
    keys = jax.random.split(jax.random.key(0), 1)
    for force, point in (([0.0, 0.97 * mg], [0.0, 0.0]), ([0.0, 0.40 * mg], [0.2, 0.0]), ([0.0, 0.0], [0.0, 0.0])):
        pp = p.replace(ext_force=jnp.array(force, jnp.float32), ext_point=jnp.array(point, jnp.float32))
        final, _ = run_batch(keys, _stack(far), jnp.zeros(2), pp, cfg, policies.CONSTANT, 60)
        assert float(jnp.linalg.norm(final.bodies.obj_pos[0])) < 1e-4  # no creep
        assert abs(float(final.bodies.obj_theta[0]) - 0.3) < 1e-3  # < 0.06 deg in 8 s

def _minor(bodies_list, cfg):
    return to_world(jax.tree_util.tree_map(lambda *x: jnp.stack(x), *bodies_list), cfg)

def test_substep_jit_equals_eager():
    cfg = SimConfig(n_robots=2, substeps=1, iterations=2, walls=True, unroll=True)
    p = default_params()
    b = scenarios.make_bodies([[0.0, -0.03 - R - 0.0005], [0.2, 0.2]], [math.pi / 2, 0.3], jnp.zeros(2), 0.1, cfg)
    w = _minor([b, b], cfg)
    cl, cr = jnp.array([[0.128] * 2, [0.05] * 2]), jnp.array([[0.128] * 2, [-0.1] * 2])
    with jax.disable_jit():
        eager = world_step.substep(w, cl, cr, p, cfg)
    jitted = jax.jit(world_step.substep, static_argnums=4)(w, cl, cr, p, cfg)
    for a, c in zip(jax.tree_util.tree_leaves(eager), jax.tree_util.tree_leaves(jitted)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(c), rtol=1e-5, atol=1e-6)

def _reference_bodies(b, cfg):
    return ref.make_bodies(b.robot_pos, b.robot_theta, b.obj_pos, b.obj_theta, cfg)

@pytest.mark.parametrize("ground", ["ellipse", "points"])
@pytest.mark.slow
def test_drive_and_contacts_agree_with_the_previous_step(ground):
    """Where the model did not change (wheels, robot-robot and robot-wall
    contacts; with the same ground model, robots pushing an object), the batch-minor
    step follows the per-trial step of jaxtransport 0.3 (tests/reference_physics.py)
    to float32 rounding over 40 control steps; with ground="points" also
    while the object slides. The final contact pass is new (it changes how
    deep a pusher sits in a sliding object), so it is off here."""
    cfg = SimConfig(n_robots=3, substeps=4, iterations=3, walls=True, unroll=False, ground=ground,
                    final_contacts=False)
    rcfg = cfg.replace(ground="points")
    heavy = noiseless(default_params(obj_mass=2.0))
    light = noiseless(default_params(obj_mass=0.2))
    y0 = -(0.03 + R + 0.001)
    scenes = [
        # two robots colliding head-on beside a third driving into a wall
        (heavy, scenarios.make_bodies([[0.5, 0.5], [0.7, 0.5], [0.0, -1.1 + R + 0.02]], [0.0, math.pi, -math.pi / 2],
                                      [0.0, 0.3], 0.2, cfg), [[1, 1], [1, 0.8], [0.9, 1]]),
        # three robots pushing a stuck object, one of them through another
        (heavy, scenarios.make_bodies([[0.0, y0], [0.1, y0], [0.1, y0 - 2 * R - 0.001]], [math.pi / 2] * 3,
                                      [0.0, 0.0], 0.0, cfg), [[1, 1], [1, 0.9], [1, 1]]),
    ]
    if ground == "points":
        # the ground model is the same too: pushing a stuck object, and a sliding one
        scenes.append((light, scenes[1][1], [[1, 1], [1, 0.9], [1, 1]]))
    else:
        # the ellipse holds a stuck object exactly still from the first pass,
        # where one Gauss-Seidel sweep over 16 points lets it give ~0.1 mm
        scenes = scenes[:1]
    new = jax.jit(lambda w, s, p: jax.lax.fori_loop(
        0, 40, lambda i, w: world_step.control_step(w, s[:, 0:1], s[:, 1:2], p, cfg), w))
    old = jax.jit(lambda b, s, p: jax.lax.fori_loop(0, 40, lambda i, b: ref.control_step(b, s, p, rcfg), b))
    for p, b, cmd in scenes:
        speed = jnp.asarray(cmd, jnp.float32) * p.v_max  # (N, 2)
        w = new(_minor([b], cfg), speed, p)
        rb = old(_reference_bodies(b, rcfg), speed, p)
        got = jax.tree_util.tree_map(lambda x: x[0], from_world(w))
        np.testing.assert_allclose(np.asarray(got.robot_pos), np.asarray(rb.robot_pos), atol=2e-5)
        np.testing.assert_allclose(np.asarray(got.robot_theta), np.asarray(rb.robot_theta), atol=1e-4)
        np.testing.assert_allclose(np.asarray(got.obj_pos), np.asarray(rb.obj_pos), atol=2e-5)
        np.testing.assert_allclose(float(got.obj_theta), float(rb.obj_theta), atol=1e-4)
        assert float(jnp.max(jnp.abs(got.robot_pos - b.robot_pos))) > 1e-3  # they did move
