"""The transport task as a brax environment, and shared per-robot networks
for brax's trainers (optional: ``pip install -e ".[brax]"``).

:class:`TransportEnv` is a ``brax.envs.base.Env`` on the same world step,
sensors, noise and start poses as the rest of the project; one environment
is one trial. It is registered with brax as ``"jaxtransport"``, so
``brax.envs.get_environment("jaxtransport", n_robots=6)`` builds it.

* observation: the 15 inputs of every robot, robot-major, flat (15 N,);
* action: left/right wheel commands of every robot in [-1, 1], robot-major
  (l0, r0, l1, r1, ...), flat (2 N,); values outside are clipped;
* reward: the per-step increment of the paper's trial fitness
  ``F(t) = f1(t) + f2(t) - t / T`` (MODEL.md section 4: f1 the robots'
  closeness to the object, f2 its displacement, T = ``episode_steps``), so an
  episode's return is ``F_e - f1(0)``: the trial fitness less the constant
  closeness of the start poses (``N / 2`` for the evolution start on the
  0.5 m circle);
* done: the object moved ``success_distance`` (the trial ends and is frozen,
  as in evolution) or ``episode_steps`` control steps have run.

It has what brax's own wrappers read (``dt``, ``sys.actuator.ctrl_range``),
so ``brax.envs.wrappers.gym.GymWrapper`` / ``VectorGymWrapper`` (extra
``[brax]``, which installs gym) and ``dm_env.DmEnvWrapper`` (dm-env) run it;
:mod:`jaxtransport.vector_env` is a Gymnasium vector environment over the
same task (:class:`jaxtransport.task.TransportTask`; extra ``[gymnasium]``,
no brax).

:meth:`TransportEnv.step` is :func:`jaxtransport.env.step`, the step
``rollout.simulate`` scans, with the same counter-based noise; the
non-static test's hand is the same option (``counter_push``). A CTRNN
stepped through the environment gives the trial the rest of the project
gives (``tests/test_envs.py``); :meth:`TransportEnv.reset_to` starts from a
given scene (a Fig. 2a or single-robot start).

Keys: ``reset`` takes a typed ``jax.random.key`` or an old-style
``jax.random.PRNGKey`` (what brax's wrappers split and pass).

Homogeneous control, as in the paper, is the network's part: brax's trainers
learn one network from the whole observation to the whole action, and
:func:`make_es_networks` / :func:`make_ppo_networks` make that network one
MLP applied to every robot's 15 inputs with shared weights (pass them as
``network_factory``); brax's own factories give a centralised controller.
"""

from __future__ import annotations


import contextlib
import sys
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np

with contextlib.redirect_stdout(sys.stderr):  # some brax releases print "Failed to import warp" on import
    from brax.envs import register_environment
    from brax.envs.base import Env, State

from jaxtransport.config import ConfigError
from jaxtransport.sensors import N_INPUTS
from jaxtransport.task import STARTS, TransportState, TransportTask
from jaxtransport.world.bodies import Bodies


def _device_put_replicated(x, devices):
    """What ``jax.device_put_replicated`` did before jax 0.10 removed it: a
    copy of every leaf of ``x`` on each device, stacked on a new leading axis."""
    mesh = jax.sharding.Mesh(np.array(devices), ("replica",))
    spec = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("replica"))
    return jax.tree_util.tree_map(lambda a: jax.device_put(jnp.stack([jnp.asarray(a)] * len(devices)), spec), x)


# brax 0.14.2 (the newest the registries serve) calls jax.device_put_replicated
# in its PPO, SAC and APG trainers; jax 0.10 removed it. Restoring it here lets
# those trainers run on the jax the project installs, instead of pinning an
# older jax for everything in the brax extra.
if not hasattr(jax, "device_put_replicated"):
    jax.device_put_replicated = _device_put_replicated


class ActuatorSystem:
    """The part of a brax ``System`` that brax's wrappers use with an
    environment that is not a ``PipelineEnv``: ``actuator.ctrl_range``."""

    def __init__(self, action_size: int):
        self.actuator = SimpleNamespace(ctrl_range=np.tile(np.array([[-1.0, 1.0]], np.float32),
                                                                 (action_size, 1)))


class TransportEnv(TransportTask, Env):
    """N e-pucks and a cuboid as a brax ``Env``: :class:`TransportTask`'s
    trial in brax's ``State`` (its arguments, :mod:`jaxtransport.task`)."""

    @property
    def backend(self) -> str:
        return "jaxtransport"

    @property
    def sys(self) -> ActuatorSystem:
        """What brax's gym and dm_env wrappers read of a physics system: the
        action bounds, ``sys.actuator.ctrl_range`` (2 N, 2), every wheel in
        [-1, 1]."""
        return ActuatorSystem(self.action_size)

    def reset(self, rng: jax.Array) -> State:
        return self._state(*self.start_trial(rng))

    def reset_to(self, bodies: Bodies, noise_key: jax.Array) -> State:
        """The state at step 0 of the scene ``bodies`` (one trial, no batch
        axis), its noise drawn from ``noise_key``: the trial ``run_trial(noise_key,
        bodies, ...)`` runs."""
        return self._state(*self.start_trial_at(bodies, noise_key))

    def step(self, state: State, action: jax.Array) -> State:
        ps, obs, reward, done, metrics = self.step_trial(state.pipeline_state, action)
        metrics = {**state.metrics, **metrics}  # keep wrappers' keys
        return state.replace(pipeline_state=ps, obs=obs, reward=reward, done=done, metrics=metrics)

    @staticmethod
    def _state(ps, obs, metrics) -> State:
        zero = jnp.zeros(())
        return State(pipeline_state=ps, obs=obs, reward=zero, done=zero, metrics=metrics)


register_environment("jaxtransport", TransportEnv)


# --- shared per-robot networks -------------------------------------------------


def _shared_module(n_robots: int, out_per_robot: int, hidden: tuple[int, ...], activation):
    """A flax module: (..., 15 N) -> the same MLP on every robot's (15,) ->
    (..., out_per_robot N), laid out as brax's action distributions expect:
    first every robot's first half of outputs (the means), then the second
    halves (the scales), each robot-major."""
    from flax import linen

    class SharedMLP(linen.Module):
        @linen.compact
        def __call__(self, obs):
            x = obs.reshape(obs.shape[:-1] + (n_robots, N_INPUTS))
            for i, h in enumerate(hidden):
                x = activation(linen.Dense(h, name=f"hidden_{i}")(x))
            y = linen.Dense(out_per_robot, name="out")(x)  # (..., N, out)
            half = out_per_robot // 2
            loc = y[..., :half].reshape(obs.shape[:-1] + (-1,))
            scale = y[..., half:].reshape(obs.shape[:-1] + (-1,))
            return jnp.concatenate([loc, scale], -1)

    return SharedMLP()


def shared_policy_network(n_robots: int, preprocess_observations_fn=None, hidden_layer_sizes=(32, 32),
                          activation=None):
    """A brax ``FeedForwardNetwork`` whose policy is one MLP shared by all
    robots (15 inputs -> a Normal-tanh distribution over 2 wheel commands)."""
    from brax.training import networks, types
    from flax import linen

    pre = preprocess_observations_fn or types.identity_observation_preprocessor
    module = _shared_module(n_robots, 4, tuple(hidden_layer_sizes), activation or linen.tanh)

    def apply(processor_params, policy_params, obs):
        return module.apply(policy_params, pre(obs, processor_params))

    dummy = jnp.zeros((1, n_robots * N_INPUTS))
    return networks.FeedForwardNetwork(init=lambda key: module.init(key, dummy), apply=apply)


def _robots(observation_size) -> int:
    if isinstance(observation_size, (tuple, list)):  # brax's PPO passes the shape, (15 N,)
        observation_size = observation_size[-1]
    if not isinstance(observation_size, int) or observation_size % N_INPUTS:
        raise ConfigError(f"observation size {observation_size} is not 15 inputs per robot")
    return observation_size // N_INPUTS


def make_es_networks(observation_size: int, action_size: int, preprocess_observations_fn=None,
                     hidden_layer_sizes=(32, 32), activation=None):
    """``network_factory`` for ``brax.training.agents.es.train``: the shared per-robot policy."""
    from brax.training import distribution
    from brax.training.agents.es.networks import ESNetworks

    n = _robots(observation_size)
    return ESNetworks(
        policy_network=shared_policy_network(n, preprocess_observations_fn, hidden_layer_sizes, activation),
        parametric_action_distribution=distribution.NormalTanhDistribution(event_size=action_size),
    )


def make_ppo_networks(observation_size: int, action_size: int, preprocess_observations_fn=None,
                      policy_hidden_layer_sizes=(32, 32), value_hidden_layer_sizes=(64, 64), activation=None,
                      **_ignored):
    """``network_factory`` for ``brax.training.agents.ppo.train``: the shared
    per-robot policy and brax's MLP value function over the whole observation."""
    from brax.training import distribution, networks, types

    with contextlib.redirect_stdout(sys.stderr):
        from brax.training.agents.ppo.networks import PPONetworks
    from flax import linen

    n = _robots(observation_size)
    pre = preprocess_observations_fn or types.identity_observation_preprocessor
    value = networks.make_value_network(observation_size, preprocess_observations_fn=pre,
                                        hidden_layer_sizes=value_hidden_layer_sizes,
                                        activation=activation or linen.tanh)
    return PPONetworks(
        policy_network=shared_policy_network(n, pre, policy_hidden_layer_sizes, activation),
        value_network=value,
        parametric_action_distribution=distribution.NormalTanhDistribution(event_size=action_size),
    )


__all__ = ["STARTS", "TransportEnv", "TransportState", "TransportTask", "make_es_networks", "make_ppo_networks",
           "shared_policy_network"]
