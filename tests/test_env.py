"""env.py: the one environment step the rollout scans and the brax
environment wraps: reset, clipping, freezing at success, contacts, the
non-static test's hand."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import env
from jaxtransport.config import SimConfig, default_params, noiseless
from jaxtransport.world.bodies import make_bodies, to_world

CFG = SimConfig(n_robots=2)
P = noiseless(default_params())


def _world(robot_pos, robot_theta, cfg=CFG):
    b = make_bodies(robot_pos, robot_theta, (0.0, 0.0), 0.0, cfg)
    return to_world(jax.tree_util.tree_map(lambda x: x[None], b), cfg)  # one trial


def test_reset_starts_at_rest_with_no_flow():
    s = env.reset(_world([[0.0, -0.1], [0.5, 0.5]], [np.pi / 2, 0.0]))
    assert s.fx.shape == (2, 1) and float(jnp.abs(s.fx).max()) == 0.0
    assert not bool(s.done[0]) and int(s.used[0]) == 0
    np.testing.assert_array_equal(s.sx, s.world.ox)


def test_commands_are_clipped_and_a_done_trial_is_frozen():
    w = _world([[0.5, 0.5], [-0.5, -0.5]], [0.0, 1.0])
    s0 = env.reset(w)
    u = env.noise_at(jnp.zeros((2, 1), jnp.uint32), 0, 2)  # seeds (2, *B)
    assert u.shape == (env.N_NOISE + 2, 2, 1)
    one = env.step(s0, jnp.ones((2, 2, 1)), u, P, CFG)
    five = env.step(s0, 5.0 * jnp.ones((2, 2, 1)), u, P, CFG)  # clipped to 1
    for a, b in zip(jax.tree_util.tree_leaves(one), jax.tree_util.tree_leaves(five)):
        np.testing.assert_array_equal(a, b)
    assert int(one.used[0]) == 1 and float(one.fx[0, 0]) > 0  # drove forward: positive optic flow
    done = s0.replace(done=jnp.ones((1,), bool))
    frozen = env.step(done, jnp.ones((2, 2, 1)), u, P, CFG)
    for a, b in zip(jax.tree_util.tree_leaves(frozen), jax.tree_util.tree_leaves(done)):
        np.testing.assert_array_equal(a, b)


def test_success_when_the_object_moved_the_success_distance():
    s0 = env.reset(_world([[0.5, 0.5], [-0.5, -0.5]], [0.0, 1.0]))
    moved = s0.replace(world=s0.world.replace(ox=s0.world.ox + 2.5))
    u = env.noise_at(jnp.zeros((2, 1), jnp.uint32), 0, 2)  # seeds (2, *B)
    assert bool(env.step(moved, jnp.zeros((2, 2, 1)), u, P, CFG).done[0])
    assert not bool(env.step(s0, jnp.zeros((2, 2, 1)), u, P, CFG).done[0])


def test_contacts_within_five_millimetres():
    r = float(P.robot_radius)
    w = _world([[0.0, -0.03 - r - 0.004], [0.0, -0.03 - 3 * r - 0.004 - 0.003]], [np.pi / 2, np.pi / 2])
    touch_obj, touch_rr = env.contacts(w, P, CFG)
    assert bool(touch_obj[0, 0]) and not bool(touch_obj[1, 0])
    assert bool(touch_rr[0, 1, 0]) and bool(touch_rr[1, 0, 0]) and not bool(touch_rr[0, 0, 0])


def test_the_hand_pushes_against_the_pushers_heading():
    r = float(P.robot_radius)
    w = _world([[0.0, -0.03 - r], [1.0, 1.0]], [np.pi / 2, 0.0])  # robot 0 faces the long face, robot 1 is away
    speed = jnp.ones((2, 2, 1))
    off = env.counter_push(w, speed, P.replace(counter_force=jnp.float32(2.0)), CFG)  # no hand in this scene
    np.testing.assert_array_equal(off.ext_force, P.ext_force)
    hand = SimConfig(n_robots=2, counter_push=True)
    p = env.counter_push(w, speed, P.replace(counter_force=jnp.float32(2.0)), hand)
    np.testing.assert_allclose(np.asarray(p.ext_force)[:, 0], [0.0, -2.0], atol=1e-6)  # against +y, its heading
    backing = env.counter_push(w, -speed, P.replace(counter_force=jnp.float32(2.0)), hand)
    np.testing.assert_allclose(np.asarray(backing.ext_force)[:, 0], [0.0, 0.0], atol=1e-6)  # backing off: no push
