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

import jax
import jax.numpy as jnp
import numpy as np

with contextlib.redirect_stdout(sys.stderr):  # some brax releases print "Failed to import warp" on import
    from brax.envs import register_environment
    from brax.envs.base import Env, State

from jaxtransport import env, fitness, noise, scenarios
from jaxtransport.config import MASS_PER_ROBOT, ConfigError, SimConfig, default_params, validate_params
from jaxtransport.env import EnvState
from jaxtransport.sensors import N_INPUTS, sensor_mask
from jaxtransport.struct import pytree_dataclass
from jaxtransport.world.bodies import Bodies, World, to_world

STARTS = ("evolution", "long", "short")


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


@pytree_dataclass
class TransportState:
    """The environment's ``pipeline_state``: one trial, batch-minor with a
    trailing batch of one (robots (N, 1), object (1,))."""

    env: EnvState  # the shared step's state (world, optic flow, start, steps used, done)
    seeds: jnp.ndarray  # (2, 1) uint32 noise stream of the trial
    obj_start: jnp.ndarray  # (2,)
    t: jnp.ndarray  # () int32 control steps run (the noise counter)
    fitness: jnp.ndarray  # () F(t)

    @property
    def world(self) -> World:
        return self.env.world


class TransportEnv(Env):
    """N e-pucks and a cuboid (see the module docstring for the interface).

    ``obj_mass`` defaults to N x 150 g (MODEL.md); ``start`` is the evolution
    placement (robots on a 0.5 m circle) or the Fig. 2a rows at the long or
    short sides; ``walls`` puts the 2.2 m arena around the scene;
    ``disable_sensors`` zeroes those inputs (``optic_flow``, ``camera``,
    ``ir``)."""

    def __init__(self, n_robots: int = 4, obj_length: float = 0.30, obj_mass: float | None = None,
                 success_distance: float = 2.0, episode_steps: int = 900, start: str = "evolution",
                 walls: bool = False, disable_sensors: tuple[str, ...] = (), substeps: int = SimConfig.substeps,
                 iterations: int = SimConfig.iterations, ground: str = SimConfig.ground, params=None,
                 counter_push: bool = False, counter_rule: str = SimConfig.counter_rule):
        if start not in STARTS:
            raise ConfigError(f"unknown start {start!r}; choose from {', '.join(STARTS)}")
        if episode_steps < 1:
            raise ConfigError(f"episode_steps must be >= 1, got {episode_steps}")
        self.cfg = SimConfig(n_robots=n_robots, walls=walls, substeps=substeps, iterations=iterations,
                             ground=ground, counter_push=counter_push, counter_rule=counter_rule).validate()
        mass = n_robots * MASS_PER_ROBOT[0] if obj_mass is None else obj_mass
        # ``params``: a whole SimParams instead (e.g. the non-static test's hand force, a changed world)
        self.params = params if params is not None else default_params(obj_length=obj_length, obj_mass=mass,
                                                                       success_distance=success_distance)
        validate_params(self.params)
        self.mask = sensor_mask(tuple(disable_sensors)) if disable_sensors else None
        self.episode_steps = int(episode_steps)
        self.start = start

    # --- brax's interface --------------------------------------------------

    @property
    def observation_size(self) -> int:
        return self.cfg.n_robots * N_INPUTS

    @property
    def action_size(self) -> int:
        return 2 * self.cfg.n_robots

    @property
    def backend(self) -> str:
        return "jaxtransport"

    def reset(self, rng: jax.Array) -> State:
        if not jnp.issubdtype(rng.dtype, jax.dtypes.prng_key):
            rng = jax.random.wrap_key_data(rng)
        k_pose, k_noise = jax.random.split(rng)
        if self.start == "evolution":
            bodies = scenarios.evolution_start(k_pose, self.params, self.cfg)
        else:
            bodies = scenarios.side_start(k_pose, self.params, self.cfg, self.start)
        return self.reset_to(bodies, k_noise)

    def reset_to(self, bodies: Bodies, noise_key: jax.Array) -> State:
        """The state at step 0 of the scene ``bodies`` (one trial, no batch
        axis), its noise drawn from ``noise_key``: the trial ``run_trial(noise_key,
        bodies, ...)`` runs."""
        world = to_world(jax.tree_util.tree_map(lambda x: x[None], bodies), self.cfg)
        ps = TransportState(env=env.reset(world), seeds=noise.trial_seeds(noise_key[None]),
                            obj_start=bodies.obj_pos, t=jnp.zeros((), jnp.int32), fitness=jnp.zeros(()))
        f = self._components(ps)
        ps = ps.replace(fitness=f[0] + f[1] - f[2])
        zero = jnp.zeros(())
        return State(pipeline_state=ps, obs=self._observe(ps), reward=zero, done=zero,
                     metrics={"f1": f[0], "f2": f[1], "f3": f[2], "success": zero})

    def step(self, state: State, action: jax.Array) -> State:
        ps: TransportState = state.pipeline_state
        n = self.cfg.n_robots
        cmd = action.reshape(n, 2).T[..., None]  # (2, N, 1), clipped by the step
        ps = ps.replace(env=env.step(ps.env, cmd, self._noise(ps), self.params, self.cfg), t=ps.t + 1)
        f = self._components(ps)
        fit = f[0] + f[1] - f[2]
        success = ps.env.done[0].astype(jnp.float32)
        done = jnp.maximum(success, (ps.t >= self.episode_steps).astype(jnp.float32))
        reward = fit - ps.fitness
        ps = ps.replace(fitness=fit)
        metrics = {**state.metrics, "f1": f[0], "f2": f[1], "f3": f[2], "success": success}  # keep wrappers' keys
        return state.replace(pipeline_state=ps, obs=self._observe(ps), reward=reward, done=done, metrics=metrics)

    # --- helpers -------------------------------------------------------------

    def _noise(self, ps: TransportState) -> jnp.ndarray:
        """The uniform numbers of control step ``ps.t`` (those ``rollout.simulate`` draws)."""
        return env.noise_at(ps.seeds, ps.t, self.cfg.n_robots)

    def _observe(self, ps: TransportState) -> jnp.ndarray:
        x = env.observe(ps.env, self._noise(ps), self.params, self.cfg, self.mask)
        return x[..., 0].T.reshape(-1)  # (15, N, 1) -> robot-major (15 N,)

    def _components(self, ps: TransportState) -> jnp.ndarray:
        """(f1, f2, f3) of the trial so far (:func:`jaxtransport.fitness.components`): f3
        counts the steps until success, as the rollout's fitness does."""
        w = ps.env.world
        robots = jnp.stack([w.rx[:, 0], w.ry[:, 0]], -1)  # (N, 2)
        return fitness.components(robots, jnp.stack([w.ox[0], w.oy[0]]), ps.obj_start, ps.env.used[0],
                                  self.episode_steps)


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


__all__ = ["TransportEnv", "TransportState", "make_es_networks", "make_ppo_networks", "shared_policy_network"]
