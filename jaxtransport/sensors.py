"""The 15 sensor inputs of MODEL.md section 2, for one trial.

Order: IR 1-8 (heading offsets -17, -46, -90, -151, +151, +90, +46, +17 deg),
camera left / centre / right, optic flow +X, -X, +Y, -Y. All in [0, 1].
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from jaxtransport.config import SimConfig, SimParams
from jaxtransport.world.geometry import box_corners, ray_box, ray_circle, ray_walls, to_local, to_world, wrap_angle
from jaxtransport.world.physics import Bodies

#: IR sensor heading offsets (rad), MODEL.md section 2 (e-puck layout).
IR_ANGLES = tuple(math.radians(a) for a in (-17.0, -46.0, -90.0, -151.0, 151.0, 90.0, 46.0, 17.0))
N_INPUTS = 15
INPUT_NAMES = tuple(
    [f"ir{i + 1}" for i in range(8)] + ["cam_left", "cam_centre", "cam_right"] + ["flow_+x", "flow_-x", "flow_+y", "flow_-y"]
)
#: Sensor groups that can be ablated (zeroed), as input slices.
SENSOR_SLICES = {"ir": slice(0, 8), "camera": slice(8, 11), "optic_flow": slice(11, 15)}


def ir_distances(b: Bodies, params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Distance (m) along each IR ray from the robot surface to the nearest
    obstacle (object, other robots, walls when present): (N, 8), inf if none."""
    n = cfg.n_robots
    r = params.robot_radius
    ang = b.robot_theta[:, None] + jnp.asarray(IR_ANGLES)[None, :]  # (N, 8)
    d = jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1)  # (N, 8, 2)
    origin = b.robot_pos[:, None, :] + r * d  # on the body surface
    half = jnp.stack([params.obj_length, params.obj_width]) / 2
    o_loc = to_local(origin, b.obj_pos, b.obj_theta)
    d_loc = to_local(d, jnp.zeros(2, jnp.float32), b.obj_theta)
    t = ray_box(o_loc, d_loc, half)  # (N, 8)
    if n > 1:
        # other robots: rays of robot i (N, 8) against discs j (N)
        tr = ray_circle(origin[:, :, None, :], d[:, :, None, :], b.robot_pos[None, None, :, :], r)  # (N, 8, N)
        self_mask = jnp.eye(n, dtype=bool)[:, None, :]
        tr = jnp.where(self_mask, jnp.inf, tr)
        t = jnp.minimum(t, jnp.min(tr, -1))
    if cfg.walls:
        t = jnp.minimum(t, ray_walls(origin, d, params.arena_half))
    return t


def ir_readings(b: Bodies, params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Noise-free IR readings (N, 8): 1 at contact, falling linearly to 0 at ``ir_range``."""
    t = ir_distances(b, params, cfg)
    return jnp.clip(1.0 - t / params.ir_range, 0.0, 1.0)


def camera_readings(b: Bodies, params: SimParams, cfg: SimConfig) -> jnp.ndarray:
    """Noise-free camera readings (N, 3): the fraction of the left, centre and
    right thirds of the field of view covered by the object's silhouette.

    The silhouette of a convex box seen from outside is the angular interval
    spanned by its corners; angles are measured from the direction to the
    object centre so the interval never wraps. A robot inside the box sees
    nothing (it cannot be there once contacts are resolved).
    """
    half = jnp.stack([params.obj_length, params.obj_width]) / 2
    corners = b.obj_pos + to_world(box_corners(half), b.obj_theta)  # (4, 2)
    rel_c = b.obj_pos[None, :] - b.robot_pos  # (N, 2)
    phi_c = wrap_angle(jnp.arctan2(rel_c[:, 1], rel_c[:, 0]) - b.robot_theta)  # (N,)
    rel_k = corners[None, :, :] - b.robot_pos[:, None, :]  # (N, 4, 2)
    phi_k = jnp.arctan2(rel_k[..., 1], rel_k[..., 0]) - b.robot_theta[:, None]
    phi_k = phi_c[:, None] + wrap_angle(phi_k - phi_c[:, None])
    lo, hi = jnp.min(phi_k, -1), jnp.max(phi_k, -1)  # (N,)
    f = params.camera_fov
    # sector bounds (left, centre, right), robot frame, counter-clockwise positive
    s_lo = jnp.stack([f / 6, -f / 6, -f / 2])
    s_hi = jnp.stack([f / 2, f / 6, -f / 6])
    overlap = jnp.clip(jnp.minimum(hi[:, None], s_hi) - jnp.maximum(lo[:, None], s_lo), 0.0, None)
    inside = jnp.all(jnp.abs(to_local(b.robot_pos, b.obj_pos, b.obj_theta)) < half, -1)
    return jnp.where(inside[:, None], 0.0, overlap / (f / 3))


def optic_flow_readings(flow: jnp.ndarray, params: SimParams) -> jnp.ndarray:
    """Noise-free optic-flow readings (N, 4): +X, -X, +Y, -Y parts of the robot's
    own displacement over the last control step (robot frame, X forward, Y left),
    each divided by ``v_max * dt`` (the distance of one step at full speed)."""
    s = flow / (params.v_max * params.dt)
    return jnp.clip(jnp.stack([s[:, 0], -s[:, 0], s[:, 1], -s[:, 1]], -1), 0.0, 1.0)


def observe(
    key: jax.Array, b: Bodies, flow: jnp.ndarray, params: SimParams, cfg: SimConfig, mask: jnp.ndarray | None = None
) -> jnp.ndarray:
    """All 15 inputs with noise, clipped to [0, 1]: (N, 15).

    ``flow``: (N, 2) displacement over the last control step in the robot frame.
    ``mask``: optional (15,) multiplier (0 = sensor ablated).
    """
    k_ir, k_cam, k_flow = jax.random.split(key, 3)
    n = cfg.n_robots
    ir = ir_readings(b, params, cfg) + params.ir_noise * jax.random.uniform(k_ir, (n, 8), minval=-1.0, maxval=1.0)
    cam = camera_readings(b, params, cfg) + params.camera_noise * jax.random.uniform(
        k_cam, (n, 3), minval=-1.0, maxval=1.0
    )
    of = optic_flow_readings(flow, params) + params.flow_noise * jax.random.uniform(
        k_flow, (n, 4), minval=-1.0, maxval=1.0
    )
    x = jnp.clip(jnp.concatenate([ir, cam, of], -1), 0.0, 1.0)
    if mask is not None:
        x = x * mask
    return x


def sensor_mask(disabled: tuple[str, ...] = ()) -> jnp.ndarray:
    """(15,) input mask with the named sensor groups zeroed."""
    m = jnp.ones((N_INPUTS,), jnp.float32)
    for name in disabled:
        if name not in SENSOR_SLICES:
            raise ValueError(f"unknown sensor {name!r}; choose from {', '.join(SENSOR_SLICES)}")
        m = m.at[SENSOR_SLICES[name]].set(0.0)
    return m
