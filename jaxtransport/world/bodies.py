"""Bodies in two layouts: per trial (the API) and batch-minor (the hot path).

* :class:`Bodies` is one trial's kinematic state with the shapes a reader
  expects (``robot_pos`` (N, 2) ...). Scenarios build it, traces and final
  states are returned in it, analysis code reads it; batches of it carry a
  leading trial axis.
* :class:`World` is the state the world step runs on: every quantity a
  separate array whose **last axis is the trial batch** ``B`` (robots
  ``(N, *B)``, the object ``(*B,)``), plus the accumulated solver impulses of
  the last substep (warm start). On XLA:CPU a minor axis of length 2 or N
  leaves loops unvectorised; with the batch minor every fused loop runs over
  thousands of trials (``../shared/probes/solver_layout`` measured 7-10x per
  solver pass). ``B`` may be any trailing shape; extra leading batch axes
  (runs vmapped above the step) are harmless.

:func:`to_world` / :func:`from_world` convert a batch of ``Bodies`` (leading
axis T) to a ``World`` (trailing axis T) and back: once per rollout, never
per step.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxtransport.config import SimConfig
from jaxtransport.struct import pytree_dataclass


@pytree_dataclass
class Bodies:
    """Kinematic state of one trial's bodies (SI units, world frame)."""

    robot_pos: jnp.ndarray  # (N, 2) m
    robot_theta: jnp.ndarray  # (N,) rad, heading
    robot_vel: jnp.ndarray  # (N, 2) m/s
    robot_omega: jnp.ndarray  # (N,) rad/s
    obj_pos: jnp.ndarray  # (2,) m, centre of the footprint
    obj_theta: jnp.ndarray  # () rad, long axis direction
    obj_vel: jnp.ndarray  # (2,) m/s
    obj_omega: jnp.ndarray  # () rad/s


def make_bodies(robot_pos, robot_theta, obj_pos, obj_theta, cfg: SimConfig) -> Bodies:
    """Bodies at rest at the given poses (one trial)."""
    n = cfg.n_robots
    f32 = jnp.float32
    return Bodies(
        robot_pos=jnp.asarray(robot_pos, f32).reshape(n, 2),
        robot_theta=jnp.asarray(robot_theta, f32).reshape(n),
        robot_vel=jnp.zeros((n, 2), f32),
        robot_omega=jnp.zeros((n,), f32),
        obj_pos=jnp.asarray(obj_pos, f32).reshape(2),
        obj_theta=jnp.asarray(obj_theta, f32).reshape(()),
        obj_vel=jnp.zeros((2,), f32),
        obj_omega=jnp.zeros((), f32),
    )


@pytree_dataclass
class World:
    """Batch-minor state of a batch of trials (see the module docstring).

    Robot fields are (N, *B), object fields (*B,); the warm-start impulses
    (N s) are those of :func:`impulse_shapes`."""

    rx: jnp.ndarray  # (N, *B) m
    ry: jnp.ndarray  # (N, *B) m
    rth: jnp.ndarray  # (N, *B) rad
    rvx: jnp.ndarray  # (N, *B) m/s
    rvy: jnp.ndarray  # (N, *B) m/s
    rw: jnp.ndarray  # (N, *B) rad/s
    ox: jnp.ndarray  # (*B,) m
    oy: jnp.ndarray  # (*B,) m
    oth: jnp.ndarray  # (*B,) rad
    ovx: jnp.ndarray  # (*B,) m/s
    ovy: jnp.ndarray  # (*B,) m/s
    ow: jnp.ndarray  # (*B,) rad/s
    impulses: dict  # name -> (K, *B) accumulated impulses of the last substep


def impulse_shapes(cfg: SimConfig) -> dict:
    """Leading shapes of the warm-start impulses (N s); each has the batch
    shape appended. Wheels (left, right), lateral grip, robot-object
    (normal, tangent), robot-robot over all ordered pairs (N, N), robot-wall
    (4 walls, N), object corner-wall (4 walls, 4 corners), ground friction
    (ellipse: Fx, Fy, torque in the world frame; points: x and y of every
    footprint point in the object frame)."""
    n = cfg.n_robots
    sh = cfg.shape
    ro = (n,) if sh is None else (max(1, len(sh.parts)), n)  # a shape: one contact per part
    shapes = dict(wl=(n,), wr=(n,), lat=(n,), ro_n=ro, ro_t=ro)
    if n > 1:
        shapes.update(rr_n=(n, n), rr_t=(n, n))
    if cfg.walls:
        corners = 4 if sh is None else (1 if sh.is_disc else len(sh.vertices))
        shapes.update(rw_n=(4, n), rw_t=(4, n), ow_n=(4, corners), ow_t=(4, corners))
    if cfg.ground == "ellipse":
        shapes.update(g=(3,))
    else:
        k = cfg.friction_nx * cfg.friction_ny if sh is None else len(sh.points[0])
        shapes.update(gx=(k,), gy=(k,))
    return shapes


def to_world(b: Bodies, cfg: SimConfig) -> World:
    """A batch of :class:`Bodies` (leading trial axis T) as a :class:`World`
    (trailing axis T), at rest in the solver (no warm start)."""
    t = b.obj_theta.shape[0]
    mv = lambda x: jnp.moveaxis(x, 0, -1)  # noqa: E731
    return World(
        rx=mv(b.robot_pos[..., 0]),
        ry=mv(b.robot_pos[..., 1]),
        rth=mv(b.robot_theta),
        rvx=mv(b.robot_vel[..., 0]),
        rvy=mv(b.robot_vel[..., 1]),
        rw=mv(b.robot_omega),
        ox=b.obj_pos[:, 0],
        oy=b.obj_pos[:, 1],
        oth=b.obj_theta,
        ovx=b.obj_vel[:, 0],
        ovy=b.obj_vel[:, 1],
        ow=b.obj_omega,
        impulses={k: jnp.zeros(s + (t,), jnp.float32) for k, s in impulse_shapes(cfg).items()},
    )


def from_world(w: World) -> Bodies:
    """The :class:`Bodies` of a World whose batch is one trailing axis T
    (leading axis T); the solver impulses are dropped."""
    mv = lambda x: jnp.moveaxis(x, -1, 0)  # noqa: E731
    return Bodies(
        robot_pos=jnp.moveaxis(jnp.stack([w.rx, w.ry], -1), -2, 0),
        robot_theta=mv(w.rth),
        robot_vel=jnp.moveaxis(jnp.stack([w.rvx, w.rvy], -1), -2, 0),
        robot_omega=mv(w.rw),
        obj_pos=jnp.stack([w.ox, w.oy], -1),
        obj_theta=w.oth,
        obj_vel=jnp.stack([w.ovx, w.ovy], -1),
        obj_omega=w.ow,
    )
