"""analysis/behaviour.py: the single-robot tests (Fig. 2b, Table 1) with scripted pushers, and the non-
static test's hand."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import policies
from jaxtransport.analysis import behaviour
from jaxtransport.config import ConfigError

from tests.helpers import PUSH


def test_single_robot_tests_with_a_scripted_pusher():
    t = behaviour.single_robot_tests(PUSH, trials=4, policy=policies.CONSTANT)
    assert set(t) == {"L", "H", "R", "static", "non-static"}
    # one robot transports L: a blind pusher with motor noise turns the bar in
    # some trials and circles with it, but carries it far in most
    assert np.median(t["L"]["displacement"]) > 1.0
    assert max(t["H"]["displacement"]) < 0.01  # ... but not H
    assert max(t["static"]["displacement"]) < 0.01
    # a pusher that never lets go never repositions
    assert all(sum(t[k]["repositioning"]) == 0 for k in t)
    # the hand moves the non-static object against the robot (which faces +y)
    assert min(t["non-static"]["displacement"]) > 0.1
    rows = behaviour.summarize(t)
    assert [r["test"] for r in rows] == ["L", "H", "R", "static", "non-static"]
    assert rows[0]["trials"] == 4 and rows[0]["trials_none_on_first_long_side"] == 4
    # ... and pushes head-on all the time it touches the object (it faces the face)
    assert all(r["head_on_share"] == 1.0 and r["contact_s_mean"] > 50 for r in rows)
    # in a world with half the traction force (below mu_o m g of L) it cannot
    weak = behaviour.single_robot_tests(PUSH, trials=4, policy=policies.CONSTANT, world={"push_force": 0.43})
    assert max(weak["L"]["displacement"]) < 0.01
    with pytest.raises(ConfigError, match="obj_length is set per trial"):
        behaviour.single_robot_tests(PUSH, trials=1, policy=policies.CONSTANT, world={"obj_length": 0.3})

def test_counter_push_moves_the_object_towards_the_robot():
    from jaxtransport import scenarios
    from jaxtransport.config import SimConfig, default_params
    from jaxtransport.rollout import run_batch

    cfg = SimConfig(n_robots=1, counter_push=True)
    p = default_params(obj_mass=0.6, motor_noise=0.0, counter_force=4.2)
    b = jax.tree_util.tree_map(lambda x: x[None], scenarios.single_start(p, cfg))
    keys = jax.random.split(jax.random.key(0), 1)
    final, tr = run_batch(keys, b, PUSH, p, cfg, policies.CONSTANT, 200, record="events")
    y = np.asarray(tr.obj_pos[0, :, 1])
    assert y[-1] < -0.1  # pushed along -y, against the robot's +y heading
    assert np.asarray(final.bodies.robot_pos)[0, 0, 1] < -0.2 - 0.03  # the robot was pushed back
    assert tr.inputs is None and tr.touch_object.shape == (1, 200, 1)

def test_the_hand_pushes_only_while_the_robot_pushes():
    """The non-static test's hand (SimConfig.counter_rule): a robot that
    touches the object standing still, or drives along its face, is not
    pushing it, so the object stays put under the "pushing" rule (the
    default); under "touching" (before 0.8.13) the hand moves it all the same.
    A robot driving into the face is pushed back under both rules."""
    from jaxtransport import scenarios
    from jaxtransport.config import SimConfig, default_params
    from jaxtransport.rollout import run_batch

    p = default_params(obj_mass=0.6, motor_noise=0.0, counter_force=4.2)
    y = -float(p.obj_width / 2 + p.robot_radius + 0.001)  # touching the y < 0 long face

    def moved(rule, heading, wheels, x=0.0):
        cfg = SimConfig(n_robots=1, counter_push=True, counter_rule=rule)
        b = scenarios.explicit_start([[x, y]], [heading], p, cfg)
        b = jax.tree_util.tree_map(lambda a: a[None], b)
        final, _ = run_batch(jax.random.split(jax.random.key(0), 1), b, jnp.asarray(wheels, jnp.float32), p, cfg,
                             policies.CONSTANT, 20)
        return float(np.linalg.norm(np.asarray(final.bodies.obj_pos)[0]))

    standing, along, into = (np.pi / 2, (0.0, 0.0)), (0.0, (1.0, 1.0)), (np.pi / 2, (1.0, 1.0))
    assert moved("pushing", *standing) < 1e-4 and moved("touching", *standing) > 0.01
    assert moved("pushing", *along, x=-0.1) < 1e-3 and moved("touching", *along, x=-0.1) > 0.01
    assert moved("pushing", *into) > 0.01 and moved("touching", *into) > 0.01
    with pytest.raises(ConfigError, match="counter_rule must be one of pushing, touching"):
        SimConfig(counter_rule="always").validate()
    with pytest.raises(ConfigError, match="counter_rule"):
        behaviour.single_robot_tests(PUSH, trials=1, policy=policies.CONSTANT, hand="hand")
