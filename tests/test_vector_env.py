"""vector_env.py: the Gymnasium vector environment: spaces, the native
task's trials and rewards, termination at success, truncation at the step
limit, autoreset in the same step. Skipped without gymnasium (``pip install
-e ".[gymnasium]"``)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("gymnasium")

from jaxtransport.config import ConfigError  # noqa: E402
from jaxtransport.vector_env import TransportVectorEnv  # noqa: E402


def test_an_episode_matches_the_native_task_and_truncates():
    env = TransportVectorEnv(num_envs=3, n_robots=2, episode_steps=4)
    assert env.single_observation_space.shape == (30,) and env.action_space.shape == (3, 4)
    obs, infos = env.reset(seed=5)
    assert obs.shape == (3, 30) and obs.dtype == np.float32 and set(infos) >= {"f1", "f2", "f3", "success"}
    # the native task on the same keys, the same actions
    task, keys = env.task, env.trial_keys(5, 0)
    ps, nobs, _ = jax.vmap(task.start_trial)(keys)
    np.testing.assert_allclose(obs, np.asarray(nobs), atol=1e-6)
    actions = np.tile(np.array([[1.0, 1.0, 0.5, -0.5]], np.float32), (3, 1))
    for t in range(4):
        obs, reward, term, trunc, infos = env.step(actions)
        ps, nobs, nrew, ndone, _ = jax.vmap(task.step_trial)(ps, jnp.asarray(actions))
        np.testing.assert_allclose(reward, np.asarray(nrew), atol=1e-6)
        assert not term.any()
        assert trunc.all() == (t == 3) and ("final_obs" in infos) == (t == 3)
    np.testing.assert_allclose(infos["final_obs"], np.asarray(nobs), atol=1e-6)  # the trial's last observation
    _, first, _ = jax.vmap(task.start_trial)(env.trial_keys(5, 4))  # and the next trials began (draw 4)
    np.testing.assert_allclose(obs, np.asarray(first), atol=1e-6)
    assert env.observation_space.contains(obs)


def test_success_terminates_and_the_same_seed_gives_the_same_trials():
    # one robot facing a long face pushes the 150 g object 2 mm within ~30 steps
    args = dict(num_envs=2, n_robots=1, episode_steps=100, start="long", success_distance=0.002)
    env = TransportVectorEnv(**args)
    obs, _ = env.reset(seed=1)
    np.testing.assert_array_equal(TransportVectorEnv(**args).reset(seed=1)[0], obs)
    ended = np.zeros(2, bool)
    for _ in range(100):
        _, _, term, trunc, infos = env.step(np.ones((2, 2), np.float32))
        assert not trunc.any()
        ended |= term
        if ended.all():
            break
    assert ended.all() and infos["success"].dtype == np.float32
    with pytest.raises(ConfigError, match="num_envs must be >= 1"):
        TransportVectorEnv(num_envs=0)
    with pytest.raises(RuntimeError, match="reset"):
        TransportVectorEnv(num_envs=1).step(np.zeros((1, 8), np.float32))


def test_the_readme_snippet_runs():
    from tests.test_readme import snippets

    (code,) = [b for b in snippets() if "vector_env" in b]
    ns: dict = {}
    exec(compile(code.replace("num_envs=64", "num_envs=2").replace("episode_steps=900", "episode_steps=3"),
                 "README.md", "exec"), ns)
    assert ns["obs"].shape == (2, 60) and ns["reward"].shape == (2,)
