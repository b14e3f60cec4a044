"""Body contacts, batch-minor: robot-object, robot-robot, robot-wall and
object corner-wall.

All contacts are inelastic (restitution 0) velocity constraints with a
speculative gap (a gap closes at most within the substep) and a Baumgarte
push-out of penetration beyond the slop, plus Coulomb friction
``mu_contact`` on the accumulated normal impulse. Robots are solved in
parallel (Jacobi) within a pass; passes are Gauss-Seidel across constraint
types, which is what lets force travel through chains of robots.

Robot-robot contacts run over all ordered pairs (i, j) as (N, N, *B) arrays:
entry (i, j) is the impulse on robot j from its contact with i. The two
entries of a pair compute the same impulse with opposite normals, so every
robot sums its column and no scatter is needed; the diagonal is a gap of 1 m
that never closes.

An object of another shape (``SimConfig.shape``) has one robot-object
contact per convex part: those arrays gain a leading part axis (P, N, *B),
and its wall contacts run over its vertices (a disc: the point of the rim
nearest each wall).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from jaxtransport.world import shapes
from jaxtransport.world.geometry import box_disc_contact_xy, rotate_xy
from jaxtransport.world.fastmath import lead_sum
from jaxtransport.world.mass import Mass, Vel, clamp_acc, push_object

# The four walls as outward normals (sx, sy); a wall lies at s . x = arena_half.
WALLS = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
# Corner signs of the object footprint (x, y) in its own frame.
CORNERS = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))


def normal_target(pen, params, h):
    """Least separating normal velocity (m/s): close at most a gap within the
    substep, push out a fraction of any penetration beyond the slop."""
    return jnp.where(pen < 0, pen / h, params.baumgarte * jnp.maximum(pen - params.slop, 0.0) / h)


# --- robot-object ----------------------------------------------------------


class RobotObject(NamedTuple):
    nx: jnp.ndarray  # (N, *B) world normal, object -> robot
    ny: jnp.ndarray
    ax: jnp.ndarray  # (N, *B) m, contact point from the object centre
    ay: jnp.ndarray
    tgt: jnp.ndarray  # (N, *B) m/s
    kn: jnp.ndarray  # (N, *B) kg
    kt: jnp.ndarray


def robot_object_parts(rx, ry, ox, oy, co, so, params, shape=None):
    """World normal (object -> robot) and penetration (m) of every robot
    against the object footprint: ``(nx, ny, pen)``, each (N, *B) for the
    cuboid, (P, N, *B) for a ``shape`` of P parts (a disc: 1)."""
    dx, dy = rx - ox, ry - oy
    lx, ly = co * dx + so * dy, -so * dx + co * dy
    if shape is None:
        nlx, nly, pen = box_disc_contact_xy(lx, ly, params.obj_length / 2, params.obj_width / 2, params.robot_radius)
    else:
        nlx, nly, pen = shapes.disc_contact(shape, lx, ly, params.robot_radius, jnp)
    nx, ny = rotate_xy(nlx, nly, co, so)
    return nx, ny, pen


def robot_object_contact(rx, ry, ox, oy, co, so, params, shape=None):
    """:func:`robot_object_parts` reduced to the deepest part: ``(nx, ny,
    pen)``, each (N, *B), whatever the shape (what sensors and events read)."""
    nx, ny, pen = robot_object_parts(rx, ry, ox, oy, co, so, params, shape)
    return (nx, ny, pen) if shape is None else shapes.nearest_part(nx, ny, pen, jnp)


def prepare_robot_object(rx, ry, ox, oy, co, so, params, m: Mass, h, shape=None) -> RobotObject:
    nx, ny, pen = robot_object_parts(rx, ry, ox, oy, co, so, params, shape)
    ax, ay = rx - m.r * nx - ox, ry - m.r * ny - oy
    cn = ax * ny - ay * nx  # arm x normal
    ct = ax * nx + ay * ny  # arm x tangent, tangent = perp(normal)
    kn = 1.0 / (m.inv_m + m.inv_M + cn * cn * m.inv_I)
    kt = 1.0 / (m.inv_m + m.r * m.r * m.inv_i + m.inv_M + ct * ct * m.inv_I)
    return RobotObject(nx, ny, ax, ay, normal_target(pen, params, h), kn, kt)


def _apply_ro(v: Vel, dn, dt, c: RobotObject, m: Mass) -> Vel:
    px = dn * c.nx - dt * c.ny  # on the robot; tangent = (-ny, nx)
    py = dn * c.ny + dt * c.nx
    v = push_object(v, -px, -py, c.ax, c.ay, m)
    if px.ndim > v.vx.ndim:  # a shape of several parts: each robot sums its parts' impulses
        px, py, dt = lead_sum(px), lead_sum(py), lead_sum(dt)
    return v._replace(vx=v.vx + px * m.inv_m, vy=v.vy + py * m.inv_m, w=v.w - m.r * dt * m.inv_i)


def warm_robot_object(v: Vel, acc, c: RobotObject, m: Mass) -> Vel:
    return _apply_ro(v, acc["ro_n"], acc["ro_t"], c, m)


def solve_robot_object(v: Vel, acc, c: RobotObject, params, m: Mass):
    acc = dict(acc)
    ux = v.vx - (v.Vx - v.W * c.ay)  # robot minus object contact-point velocity
    uy = v.vy - (v.Vy + v.W * c.ax)
    vn = ux * c.nx + uy * c.ny
    acc["ro_n"], dn = clamp_acc(acc["ro_n"], (c.tgt - vn) * c.kn, 0.0, jnp.inf)
    vt = -ux * c.ny + uy * c.nx - v.w * m.r
    fmax = params.mu_contact * acc["ro_n"]
    acc["ro_t"], dt = clamp_acc(acc["ro_t"], -vt * c.kt, -fmax, fmax)
    return _apply_ro(v, dn, dt, c, m), acc


# --- robot-robot -----------------------------------------------------------


class RobotRobot(NamedTuple):
    nx: jnp.ndarray  # (N, N, *B) unit normal from robot i to robot j
    ny: jnp.ndarray
    tgt: jnp.ndarray  # (N, N, *B) m/s
    kn: jnp.ndarray  # kg
    kt: jnp.ndarray


def robot_robot_distance(rx, ry):
    """(dx, dy, dist) from robot i to robot j, each (N, N, *B)."""
    dx = rx[None] - rx[:, None]
    dy = ry[None] - ry[:, None]
    return dx, dy, jnp.sqrt(dx * dx + dy * dy + 1e-12)


def prepare_robot_robot(rx, ry, params, m: Mass, h) -> RobotRobot:
    n = rx.shape[0]
    dx, dy, dist = robot_robot_distance(rx, ry)
    eye = jnp.eye(n, dtype=bool).reshape((n, n) + (1,) * (rx.ndim - 1))
    pen = jnp.where(eye, -1.0, 2 * m.r - dist)
    return RobotRobot(
        nx=dx / dist,
        ny=dy / dist,
        tgt=normal_target(pen, params, h),
        kn=1.0 / (2 * m.inv_m),
        kt=1.0 / (2 * m.inv_m + 2 * m.r * m.r * m.inv_i),
    )


def _apply_rr(v: Vel, dn, dt, c: RobotRobot, m: Mass) -> Vel:
    px = lead_sum(dn * c.nx - dt * c.ny)  # on robot j, over its contacts i
    py = lead_sum(dn * c.ny + dt * c.nx)
    return v._replace(vx=v.vx + px * m.inv_m, vy=v.vy + py * m.inv_m, w=v.w - m.r * lead_sum(dt) * m.inv_i)


def warm_robot_robot(v: Vel, acc, c: RobotRobot, m: Mass) -> Vel:
    return _apply_rr(v, acc["rr_n"], acc["rr_t"], c, m)


def solve_robot_robot(v: Vel, acc, c: RobotRobot, params, m: Mass):
    acc = dict(acc)
    ux = v.vx[None] - v.vx[:, None]  # j minus i
    uy = v.vy[None] - v.vy[:, None]
    vn = ux * c.nx + uy * c.ny
    acc["rr_n"], dn = clamp_acc(acc["rr_n"], (c.tgt - vn) * c.kn, 0.0, jnp.inf)
    vt = -ux * c.ny + uy * c.nx - (v.w[None] + v.w[:, None]) * m.r
    fmax = params.mu_contact * acc["rr_n"]
    acc["rr_t"], dt = clamp_acc(acc["rr_t"], -vt * c.kt, -fmax, fmax)
    return _apply_rr(v, dn, dt, c, m), acc


# --- walls -----------------------------------------------------------------


class Walls(NamedTuple):
    rtgt: jnp.ndarray  # (4, N, *B) m/s, robots against walls
    cax: jnp.ndarray  # (4, *B) m, corner arms (a shape: (4 walls, K, *B))
    cay: jnp.ndarray
    otgt: jnp.ndarray  # (4 walls, 4 corners, *B) m/s
    okn: jnp.ndarray  # (4, 4, *B) kg
    okt: jnp.ndarray


def corners_xy(ox, oy, co, so, params, shape=None):
    """World corners of the object footprint: (x, y), each (4, *B) for the
    cuboid; every vertex of a polygon ``shape`` (K, *B)."""
    if shape is None:
        hx, hy = params.obj_length / 2, params.obj_width / 2
        cx = jnp.stack([sx * hx * co - sy * hy * so for sx, sy in CORNERS])
        cy = jnp.stack([sx * hx * so + sy * hy * co for sx, sy in CORNERS])
    else:
        cx = jnp.stack([x * co - y * so for x, y in shape.vertices.tolist()])
        cy = jnp.stack([x * so + y * co for x, y in shape.vertices.tolist()])
    return cx, cy, ox + cx, oy + cy


def wall_arms(ox, oy, co, so, params, shape=None):
    """The object's points that can touch each wall, as arms from its centre:
    (cax, cay), each (4, *B) for the cuboid (its corners, the same for every
    wall), (4 walls, K, *B) for a ``shape`` (a disc: K = 1, the rim point
    farthest out towards that wall)."""
    if shape is None:
        cax, cay, _, _ = corners_xy(ox, oy, co, so, params)
        return cax, cay
    if shape.is_disc:
        one = jnp.ones_like(co)
        return (jnp.stack([(shape.radius * sx * one)[None] for sx, _ in WALLS]),
                jnp.stack([(shape.radius * sy * one)[None] for _, sy in WALLS]))
    cax, cay, _, _ = corners_xy(ox, oy, co, so, params, shape)
    return jnp.stack([cax] * 4), jnp.stack([cay] * 4)


def _per_wall(arm, k: int, batch_ndim: int):
    """Wall ``k``'s arms: the cuboid's (4, *B) serve every wall."""
    return arm[k] if arm.ndim == batch_ndim + 2 else arm


def wall_penetrations(rx, ry, ox, oy, co, so, params, shape=None):
    """Robots (4, N, *B) and object corners (4, K, *B) against the walls (m)."""
    cax, cay = wall_arms(ox, oy, co, so, params, shape)
    b = jnp.ndim(co)
    a = params.arena_half
    rpen = jnp.stack([sx * rx + sy * ry + params.robot_radius - a for sx, sy in WALLS])
    open_ = jnp.stack([sx * (ox + _per_wall(cax, k, b)) + sy * (oy + _per_wall(cay, k, b)) - a
                       for k, (sx, sy) in enumerate(WALLS)])
    return rpen, open_


def prepare_walls(rx, ry, ox, oy, co, so, params, m: Mass, h, shape=None) -> Walls:
    cax, cay = wall_arms(ox, oy, co, so, params, shape)
    rpen, open_ = wall_penetrations(rx, ry, ox, oy, co, so, params, shape)
    b = jnp.ndim(co)
    # wall normal into the arena n = -s, tangent perp(n)
    cn = jnp.stack([_per_wall(cay, k, b) * sx - _per_wall(cax, k, b) * sy
                    for k, (sx, sy) in enumerate(WALLS)])  # arm x n, n = -s
    ct = jnp.stack([-(_per_wall(cax, k, b) * sx + _per_wall(cay, k, b) * sy)
                    for k, (sx, sy) in enumerate(WALLS)])  # arm x perp(n)
    return Walls(
        rtgt=normal_target(rpen, params, h),
        cax=cax,
        cay=cay,
        otgt=normal_target(open_, params, h),
        okn=1.0 / (m.inv_M + cn * cn * m.inv_I),
        okt=1.0 / (m.inv_M + ct * ct * m.inv_I),
    )


def _apply_rw(v: Vel, dn, dt, m: Mass) -> Vel:
    px, py, tq = 0.0, 0.0, 0.0
    for k, (sx, sy) in enumerate(WALLS):
        nx, ny = -sx, -sy
        px = px + dn[k] * nx - dt[k] * ny
        py = py + dn[k] * ny + dt[k] * nx
        tq = tq + dt[k]
    return v._replace(vx=v.vx + px * m.inv_m, vy=v.vy + py * m.inv_m, w=v.w - m.r * tq * m.inv_i)


def _apply_ow(v: Vel, dn, dt, c: Walls, m: Mass) -> Vel:
    b = v.Vx.ndim
    for k, (sx, sy) in enumerate(WALLS):
        nx, ny = -sx, -sy
        v = push_object(v, dn[k] * nx - dt[k] * ny, dn[k] * ny + dt[k] * nx, _per_wall(c.cax, k, b),
                        _per_wall(c.cay, k, b), m)
    return v


def warm_walls(v: Vel, acc, c: Walls, m: Mass) -> Vel:
    v = _apply_rw(v, acc["rw_n"], acc["rw_t"], m)
    return _apply_ow(v, acc["ow_n"], acc["ow_t"], c, m)


def solve_walls(v: Vel, acc, c: Walls, params, m: Mass):
    acc = dict(acc)
    # robots against walls
    vn = jnp.stack([-sx * v.vx - sy * v.vy for sx, sy in WALLS])  # v . n
    acc["rw_n"], dn = clamp_acc(acc["rw_n"], (c.rtgt - vn) / m.inv_m, 0.0, jnp.inf)
    vt = jnp.stack([sy * v.vx - sx * v.vy for sx, sy in WALLS]) - v.w * m.r  # v . perp(n) - w r
    fmax = params.mu_contact * acc["rw_n"]
    acc["rw_t"], dt = clamp_acc(acc["rw_t"], -vt / (m.inv_m + m.r * m.r * m.inv_i), -fmax, fmax)
    v = _apply_rw(v, dn, dt, m)
    # object corners against walls
    cvx = v.Vx - v.W * c.cay  # (4, *B), or (4 walls, K, *B) for a shape
    cvy = v.Vy + v.W * c.cax
    b = v.Vx.ndim
    vn = jnp.stack([-sx * _per_wall(cvx, k, b) - sy * _per_wall(cvy, k, b) for k, (sx, sy) in enumerate(WALLS)])
    acc["ow_n"], dn = clamp_acc(acc["ow_n"], (c.otgt - vn) * c.okn, 0.0, jnp.inf)
    vt = jnp.stack([sy * _per_wall(cvx, k, b) - sx * _per_wall(cvy, k, b) for k, (sx, sy) in enumerate(WALLS)])
    fmax = params.mu_contact * acc["ow_n"]
    acc["ow_t"], dt = clamp_acc(acc["ow_t"], -vt * c.okt, -fmax, fmax)
    return _apply_ow(v, dn, dt, c, m), acc
