"""One pure environment step: the control step every trial runs.

The gymnax-style core of the simulator, over a batch-minor
:class:`EnvState` (trials as the last axis of every array):

* :func:`reset` ``(world) -> EnvState``: a scene at step 0;
* :func:`observe` ``(state, u, params, cfg, mask) -> inputs (15, N, *B)``;
* :func:`step` ``(state, cmd, u, params, cfg) -> EnvState``: motor noise,
  the non-static test's hand (``SimConfig.counter_push``), ``substeps``
  physics substeps, the optic flow, the success test, and the freeze of a
  trial whose object has moved ``success_distance`` (its state and step count
  stop changing from then on).

``u`` is the step's uniform numbers (:func:`noise_at`). Both the rollout
(``jaxtransport.rollout.simulate``, a ``lax`` loop over this step) and the
brax environment (``jaxtransport.envs.TransportEnv``) run this function, so
the two give the same trial, bit for bit.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import noise
from jaxtransport.config import PUSH_CONE_DEG, SimConfig, SimParams
from jaxtransport.sensors import N_NOISE
from jaxtransport.sensors import observe as _observe
from jaxtransport.struct import pytree_dataclass
from jaxtransport.world.bodies import World
from jaxtransport.world.contacts import robot_object_contact, robot_robot_distance
from jaxtransport.world.fastmath import fold, lead_sum, sincos
from jaxtransport.world.step import control_step

CONTACT_DISTANCE = 0.005  # m (C): a robot "touches" a body within 5 mm of it


@pytree_dataclass
class EnvState:
    """The state of a batch of trials between two control steps."""

    world: World
    fx: jnp.ndarray  # (N, *B) m, last step's displacement in the robot frame, forward (optic flow)
    fy: jnp.ndarray  # (N, *B) m, ... to the left
    sx: jnp.ndarray  # (*B,) m, where the object started
    sy: jnp.ndarray
    used: jnp.ndarray  # (*B,) int32, control steps run until done
    done: jnp.ndarray  # (*B,) bool, the object has moved success_distance


def reset(world: World) -> EnvState:
    """The state at step 0 of the scenes ``world`` (no optic flow yet)."""
    bshape = world.ox.shape
    zeros = jnp.zeros(world.rx.shape, jnp.float32)
    return EnvState(world=world, fx=zeros, fy=zeros, sx=world.ox, sy=world.oy,
                    used=jnp.zeros(bshape, jnp.int32), done=jnp.zeros(bshape, bool))


def noise_at(seeds, t, n_robots: int, n_random: int = 0) -> jnp.ndarray:
    """The uniform numbers of control step ``t`` (``N_NOISE`` sensor, 2 motor,
    then ``n_random`` for the policy), shape (k, N, *B)."""
    return noise.uniform(seeds, t, (N_NOISE + 2 + n_random, n_robots))


def observe(state: EnvState, u, params: SimParams, cfg: SimConfig, mask=None) -> jnp.ndarray:
    """The 15 inputs of every robot (15, N, *B) from the sensor part of ``u``."""
    return _observe(state.world, state.fx, state.fy, u[:N_NOISE], params, cfg, mask)


def step(state: EnvState, cmd, u, params: SimParams, cfg: SimConfig) -> EnvState:
    """One control step: wheel commands ``cmd`` (2, N, *B) in [-1, 1] (clipped
    here), motor noise from ``u``, the hand of the non-static test, the
    physics, the optic flow and the success test; a trial already done stays
    as it was."""
    cmd = jnp.clip(cmd, -1.0, 1.0)
    w = state.world
    speed = cmd * (1.0 + params.motor_noise * u[N_NOISE:N_NOISE + 2]) * params.v_max
    nw = control_step(w, speed[0], speed[1], counter_push(w, speed, params, cfg), cfg)
    s, c = sincos(w.rth)
    dx, dy = nw.rx - w.rx, nw.ry - w.ry
    nfx, nfy = c * dx + s * dy, -s * dx + c * dy
    ex, ey = nw.ox - state.sx, nw.oy - state.sy
    new_done = ex * ex + ey * ey >= params.success_distance**2
    new = EnvState(world=nw, fx=nfx, fy=nfy, sx=state.sx, sy=state.sy, used=state.used + 1, done=new_done)
    return freeze(state.done, new, state)


def freeze(done, new, old):
    """Keep ``old`` where a trial was already done (``done`` (*B,), leaves (..., *B))."""
    return jax.tree_util.tree_map(lambda a, o: jnp.where(done, o, a), new, old)


def contacts(w: World, params: SimParams, cfg: SimConfig):
    """(touch_object (N, *B), touch_robot (N, N, *B)) within CONTACT_DISTANCE."""
    so, co = sincos(w.oth)
    _, _, pen = robot_object_contact(w.rx, w.ry, w.ox, w.oy, co, so, params, cfg.shape)
    touch_obj = pen > -CONTACT_DISTANCE
    n = cfg.n_robots
    _, _, dist = robot_robot_distance(w.rx, w.ry)
    eye = jnp.eye(n, dtype=bool).reshape((n, n) + (1,) * (w.rx.ndim - 1))
    touch_rr = (dist - 2 * params.robot_radius < CONTACT_DISTANCE) & ~eye
    return touch_obj, touch_rr


def counter_push(w: World, speed, params: SimParams, cfg: SimConfig) -> SimParams:
    """The non-static test (Table 1): while robots push the object, a hand
    pushes the object against their mean heading with ``counter_force`` N, as
    long as the object moves slower than ``counter_speed`` m/s that way.

    A robot pushes when it touches the object, heads within ``PUSH_CONE_DEG``
    of the contact normal (into the object) and its wheel speeds ``speed``
    (2, N, *B) sum to a forward drive (``cfg.counter_rule == "pushing"``), or
    whenever it touches the object (``"touching"``, before 0.8.13)."""
    if not cfg.counter_push:
        return params
    hs, hc = sincos(w.rth)
    if cfg.counter_rule == "pushing":
        so, co = sincos(w.oth)
        nx, ny, pen = robot_object_contact(w.rx, w.ry, w.ox, w.oy, co, so, params, cfg.shape)
        into = -(hc * nx + hs * ny)  # cos of heading vs the normal into the object
        touch = (pen > -CONTACT_DISTANCE) & (into >= np.cos(np.radians(PUSH_CONE_DEG))) & (speed[0] + speed[1] > 0)
    else:  # "touching": the graph of 0.8.12, so that its results regenerate to the bit
        touch, _ = contacts(w, params, cfg)
    dx = -lead_sum(jnp.where(touch, hc, 0.0))
    dy = -lead_sum(jnp.where(touch, hs, 0.0))
    norm = jnp.sqrt(dx * dx + dy * dy + 1e-12)
    dx, dy = dx / norm, dy / norm
    active = fold(touch, jnp.logical_or) & (norm > 1e-3) & (w.ovx * dx + w.ovy * dy < params.counter_speed)
    f = jnp.where(active, params.counter_force, 0.0)
    ext = params.ext_force.reshape(params.ext_force.shape + (1,) * (dx.ndim + 1 - params.ext_force.ndim))
    return params.replace(ext_force=ext + jnp.stack([f * dx, f * dy]))
