"""The transport task as a Gymnasium vector environment (optional: ``pip
install -e ".[gymnasium]"``; no brax), for RL libraries built on Gymnasium.

:class:`TransportVectorEnv` steps ``num_envs`` trials of
:class:`jaxtransport.task.TransportTask` as one jitted, vmapped program and
hands NumPy arrays to the agent:

* observation (num_envs, 15 N) float32, action (num_envs, 2 N) in [-1, 1]
  (robot-major wheel commands), reward the per-step increment of the trial
  fitness (:mod:`jaxtransport.task`);
* ``terminations``: the object moved ``success_distance``; ``truncations``:
  ``episode_steps`` control steps ran without success;
* autoreset in the same step (``metadata["autoreset_mode"]`` is
  ``AutoresetMode.SAME_STEP``): a finished trial's last observation is in
  ``infos["final_obs"]`` (masked by ``infos["_final_obs"]``) and the
  observation returned is the first of its next trial;
* ``infos`` also hold every trial's ``f1``, ``f2``, ``f3`` and ``success``.

Trials are drawn from a JAX key: after ``reset(seed=s)`` the c-th draw of
new trials (c = 0 at the reset, then one per step) takes the keys
``jax.random.split(jax.random.fold_in(jax.random.key(s), c), num_envs)``
(:meth:`TransportVectorEnv.trial_keys`), so the same seed gives the same
trials, and trial ``i`` is ``TransportTask.start_trial`` of its key.

    env = TransportVectorEnv(num_envs=64, n_robots=4, episode_steps=900)
    obs, infos = env.reset(seed=0)
    obs, reward, terminated, truncated, infos = env.step(env.action_space.sample())
"""

from __future__ import annotations

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode

from jaxtransport.config import ConfigError
from jaxtransport.task import TransportTask


class TransportVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` transport trials as a Gymnasium ``VectorEnv``; every
    other argument is :class:`jaxtransport.task.TransportTask`'s."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8, **task_args):
        if num_envs < 1:
            raise ConfigError(f"num_envs must be >= 1, got {num_envs}")
        self.task = TransportTask(**task_args)
        self.num_envs = int(num_envs)
        n_obs, n_act = self.task.observation_size, self.task.action_size
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.num_envs, n_obs), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (self.num_envs, n_act), np.float32)
        self._key, self._draws = jax.random.key(0), 0
        self._state = None
        task = self.task

        start = jax.vmap(task.start_trial)

        def restart(ps, obs, ended, next_keys):
            """The trials that ended replaced by new ones from ``next_keys``."""
            fresh, fresh_obs, _ = start(next_keys)
            ps = jax.tree_util.tree_map(lambda a, b: jnp.where(ended.reshape(ended.shape + (1,) * (a.ndim - 1)), b, a),
                                        ps, fresh)
            return ps, jnp.where(ended[:, None], fresh_obs, obs)

        def step(ps, action, next_keys):
            ps, last, reward, done, m = jax.vmap(task.step_trial)(ps, action)
            ended = done > 0
            # new scenes only in a step where some trial ended (most steps: none)
            ps, obs = jax.lax.cond(ended.any(), restart, lambda ps, obs, e, k: (ps, obs), ps, last, ended, next_keys)
            return ps, obs, last, reward, m["success"] > 0, ended & (m["success"] == 0), m

        self._start = jax.jit(start)
        self._step = jax.jit(step)

    def trial_keys(self, seed: int, draw: int) -> jax.Array:
        """The (num_envs,) keys of the ``draw``-th trials after ``reset(seed=seed)``."""
        return self._keys(jax.random.key(seed), draw)

    def _keys(self, key: jax.Array, draw: int) -> jax.Array:
        return jax.random.split(jax.random.fold_in(key, draw), self.num_envs)

    def _next_keys(self) -> jax.Array:
        keys = self._keys(self._key, self._draws)
        self._draws += 1
        return keys

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:  # else the trials go on from the last draw
            self._key, self._draws = jax.random.key(int(seed)), 0
        self._state, obs, m = self._start(self._next_keys())
        return np.asarray(obs), {k: np.asarray(v) for k, v in m.items()}

    def step(self, actions):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        actions = jnp.asarray(actions, jnp.float32).reshape(self.num_envs, -1)
        self._state, obs, last, reward, term, trunc, m = self._step(self._state, actions, self._next_keys())
        term, trunc = np.asarray(term), np.asarray(trunc)
        infos = {k: np.asarray(v) for k, v in m.items()}
        ended = term | trunc
        if ended.any():
            infos["final_obs"] = np.where(ended[:, None], np.asarray(last), 0.0).astype(np.float32)
            infos["_final_obs"] = ended
        return np.asarray(obs), np.asarray(reward, np.float32), term, trunc, infos
