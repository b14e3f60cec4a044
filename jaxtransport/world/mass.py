"""Mass properties and the velocity state the solver passes update (batch-minor)."""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from jaxtransport.world.fastmath import lead_sum


class Mass(NamedTuple):
    """Inverse masses (1/kg) and inertias (1/(kg m^2)); scalars or (*B,)."""

    r: jnp.ndarray  # m, robot radius
    inv_m: jnp.ndarray  # robot
    inv_i: jnp.ndarray  # robot, a uniform disc: I = m r^2 / 2
    inv_M: jnp.ndarray  # object
    inv_I: jnp.ndarray  # object: a uniform cuboid footprint I = M (L^2 + W^2) / 12, or a Shape's


def mass(params, shape=None) -> Mass:
    """The inverse masses of ``params``; the object's inertia is the cuboid's,
    or for a ``shape`` (``SimConfig.shape``) M times its footprint's I / M."""
    r = params.robot_radius
    m = params.robot_mass
    M = params.obj_mass
    if shape is None:
        inv_I = 12.0 / (M * (params.obj_length**2 + params.obj_width**2))
    else:
        inv_I = 1.0 / (M * shape.gyration2)
    return Mass(r=r, inv_m=1.0 / m, inv_i=1.0 / (0.5 * m * r * r), inv_M=1.0 / M, inv_I=inv_I)


class Vel(NamedTuple):
    """Velocities during a substep: robots (N, *B), object (*B,)."""

    vx: jnp.ndarray  # m/s
    vy: jnp.ndarray
    w: jnp.ndarray  # rad/s
    Vx: jnp.ndarray
    Vy: jnp.ndarray
    W: jnp.ndarray


def clamp_acc(old, delta, lo, hi):
    """Projected accumulated impulse: ``(new, new - old)`` with new = clip(old + delta)."""
    new = jnp.clip(old + delta, lo, hi)
    return new, new - old


def push_object(v: Vel, px, py, ax, ay, m: Mass) -> Vel:
    """Apply impulses (px, py) (N s) at arms (ax, ay) (m, from the object
    centre) to the object, summed over any leading axes beyond the batch."""
    extra = px.ndim - v.Vx.ndim
    sx, sy = lead_sum(px, extra), lead_sum(py, extra)
    tq = lead_sum(ax * py - ay * px, extra)
    return v._replace(Vx=v.Vx + sx * m.inv_M, Vy=v.Vy + sy * m.inv_M, W=v.W + tq * m.inv_I)
