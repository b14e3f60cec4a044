"""Test oracle: the per-trial world step as it was before the batch-minor
rewrite (jaxtransport 0.3), kept verbatim apart from this paragraph so the
tests can check the new step against it where the model did not change
(wheel drive, contacts, walls). Its ground friction is the 16-point
projected Gauss-Seidel that ``SimConfig(ground="points")`` keeps.

One control step of the transport world: N disc robots and one cuboid.

The solver is a sequential-impulse (velocity-level) scheme, run for
``SimConfig.iterations`` passes per substep:

1. wheel drive: each wheel is a 1D velocity constraint along the heading whose
   accumulated impulse is capped at ``F_r/2 * h``: a blocked robot's wheels slip
   and it pushes with at most F_r (MODEL.md section 1). A lateral constraint at
   the robot centre, capped at ``lateral_force * h``, stops side-slip.
2. contacts robot-object, robot-robot, robot-wall and object corner-wall:
   inelastic (restitution 0), non-penetration with speculative gaps and a
   Baumgarte push-out, Coulomb friction ``mu_contact``. Robots are solved in
   parallel (Jacobi) within a pass; passes are Gauss-Seidel across constraint
   types, which is what lets force travel through chains of robots.
3. object ground friction: Coulomb friction distributed over a
   ``friction_nx x friction_ny`` grid of points on the footprint (uniform
   pressure), solved by projected Gauss-Seidel over the points with a 2D
   disc clamp per point and warm-started from the last substep. This is what
   couples rotation and translation (the pivot threshold 0.414 mu m g at the
   end of a bar) and what makes static friction hold exactly (no creep).

Everything is written for one trial; vmap over trials outside.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxtransport.config import SimConfig, SimParams
from jaxtransport.struct import pytree_dataclass
from jaxtransport.world.geometry import box_corners, box_disc_contact, cross, perp, to_local, to_world

# The four walls as outward normals s; a wall lies at s . x = arena_half.
_WALLS = jnp.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], jnp.float32)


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
    ground_impulse: jnp.ndarray  # (P, 2) N s, last substep's ground-friction impulses (object frame)
    impulses: dict  # last substep's accumulated constraint impulses (warm start), see impulse_shapes


def make_bodies(robot_pos, robot_theta, obj_pos, obj_theta, cfg: SimConfig) -> Bodies:
    """Bodies at rest at the given poses."""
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
        ground_impulse=jnp.zeros((cfg.friction_nx * cfg.friction_ny, 2), f32),
        impulses={k: jnp.zeros(shape, f32) for k, shape in impulse_shapes(cfg).items()},
    )


def impulse_shapes(cfg: SimConfig) -> dict:
    """Shapes of the accumulated impulses (N s) kept for warm starting:
    wheels, lateral grip, robot-object, robot-robot (i < j), robot-wall and
    object corner-wall, normal (_n) and tangential (_t) parts."""
    n = cfg.n_robots
    shapes = dict(wl=(n,), wr=(n,), lat=(n,), ro_n=(n,), ro_t=(n,), rr_n=(n, n), rr_t=(n, n))
    if cfg.walls:
        shapes.update(rw_n=(n, 4), rw_t=(n, 4), ow_n=(4, 4), ow_t=(4, 4))
    return shapes


def friction_grid(params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Cell centres (P, 2) of the ground-friction grid over the footprint (object frame)."""
    ix = (jnp.arange(cfg.friction_nx, dtype=jnp.float32) + 0.5) / cfg.friction_nx - 0.5
    iy = (jnp.arange(cfg.friction_ny, dtype=jnp.float32) + 0.5) / cfg.friction_ny - 0.5
    gx, gy = jnp.meshgrid(ix * params.obj_length, iy * params.obj_width, indexing="ij")
    return jnp.stack([gx.reshape(-1), gy.reshape(-1)], -1)


def _normal_target(pen: jnp.ndarray, params: SimParams, h: jnp.ndarray) -> jnp.ndarray:
    """Least separating normal velocity: close at most a gap within the substep,
    push out a fraction of any penetration beyond the slop."""
    return jnp.where(pen < 0, pen / h, params.baumgarte * jnp.maximum(pen - params.slop, 0.0) / h)


def substep(b: Bodies, wheel_speed: jnp.ndarray, params: SimParams, cfg: SimConfig) -> Bodies:
    """Advance one physics substep of ``dt / substeps`` seconds.

    ``wheel_speed``: (N, 2) commanded left/right wheel speeds in m/s.
    """
    n = cfg.n_robots
    h = params.dt / cfg.substeps
    r = params.robot_radius
    m_r = params.robot_mass
    inv_m = 1.0 / m_r
    inv_i = 1.0 / (0.5 * m_r * r * r)
    M = params.obj_mass
    inv_M = 1.0 / M
    inv_I = 12.0 / (M * (params.obj_length**2 + params.obj_width**2))
    half = jnp.stack([params.obj_length, params.obj_width]) / 2
    hb = params.wheel_base / 2

    v, w = b.robot_vel, b.robot_omega
    V, W = b.obj_vel, b.obj_omega

    # steady probe force on the object (used by calibration and test protocols)
    ext_arm = to_world(params.ext_point, b.obj_theta)
    V = V + params.ext_force * (h * inv_M)
    W = W + cross(ext_arm, params.ext_force) * (h * inv_I)

    # --- geometry, fixed for the substep -------------------------------------
    fwd = jnp.stack([jnp.cos(b.robot_theta), jnp.sin(b.robot_theta)], -1)  # (N, 2)
    left = perp(fwd)

    local = to_local(b.robot_pos, b.obj_pos, b.obj_theta)
    n_loc, pen_ro, _ = box_disc_contact(local, half, r)
    n_ro = to_world(n_loc, b.obj_theta)  # (N, 2) object -> robot
    t_ro = perp(n_ro)
    arm_ro = b.robot_pos - r * n_ro - b.obj_pos  # (N, 2) contact point rel. object centre
    tgt_ro = _normal_target(pen_ro, params, h)
    kn_ro = 1.0 / (inv_m + inv_M + cross(arm_ro, n_ro) ** 2 * inv_I)
    kt_ro = 1.0 / (inv_m + r * r * inv_i + inv_M + cross(arm_ro, t_ro) ** 2 * inv_I)

    d_rr = b.robot_pos[None, :, :] - b.robot_pos[:, None, :]  # (N, N, 2) i -> j
    dist_rr = jnp.sqrt(jnp.sum(d_rr * d_rr, -1) + 1e-12)
    pair = jnp.triu(jnp.ones((n, n), bool), 1)
    n_rr = d_rr / dist_rr[..., None]
    t_rr = perp(n_rr)
    pen_rr = 2 * r - dist_rr
    tgt_rr = _normal_target(pen_rr, params, h)
    kn_rr = 1.0 / (2 * inv_m)
    kt_rr = 1.0 / (2 * inv_m + 2 * r * r * inv_i)

    if cfg.walls:
        n_w = -_WALLS  # (4, 2) wall -> arena interior
        t_w = perp(n_w)
        pen_rw = b.robot_pos @ _WALLS.T + r - params.arena_half  # (N, 4)
        tgt_rw = _normal_target(pen_rw, params, h)
        corners = b.obj_pos + to_world(box_corners(half), b.obj_theta)  # (4, 2)
        arm_c = corners - b.obj_pos
        pen_ow = corners @ _WALLS.T - params.arena_half  # (4 corners, 4 walls)
        tgt_ow = _normal_target(pen_ow, params, h)
        kn_ow = 1.0 / (inv_M + cross(arm_c[:, None, :], n_w[None]) ** 2 * inv_I)
        kt_ow = 1.0 / (inv_M + cross(arm_c[:, None, :], t_w[None]) ** 2 * inv_I)

    grid = friction_grid(params, cfg)
    n_pts = grid.shape[0]
    arm_g = to_world(grid, b.obj_theta)  # (P, 2)
    cap_g = params.mu_object * M * params.gravity * h / grid.shape[0]
    # inverse of the 2x2 point mass matrix K = I/M + perp(a) perp(a)^T / I
    pa = perp(arm_g)  # point velocity = V + W * pa
    k11 = inv_M + pa[:, 0] ** 2 * inv_I
    k22 = inv_M + pa[:, 1] ** 2 * inv_I
    k12 = pa[:, 0] * pa[:, 1] * inv_I
    det = k11 * k22 - k12 * k12
    # stored as columns: kinv[k, c] is column c of K^-1 (so K^-1 v = col0 * v_x + col1 * v_y)
    kinv = jnp.stack([jnp.stack([k22, -k12], -1), jnp.stack([-k12, k11], -1)], -2) / det[:, None, None]

    def apply_obj(V, W, impulse, arm):
        """Apply impulses (K, 2) at arms (K, 2) to the object."""
        return V + jnp.sum(impulse, 0) * inv_M, W + jnp.sum(cross(arm, impulse)) * inv_I

    wheel_cap = params.push_force * h / 2
    lat_cap = params.lateral_force * h
    k_wheel = 1.0 / (inv_m + hb * hb * inv_i)
    k_lat = m_r

    # Each constraint block applies an impulse increment; the same functions
    # serve the warm start (last substep's accumulated impulses, applied with
    # this substep's geometry) and the solver passes.
    def apply_wheel(v, w, d, side):
        return v + (d * inv_m)[:, None] * fwd, w + side * hb * d * inv_i

    def apply_lat(v, d):
        return v + (d * inv_m)[:, None] * left

    def apply_ro(v, w, V, W, dn, dt_):
        imp = dn[:, None] * n_ro + dt_[:, None] * t_ro  # on the robot
        V, W = apply_obj(V, W, -imp, arm_ro)
        return v + imp * inv_m, w - r * dt_ * inv_i, V, W

    def apply_rr(v, w, dn, dt_):
        imp = dn[..., None] * n_rr + dt_[..., None] * t_rr  # on j, minus on i
        v = v + (jnp.sum(imp, 0) - jnp.sum(imp, 1)) * inv_m
        return v, w - r * (jnp.sum(dt_, 0) + jnp.sum(dt_, 1)) * inv_i

    def apply_rw(v, w, dn, dt_):
        return v + (dn @ n_w + dt_ @ t_w) * inv_m, w - r * jnp.sum(dt_, -1) * inv_i

    def apply_ow(V, W, dn, dt_):
        imp = dn[..., None] * n_w[None] + dt_[..., None] * t_w[None]  # (4, 4, 2)
        return apply_obj(V, W, imp.reshape(-1, 2), jnp.repeat(arm_c, 4, 0))

    acc = b.impulses
    v, w = apply_wheel(v, w, acc["wl"], -1.0)
    v, w = apply_wheel(v, w, acc["wr"], 1.0)
    v = apply_lat(v, acc["lat"])
    v, w, V, W = apply_ro(v, w, V, W, acc["ro_n"], acc["ro_t"])
    if n > 1:
        v, w = apply_rr(v, w, acc["rr_n"], acc["rr_t"])
    if cfg.walls:
        v, w = apply_rw(v, w, acc["rw_n"], acc["rw_t"])
        V, W = apply_ow(V, W, acc["ow_n"], acc["ow_t"])
    lam_g = to_world(b.ground_impulse, b.obj_theta)
    V, W = apply_obj(V, W, lam_g, arm_g)

    def clamp_acc(old, delta, lo, hi):
        new = jnp.clip(old + delta, lo, hi)
        return new, new - old

    def one_pass(_, carry):
        v, w, V, W, acc, lam_g = carry
        acc = dict(acc)
        # 1. wheels: longitudinal speed at each wheel towards its command
        for key, side, col in (("wl", -1.0, 0), ("wr", 1.0, 1)):
            v_long = jnp.sum(v * fwd, -1) + side * w * hb
            acc[key], d = clamp_acc(acc[key], (wheel_speed[:, col] - v_long) * k_wheel, -wheel_cap, wheel_cap)
            v, w = apply_wheel(v, w, d, side)
        v_lat = jnp.sum(v * left, -1)
        acc["lat"], d = clamp_acc(acc["lat"], -v_lat * k_lat, -lat_cap, lat_cap)
        v = apply_lat(v, d)

        # 2a. robot-object contacts (Jacobi over robots)
        v_obj_pt = V + W * perp(arm_ro)
        vn = jnp.sum((v - v_obj_pt) * n_ro, -1)
        acc["ro_n"], dn = clamp_acc(acc["ro_n"], (tgt_ro - vn) * kn_ro, 0.0, jnp.inf)
        vt = jnp.sum((v - v_obj_pt) * t_ro, -1) - w * r
        fmax = params.mu_contact * acc["ro_n"]
        acc["ro_t"], dt_ = clamp_acc(acc["ro_t"], -vt * kt_ro, -fmax, fmax)
        v, w, V, W = apply_ro(v, w, V, W, dn, dt_)

        # 2b. robot-robot contacts (pairs i < j, Jacobi)
        if n > 1:
            dv = v[None, :, :] - v[:, None, :]
            vn = jnp.sum(dv * n_rr, -1)
            acc["rr_n"], dn = clamp_acc(acc["rr_n"], (tgt_rr - vn) * kn_rr * pair, 0.0, jnp.inf)
            vt = jnp.sum(dv * t_rr, -1) - (w[None, :] + w[:, None]) * r
            fmax = params.mu_contact * acc["rr_n"]
            acc["rr_t"], dt_ = clamp_acc(acc["rr_t"], -vt * kt_rr * pair, -fmax, fmax)
            v, w = apply_rr(v, w, dn, dt_)

        if cfg.walls:
            # 2c. robots against walls
            vn = v @ n_w.T  # (N, 4)
            acc["rw_n"], dn = clamp_acc(acc["rw_n"], (tgt_rw - vn) * m_r, 0.0, jnp.inf)
            vt = v @ t_w.T - (w * r)[:, None]
            fmax = params.mu_contact * acc["rw_n"]
            acc["rw_t"], dt_ = clamp_acc(acc["rw_t"], -vt / (inv_m + r * r * inv_i), -fmax, fmax)
            v, w = apply_rw(v, w, dn, dt_)
            # 2d. object corners against walls
            vc = V + W * perp(arm_c)  # (4, 2)
            vn = vc @ n_w.T
            acc["ow_n"], dn = clamp_acc(acc["ow_n"], (tgt_ow - vn) * kn_ow, 0.0, jnp.inf)
            vt = vc @ t_w.T
            fmax = params.mu_contact * acc["ow_n"]
            acc["ow_t"], dt_ = clamp_acc(acc["ow_t"], -vt * kt_ow, -fmax, fmax)
            V, W = apply_ow(V, W, dn, dt_)

        # 3. ground friction: projected Gauss-Seidel over the footprint points
        # (unrolled: P is static and small, and unrolling lets XLA fuse the
        # sweep instead of running a dynamic loop of tiny kernels)
        lam = [lam_g[k] for k in range(n_pts)]
        for _ in range(cfg.friction_passes):
            for k in range(n_pts):
                vk = V + W * pa[k]
                old = lam[k]
                new = old - (kinv[k, 0] * vk[0] + kinv[k, 1] * vk[1])
                norm = jnp.sqrt(jnp.sum(new * new) + 1e-30)
                new = new * jnp.minimum(1.0, cap_g / norm)
                d = new - old
                V = V + d * inv_M
                W = W + cross(arm_g[k], d) * inv_I
                lam[k] = new
        return v, w, V, W, acc, jnp.stack(lam)

    carry = (v, w, V, W, acc, lam_g)
    if cfg.unroll:
        for i in range(cfg.iterations):
            carry = one_pass(i, carry)
    else:
        carry = jax.lax.fori_loop(0, cfg.iterations, one_pass, carry)
    v, w, V, W, acc, lam_g = carry

    return b.replace(
        robot_pos=b.robot_pos + v * h,
        robot_theta=b.robot_theta + w * h,
        robot_vel=v,
        robot_omega=w,
        obj_pos=b.obj_pos + V * h,
        obj_theta=b.obj_theta + W * h,
        obj_vel=V,
        obj_omega=W,
        ground_impulse=to_local(lam_g, jnp.zeros(2, jnp.float32), b.obj_theta),
        impulses=acc,
    )


def control_step(b: Bodies, wheel_speed: jnp.ndarray, params: SimParams, cfg: SimConfig) -> Bodies:
    """One 0.13 s control step: ``cfg.substeps`` substeps with fixed wheel commands."""
    return jax.lax.fori_loop(0, cfg.substeps, lambda _, s: substep(s, wheel_speed, params, cfg), b)


def penetration(b: Bodies, params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Deepest overlap (m) between any two bodies or a body and a wall (<= 0: none)."""
    r = params.robot_radius
    half = jnp.stack([params.obj_length, params.obj_width]) / 2
    _, pen_ro, _ = box_disc_contact(to_local(b.robot_pos, b.obj_pos, b.obj_theta), half, r)
    worst = jnp.max(pen_ro)
    n = cfg.n_robots
    if n > 1:
        d = b.robot_pos[None] - b.robot_pos[:, None]
        dist = jnp.sqrt(jnp.sum(d * d, -1) + 1e-12)
        pen_rr = jnp.where(jnp.eye(n, dtype=bool), -jnp.inf, 2 * r - dist)
        worst = jnp.maximum(worst, jnp.max(pen_rr))
    if cfg.walls:
        worst = jnp.maximum(worst, jnp.max(b.robot_pos @ _WALLS.T + r - params.arena_half))
        corners = b.obj_pos + to_world(box_corners(half), b.obj_theta)
        worst = jnp.maximum(worst, jnp.max(corners @ _WALLS.T - params.arena_half))
    return worst
