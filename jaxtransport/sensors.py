"""The 15 sensor inputs of MODEL.md section 2, batch-minor.

Order: IR 1-8 (heading offsets -17, -46, -90, -151, +151, +90, +46, +17 deg),
camera left / centre / right, optic flow +X, -X, +Y, -Y. All in [0, 1].
Every function takes a :class:`~jaxtransport.world.bodies.World` (batch as
the last axis) and returns arrays shaped (channels, N, *B).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from jaxtransport.config import SimConfig, SimParams
from jaxtransport.world.bodies import World
from jaxtransport.world.contacts import corners_xy
from jaxtransport.world.fastmath import atan2, fold, sincos
from jaxtransport.world import shapes
from jaxtransport.world.geometry import EPS

#: IR sensor heading offsets (rad), MODEL.md section 2 (e-puck layout).
IR_ANGLES = tuple(math.radians(a) for a in (-17.0, -46.0, -90.0, -151.0, 151.0, 90.0, 46.0, 17.0))
N_INPUTS = 15
INPUT_NAMES = tuple(
    [f"ir{i + 1}" for i in range(8)] + ["cam_left", "cam_centre", "cam_right"] + ["flow_+x", "flow_-x", "flow_+y", "flow_-y"]
)
#: Sensor groups that can be ablated (zeroed), as input slices.
#: ``optic_flow_backward`` (0.8.13) is the -X part of the optic flow alone:
#: the "I am being pushed back" reading the paper's non-static robots react to.
SENSOR_SLICES = {"ir": slice(0, 8), "camera": slice(8, 11), "optic_flow": slice(11, 15),
                 "optic_flow_backward": slice(12, 13)}
#: Uniform random numbers the sensors draw per robot and step (8 IR, 3 camera, 4 flow).
N_NOISE = 15


def _wrap(a):
    return jnp.pi - jnp.mod(jnp.pi - a, 2 * jnp.pi)


def _ray_box(ox, oy, dx, dy, hx, hy):
    """Distance along rays (box frame) to the box; 0 from inside, inf if missed."""

    def slab(o, d, half):
        par = jnp.abs(d) <= EPS
        safe = jnp.where(par, EPS, d)
        t1, t2 = (-half - o) / safe, (half - o) / safe
        inside = jnp.abs(o) <= half
        lo = jnp.where(par, jnp.where(inside, -jnp.inf, jnp.inf), jnp.minimum(t1, t2))
        hi = jnp.where(par, jnp.where(inside, jnp.inf, -jnp.inf), jnp.maximum(t1, t2))
        return lo, hi

    lx, hx_ = slab(ox, dx, hx)
    ly, hy_ = slab(oy, dy, hy)
    t_in, t_out = jnp.maximum(lx, ly), jnp.minimum(hx_, hy_)
    hit = (t_out >= jnp.maximum(t_in, 0.0)) & (t_out >= 0)
    return jnp.where(hit, jnp.maximum(t_in, 0.0), jnp.inf)


def ir_distances(w: World, params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Distance (m) along each IR ray from the robot surface to the nearest
    obstacle (object, other robots, walls when present): (8, N, *B), inf if none."""
    r = params.robot_radius
    hs, hc = sincos(w.rth)
    shape = (8,) + (1,) * w.rth.ndim
    ca = jnp.asarray([math.cos(a) for a in IR_ANGLES], jnp.float32).reshape(shape)
    sa = jnp.asarray([math.sin(a) for a in IR_ANGLES], jnp.float32).reshape(shape)
    dx, dy = ca * hc - sa * hs, sa * hc + ca * hs  # (8, N, *B) the heading turned by each offset
    px, py = w.rx[None] + r * dx, w.ry[None] + r * dy  # on the body surface
    so, co = sincos(w.oth)
    qx, qy = px - w.ox, py - w.oy
    lox, loy, ldx, ldy = co * qx + so * qy, -so * qx + co * qy, co * dx + so * dy, -so * dx + co * dy
    if cfg.shape is None:
        t = _ray_box(lox, loy, ldx, ldy, params.obj_length / 2, params.obj_width / 2)
    else:
        t = shapes.ray_distance(cfg.shape, lox, loy, ldx, ldy, jnp)
    n = cfg.n_robots
    if n > 1:
        # ray k of robot i against disc j: with D = p_j - p_i and e = D . d_k,
        # the ray starts at p_i + r d_k, so b = r - e and c = |D|^2 - 2 r e;
        # e is a combination of D along and across the heading of i
        gx, gy = w.rx[None] - w.rx[:, None], w.ry[None] - w.ry[:, None]  # (N_i, N_j, *B)
        along = gx * hc[:, None] + gy * hs[:, None]
        across = -gx * hs[:, None] + gy * hc[:, None]
        e = ca[:, :, None] * along + sa[:, :, None] * across  # (8, N_i, N_j, *B)
        b = r - e
        c = (gx * gx + gy * gy) - 2 * r * e
        disc = b * b - c
        tr = -b - jnp.sqrt(jnp.maximum(disc, 0.0))
        tr = jnp.where(c <= 0, 0.0, jnp.where((disc >= 0) & (tr >= 0), tr, jnp.inf))
        eye = jnp.eye(n, dtype=bool).reshape((1, n, n) + (1,) * (w.rx.ndim - 1))
        t = jnp.minimum(t, fold(jnp.where(eye, jnp.inf, tr), jnp.minimum, 2))
    if cfg.walls:
        a = params.arena_half

        def wall(o, d):
            safe = jnp.where(jnp.abs(d) > EPS, d, EPS)
            tt = jnp.where(d > 0, (a - o) / safe, (-a - o) / safe)
            return jnp.where(jnp.abs(d) > EPS, tt, jnp.inf)

        t = jnp.minimum(t, jnp.maximum(jnp.minimum(wall(px, dx), wall(py, dy)), 0.0))
    return t


def ir_readings(w: World, params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Noise-free IR readings (8, N, *B): 1 at contact, falling linearly to 0 at ``ir_range``."""
    return jnp.clip(1.0 - ir_distances(w, params, cfg) / params.ir_range, 0.0, 1.0)


def camera_readings(w: World, params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Noise-free camera readings (3, N, *B): the fraction of the left, centre
    and right thirds of the field of view covered by the object's silhouette.

    The silhouette of a convex box seen from outside is the angular interval
    spanned by its corners; angles are measured from the direction to the
    object centre so the interval never wraps. A robot inside the box sees
    nothing (it cannot be there once contacts are resolved).

    Any other shape (``cfg.shape``) is seen the same way: the interval of
    all its vertices (a connected footprint seen from outside its convex
    hull spans one interval); a disc spans ``asin(R / distance)`` either side
    of its centre.
    """
    so, co = sincos(w.oth)
    ux, uy = w.ox - w.rx, w.oy - w.ry  # (N, *B) robot -> object centre
    phi_c = _wrap(atan2(uy, ux) - w.rth)
    if cfg.shape is not None and cfg.shape.is_disc:
        dist = jnp.sqrt(ux * ux + uy * uy)
        half = jnp.arcsin(jnp.clip(cfg.shape.radius / jnp.maximum(dist, EPS), 0.0, 1.0))
        lo, hi = phi_c - half, phi_c + half
    else:
        _, _, cx, cy = corners_xy(w.ox, w.oy, co, so, params, cfg.shape)  # (K, *B)
        kx, ky = cx[:, None] - w.rx[None], cy[:, None] - w.ry[None]  # (K, N, *B)
        # corner angles relative to the centre direction: atan2(u x k, u . k)
        rel = atan2(ux * ky - uy * kx, ux * kx + uy * ky)
        lo, hi = phi_c + fold(rel, jnp.minimum), phi_c + fold(rel, jnp.maximum)
    f = params.camera_fov
    third = f / 3
    secs = ((f / 6, f / 2), (-f / 6, f / 6), (-f / 2, -f / 6))  # left, centre, right (counter-clockwise positive)
    cover = jnp.stack([jnp.clip(jnp.minimum(hi, s_hi) - jnp.maximum(lo, s_lo), 0.0, None) for s_lo, s_hi in secs])
    lx, ly = co * -ux + so * -uy, -so * -ux + co * -uy
    if cfg.shape is None:
        inside = (jnp.abs(lx) < params.obj_length / 2) & (jnp.abs(ly) < params.obj_width / 2)
    else:
        inside = shapes.inside(cfg.shape, lx, ly, jnp)
    return jnp.where(inside[None], 0.0, cover / third)


def optic_flow_readings(fx, fy, params: SimParams) -> jnp.ndarray:
    """Noise-free optic-flow readings (4, N, *B): +X, -X, +Y, -Y parts of the
    robot's own displacement (fx, fy) (m, (N, *B)) over the last control step
    in its own frame (X forward, Y left), each divided by ``v_max * dt``."""
    s = 1.0 / (params.v_max * params.dt)
    x, y = fx * s, fy * s
    return jnp.clip(jnp.stack([x, -x, y, -y]), 0.0, 1.0)


def observe(w: World, fx, fy, noise: jnp.ndarray, params: SimParams, cfg: SimConfig,
            mask: jnp.ndarray | None = None) -> jnp.ndarray:
    """All 15 inputs with noise, clipped to [0, 1]: (15, N, *B).

    ``fx``, ``fy``: (N, *B) displacement over the last control step in the
    robot frame; ``noise``: (15, N, *B) uniform numbers in [-1, 1) (IR,
    camera, flow); ``mask``: optional (15,) multiplier (0 = sensor ablated).
    """
    pshape = jnp.shape(params.ir_noise)  # () or (*B,) for per-trial parameters
    amp = jnp.concatenate([jnp.broadcast_to(a, (k,) + pshape) for a, k in
                           ((params.ir_noise, 8), (params.camera_noise, 3), (params.flow_noise, 4))])
    clean = jnp.concatenate([ir_readings(w, params, cfg), camera_readings(w, params, cfg),
                             optic_flow_readings(fx, fy, params)])
    amp = amp.reshape((N_INPUTS,) + (1,) * (clean.ndim - 1 - len(pshape)) + pshape)
    x = jnp.clip(clean + amp * noise, 0.0, 1.0)
    if mask is not None:
        x = x * jnp.asarray(mask, jnp.float32).reshape((N_INPUTS,) + (1,) * (x.ndim - 1))
    return x


def sensor_mask(disabled: tuple[str, ...] = ()) -> jnp.ndarray:
    """(15,) input mask with the named sensor groups zeroed."""
    m = jnp.ones((N_INPUTS,), jnp.float32)
    for name in disabled:
        if name not in SENSOR_SLICES:
            raise ValueError(f"unknown sensor {name!r}; choose from {', '.join(SENSOR_SLICES)}")
        m = m.at[SENSOR_SLICES[name]].set(0.0)
    return m
