"""Wheel drive: the robots' traction, batch-minor.

Each wheel is a 1D velocity constraint along the heading, at the wheel
(``wheel_base / 2`` either side of the centre), driving the longitudinal
speed there towards the commanded wheel speed. Its accumulated impulse per
substep is capped at ``F_r / 2 * h``: a blocked robot's wheels slip and it
pushes with at most F_r (MODEL.md section 1, "Robot push force"). A lateral
constraint at the centre, capped at ``lateral_force * h``, stops side-slip.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from jaxtransport.world.mass import Mass, Vel, clamp_acc


class Drive(NamedTuple):
    fx: jnp.ndarray  # (N, *B) heading
    fy: jnp.ndarray
    cap_wheel: jnp.ndarray  # N s per wheel and substep
    cap_lat: jnp.ndarray  # N s
    k_wheel: jnp.ndarray  # kg, effective mass of one wheel constraint
    hb: jnp.ndarray  # m, half wheel base


def prepare(hc: jnp.ndarray, hs: jnp.ndarray, params, m: Mass, h) -> Drive:
    """``hc``, ``hs``: (N, *B) cosine and sine of the headings."""
    hb = params.wheel_base / 2
    return Drive(
        fx=hc,
        fy=hs,
        cap_wheel=params.push_force * h / 2,
        cap_lat=params.lateral_force * h,
        k_wheel=1.0 / (m.inv_m + hb * hb * m.inv_i),
        hb=hb,
    )


def _wheel(v: Vel, d, side: float, c: Drive, m: Mass) -> Vel:
    return v._replace(
        vx=v.vx + d * m.inv_m * c.fx, vy=v.vy + d * m.inv_m * c.fy, w=v.w + side * c.hb * d * m.inv_i
    )


def _lateral(v: Vel, d, c: Drive, m: Mass) -> Vel:
    return v._replace(vx=v.vx - d * m.inv_m * c.fy, vy=v.vy + d * m.inv_m * c.fx)


def warm(v: Vel, acc: dict, c: Drive, m: Mass) -> Vel:
    v = _wheel(v, acc["wl"], -1.0, c, m)
    v = _wheel(v, acc["wr"], 1.0, c, m)
    return _lateral(v, acc["lat"], c, m)


def solve(v: Vel, acc: dict, cmd_l, cmd_r, c: Drive, m: Mass):
    """One pass over the wheel and lateral constraints (Jacobi over robots).
    ``cmd_l``, ``cmd_r``: (N, *B) commanded wheel speeds (m/s)."""
    acc = dict(acc)
    for key, side, cmd in (("wl", -1.0, cmd_l), ("wr", 1.0, cmd_r)):
        v_long = v.vx * c.fx + v.vy * c.fy + side * v.w * c.hb
        acc[key], d = clamp_acc(acc[key], (cmd - v_long) * c.k_wheel, -c.cap_wheel, c.cap_wheel)
        v = _wheel(v, d, side, c, m)
    v_lat = -v.vx * c.fy + v.vy * c.fx
    acc["lat"], d = clamp_acc(acc["lat"], -v_lat / m.inv_m, -c.cap_lat, c.cap_lat)
    return _lateral(v, d, c, m), acc
