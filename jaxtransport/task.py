"""The transport task as one trial stepped by an agent: the brax-free core of
the RL interfaces (:class:`jaxtransport.envs.TransportEnv` for brax, the
Gymnasium vector environment of :mod:`jaxtransport.vector_env`).

* observation: the 15 inputs of every robot, robot-major, flat (15 N,);
* action: left/right wheel commands of every robot in [-1, 1], robot-major
  (l0, r0, l1, r1, ...), flat (2 N,); values outside are clipped;
* reward: the per-step increment of the paper's trial fitness
  ``F(t) = f1(t) + f2(t) - t / T`` (MODEL.md section 4: f1 the robots'
  closeness to the object, f2 its displacement, T = ``episode_steps``), so an
  episode's return is ``F_e - f1(0)``;
* done: the object moved ``success_distance`` (the trial ends and is frozen,
  as in evolution) or ``episode_steps`` control steps have run.

The step is :func:`jaxtransport.env.step`, the one ``rollout.simulate``
scans, with the same counter-based noise, so a CTRNN stepped through the
task gives the trial the rest of the project gives.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxtransport import env, fitness, noise, scenarios
from jaxtransport.config import MASS_PER_ROBOT, ConfigError, SimConfig, default_params, validate_params
from jaxtransport.env import EnvState
from jaxtransport.sensors import N_INPUTS, sensor_mask
from jaxtransport.struct import pytree_dataclass
from jaxtransport.world.bodies import Bodies, World, to_world

STARTS = ("evolution", "long", "short")


@pytree_dataclass
class TransportState:
    """The environment's ``pipeline_state``: one trial, batch-minor with a
    trailing batch of one (robots (N, 1), object (1,))."""

    env: EnvState  # the shared step's state (world, optic flow, start, steps used, done)
    seeds: jnp.ndarray  # (2, 1) uint32 noise stream of the trial
    u: jnp.ndarray  # (k, N, 1) the uniform numbers of control step t (drawn once, read by observe and step)
    obj_start: jnp.ndarray  # (2,)
    t: jnp.ndarray  # () int32 control steps run (the noise counter)
    fitness: jnp.ndarray  # () F(t)

    @property
    def world(self) -> World:
        return self.env.world


class TransportTask:
    """N e-pucks and a cuboid, one trial at a time (see the module docstring).

    ``obj_mass`` defaults to N x 150 g (MODEL.md); ``start`` is the evolution
    placement (robots on a 0.5 m circle) or the Fig. 2a rows at the long or
    short sides; ``walls`` puts the 2.2 m arena around the scene;
    ``disable_sensors`` zeroes those inputs (``optic_flow``, ``camera``,
    ``ir``); ``params``: a whole SimParams instead (a changed world, the
    non-static test's hand force with ``counter_push``)."""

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
        self.params = params if params is not None else default_params(obj_length=obj_length, obj_mass=mass,
                                                                       success_distance=success_distance)
        validate_params(self.params)
        self.mask = sensor_mask(tuple(disable_sensors)) if disable_sensors else None
        self.episode_steps = int(episode_steps)
        self.start = start

    @property
    def observation_size(self) -> int:
        return self.cfg.n_robots * N_INPUTS

    @property
    def action_size(self) -> int:
        return 2 * self.cfg.n_robots

    @property
    def dt(self) -> float:
        """The control step (s)."""
        return float(self.params.dt)

    def start_trial(self, rng: jax.Array):
        """``(state, obs, metrics)`` at step 0 of a trial whose scene and
        noise come from ``rng`` (a typed key or an old-style ``PRNGKey``)."""
        if not jnp.issubdtype(rng.dtype, jax.dtypes.prng_key):
            rng = jax.random.wrap_key_data(rng)
        k_pose, k_noise = jax.random.split(rng)
        if self.start == "evolution":
            bodies = scenarios.evolution_start(k_pose, self.params, self.cfg)
        else:
            bodies = scenarios.side_start(k_pose, self.params, self.cfg, self.start)
        return self.start_trial_at(bodies, k_noise)

    def start_trial_at(self, bodies: Bodies, noise_key: jax.Array):
        """``(state, obs, metrics)`` at step 0 of the scene ``bodies`` (one
        trial, no batch axis), its noise drawn from ``noise_key``: the trial
        ``run_trial(noise_key, bodies, ...)`` runs."""
        world = to_world(jax.tree_util.tree_map(lambda x: x[None], bodies), self.cfg)
        seeds = noise.trial_seeds(noise_key[None])
        t = jnp.zeros((), jnp.int32)
        ps = TransportState(env=env.reset(world), seeds=seeds, u=self._noise(seeds, t), obj_start=bodies.obj_pos,
                            t=t, fitness=jnp.zeros(()))
        f = self._components(ps)
        ps = ps.replace(fitness=f[0] + f[1] - f[2])
        zero = jnp.zeros(())
        return ps, self._observe(ps), {"f1": f[0], "f2": f[1], "f3": f[2], "success": zero}

    def step_trial(self, ps: TransportState, action: jax.Array):
        """``(state, obs, reward, done, metrics)`` one control step on; ``done``
        is 1.0 at success or at the step limit (``metrics["success"]``: at success)."""
        n = self.cfg.n_robots
        cmd = action.reshape(n, 2).T[..., None]  # (2, N, 1), clipped by the step
        t = ps.t + 1
        ps = ps.replace(env=env.step(ps.env, cmd, ps.u, self.params, self.cfg), t=t, u=self._noise(ps.seeds, t))
        f = self._components(ps)
        fit = f[0] + f[1] - f[2]
        success = ps.env.done[0].astype(jnp.float32)
        done = jnp.maximum(success, (ps.t >= self.episode_steps).astype(jnp.float32))
        reward = fit - ps.fitness
        ps = ps.replace(fitness=fit)
        return ps, self._observe(ps), reward, done, {"f1": f[0], "f2": f[1], "f3": f[2], "success": success}

    def _noise(self, seeds: jnp.ndarray, t: jnp.ndarray) -> jnp.ndarray:
        """The uniform numbers of control step ``t`` (those ``rollout.simulate`` draws)."""
        return env.noise_at(seeds, t, self.cfg.n_robots)

    def _observe(self, ps: TransportState) -> jnp.ndarray:
        x = env.observe(ps.env, ps.u, self.params, self.cfg, self.mask)
        return x[..., 0].T.reshape(-1)  # (15, N, 1) -> robot-major (15 N,)

    def _components(self, ps: TransportState) -> jnp.ndarray:
        """(f1, f2, f3) of the trial so far (:func:`jaxtransport.fitness.components`): f3
        counts the steps until success, as the rollout's fitness does."""
        w = ps.env.world
        robots = jnp.stack([w.rx[:, 0], w.ry[:, 0]], -1)  # (N, 2)
        return fitness.components(robots, jnp.stack([w.ox[0], w.oy[0]]), ps.obj_start, ps.env.used[0],
                                  self.episode_steps)
