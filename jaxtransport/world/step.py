"""The world step, batch-minor: substeps of a sequential-impulse solver.

Per substep of ``h = dt / substeps`` seconds, with the geometry fixed:

1. the steady probe force on the object (calibration, Table 1's hand);
2. warm start: last substep's accumulated impulses, applied with this
   substep's geometry;
3. ``iterations`` passes, each Gauss-Seidel over the constraint blocks and
   Jacobi within a block: wheels (:mod:`.drive`), robot-object, robot-robot,
   walls (:mod:`.contacts`), the object's ground friction (:mod:`.ground`);
4. symplectic Euler: positions and headings advance with the new velocities.

Every array has the trial batch as its last axis (:class:`.bodies.World`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxtransport.config import SimConfig, SimParams
from jaxtransport.world import contacts, drive, ground
from jaxtransport.world.bodies import World
from jaxtransport.world.fastmath import sincos
from jaxtransport.world.mass import Vel, mass


def substep(wd: World, cmd_l, cmd_r, params: SimParams, cfg: SimConfig) -> World:
    """Advance one physics substep. ``cmd_l``, ``cmd_r``: (N, *B) commanded
    wheel speeds (m/s). ``params`` leaves are scalars or (*B,) (per trial)."""
    h = params.dt / cfg.substeps
    m = mass(params, cfg.shape)
    n = cfg.n_robots
    so, co = sincos(wd.oth)
    hs, hc = sincos(wd.rth)
    v = Vel(wd.rvx, wd.rvy, wd.rw, wd.ovx, wd.ovy, wd.ow)

    # steady probe force on the object (object-frame point of application)
    fx, fy = params.ext_force[0], params.ext_force[1]
    ax, ay = co * params.ext_point[0] - so * params.ext_point[1], so * params.ext_point[0] + co * params.ext_point[1]
    v = v._replace(Vx=v.Vx + fx * h * m.inv_M, Vy=v.Vy + fy * h * m.inv_M, W=v.W + (ax * fy - ay * fx) * h * m.inv_I)

    dr = drive.prepare(hc, hs, params, m, h)
    ro = contacts.prepare_robot_object(wd.rx, wd.ry, wd.ox, wd.oy, co, so, params, m, h, cfg.shape)
    rr = contacts.prepare_robot_robot(wd.rx, wd.ry, params, m, h) if n > 1 else None
    wl = contacts.prepare_walls(wd.rx, wd.ry, wd.ox, wd.oy, co, so, params, m, h, cfg.shape) if cfg.walls else None
    if cfg.ground == "ellipse":
        caps = ground.limits(params, h, cfg.shape)
    else:
        pts = ground.prepare_points(co, so, params, m, h, cfg.friction_nx, cfg.friction_ny, cfg.shape)

    acc = wd.impulses
    v = drive.warm(v, acc, dr, m)
    v = contacts.warm_robot_object(v, acc, ro, m)
    if rr is not None:
        v = contacts.warm_robot_robot(v, acc, rr, m)
    if wl is not None:
        v = contacts.warm_walls(v, acc, wl, m)
    v = ground.warm_ellipse(v, acc, m) if cfg.ground == "ellipse" else ground.warm_points(v, acc, pts, m)

    def solve_ground(v, acc):
        if cfg.ground == "ellipse":
            return ground.solve_ellipse(v, acc, caps, m, cfg.newton_steps)
        return ground.solve_points(v, acc, pts, m, cfg.friction_passes)

    def solve_pass(carry, full: bool = True):
        """One pass; ``full=False`` is the final pass: the ground block ends
        every pass (static friction holds exactly), but it slows a sliding
        object after the contacts were solved, so a robot pushing it would
        keep closing in; the final pass solves the contacts once more, then
        the ground."""
        v, acc = carry
        if full:
            v, acc = drive.solve(v, acc, cmd_l, cmd_r, dr, m)
        v, acc = contacts.solve_robot_object(v, acc, ro, params, m)
        if rr is not None:
            v, acc = contacts.solve_robot_robot(v, acc, rr, params, m)
        if full and wl is not None:
            v, acc = contacts.solve_walls(v, acc, wl, params, m)
        return solve_ground(v, acc)

    carry = (v, acc)
    if cfg.unroll:
        for _ in range(cfg.iterations):
            carry = solve_pass(carry)
    else:
        carry = jax.lax.fori_loop(0, cfg.iterations, lambda _, c: solve_pass(c), carry)
    if cfg.final_contacts:
        carry = solve_pass(carry, full=False)
    v, acc = carry
    return wd.replace(
        rx=wd.rx + v.vx * h,
        ry=wd.ry + v.vy * h,
        rth=wd.rth + v.w * h,
        rvx=v.vx,
        rvy=v.vy,
        rw=v.w,
        ox=wd.ox + v.Vx * h,
        oy=wd.oy + v.Vy * h,
        oth=wd.oth + v.W * h,
        ovx=v.Vx,
        ovy=v.Vy,
        ow=v.W,
        impulses=acc,
    )


def control_step(wd: World, cmd_l, cmd_r, params: SimParams, cfg: SimConfig) -> World:
    """One control step (``params.dt``, 0.13 s): ``cfg.substeps`` substeps
    with fixed wheel commands (m/s, (N, *B) each)."""
    return jax.lax.fori_loop(0, cfg.substeps, lambda _, s: substep(s, cmd_l, cmd_r, params, cfg), wd)


def penetration(wd: World, params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Deepest overlap (m) between any two bodies or a body and a wall, (*B,)
    (<= 0: none)."""
    so, co = sincos(wd.oth)
    _, _, pen = contacts.robot_object_contact(wd.rx, wd.ry, wd.ox, wd.oy, co, so, params, cfg.shape)
    worst = jnp.max(pen, 0)
    n = cfg.n_robots
    if n > 1:
        _, _, dist = contacts.robot_robot_distance(wd.rx, wd.ry)
        eye = jnp.eye(n, dtype=bool).reshape((n, n) + (1,) * (wd.rx.ndim - 1))
        worst = jnp.maximum(worst, jnp.max(jnp.where(eye, -jnp.inf, 2 * params.robot_radius - dist), (0, 1)))
    if cfg.walls:
        rpen, open_ = contacts.wall_penetrations(wd.rx, wd.ry, wd.ox, wd.oy, co, so, params, cfg.shape)
        worst = jnp.maximum(worst, jnp.maximum(jnp.max(rpen, (0, 1)), jnp.max(open_, (0, 1))))
    return worst
