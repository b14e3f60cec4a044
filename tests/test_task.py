"""task.py: the trial an agent steps (brax-free): scripted pushers through
the task are the rollout's trial, rewards sum to the trial fitness, done at
the step limit, bad arguments refused."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import policies, scenarios
from jaxtransport.config import ConfigError
from jaxtransport.fitness import fitness_components
from jaxtransport.rollout import run_trial
from jaxtransport.task import TransportTask


def test_pushers_through_the_task_are_the_rollouts_trial():
    task = TransportTask(n_robots=2, episode_steps=30)
    key = jax.random.key(3)

    def episode(key):
        ps, obs0, m0 = task.start_trial(key)

        def body(ps, _):
            ps, obs, r, done, m = task.step_trial(ps, jnp.ones(4))
            return ps, (r, done)

        ps, (rewards, done) = jax.lax.scan(body, ps, None, 30)
        return ps, obs0, m0, rewards, done

    ps, obs0, m0, rewards, done = jax.jit(episode)(key)
    k_pose, k_noise = jax.random.split(key)
    bodies = scenarios.evolution_start(k_pose, task.params, task.cfg)
    final, _ = run_trial(k_noise, bodies, jnp.ones(2), task.params, task.cfg, policies.CONSTANT, 30)
    np.testing.assert_allclose(ps.world.rx[:, 0], final.bodies.robot_pos[:, 0], atol=2e-5)
    f = fitness_components(final, 30)
    # the return is F_e - f1(0), f1(0) = N / 2 on the 0.5 m circle
    assert float(m0["f1"]) == pytest.approx(1.0, abs=1e-5) and obs0.shape == (30,)
    assert float(rewards.sum()) == pytest.approx(float(f[0] + f[1] - f[2]) - 1.0, abs=1e-4)
    np.testing.assert_array_equal(np.asarray(done), [0.0] * 29 + [1.0])  # done at the step limit only


def test_bad_task_arguments_are_refused():
    with pytest.raises(ConfigError, match="unknown start 'top'"):
        TransportTask(start="top")
    with pytest.raises(ConfigError, match="episode_steps must be >= 1"):
        TransportTask(episode_steps=0)
    assert TransportTask(n_robots=3).action_size == 6 and TransportTask().dt == pytest.approx(0.13)
