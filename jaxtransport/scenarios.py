"""Start poses: the evolution placement, the Fig. 2a placements, the single
robot test, explicit poses, and the check that refuses impossible scenes.

Random placements are pure functions of a key (vmappable); the object always
starts at the origin.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport.config import ConfigError, SimConfig, SimParams
from jaxtransport.world import shapes
from jaxtransport.world.geometry import box_disc_contact_xy
from jaxtransport.world.bodies import Bodies, make_bodies

START_RADIUS = 0.5  # m (S): robots on a circle around the object centre
#: (C) at most this many robots in one Fig. 2a row; a larger half-group
#: stands in further rows behind the first, ``spacing`` apart (16 robots:
#: one row of 8 per side, as before 0.11; 64 robots: 4 rows of 8 per side)
ROW_MAX = 8
HEADING_SPREAD = math.radians(60.0)  # (S): heading within +-60 deg of facing the centre
#: The single-robot tests (MODEL.md section 5; ``analysis.behaviour`` runs
#: them, ``evolution.contrast`` scores Table 1's in evolution): 60 s of 0.13 s
#: control steps, one robot ``single_start``
STEPS_60S = 462
#: Fig. 2b objects (S): (length m, mass kg)
SINGLE_TESTS = {"L": (0.30, 0.150), "H": (0.30, 0.600), "R": (0.40, 0.400)}
#: Table 1 object (S)
TABLE1_OBJECT = (0.30, 0.600)
#: (C) the non-static test's hand pushes with this many times the force that
#: just moves robot and object (``F_r + mu_o m g``)
COUNTER_FACTOR = 1.1


def evolution_start(key: jax.Array, params: SimParams, cfg: SimConfig, radius: float = START_RADIUS) -> Bodies:
    """MODEL.md section 4: the circle of radius 0.5 m split into N equal arcs,
    one robot per arc at a random angle, heading within +-60 deg of facing the
    object centre; random object orientation (C).

    The angle within each arc keeps a margin of the robot's angular half-width
    so neighbours never overlap (for N = 4 the margin is 4 deg of a 90 deg arc).
    A group too large for the circle (more than 40 e-puck robots on 0.5 m)
    stands on the smallest circle that holds it (:func:`start_radius`).
    """
    n = cfg.n_robots
    radius = start_radius(n, params.robot_radius, radius)
    if cfg.shape is not None:  # an object reaching farther: the circle clears it
        radius = jnp.maximum(radius, clear_distance(cfg.shape, params.robot_radius))
    k_arc, k_head, k_obj = jax.random.split(key, 3)
    arc = 2 * jnp.pi / n
    margin = jnp.arcsin(jnp.minimum(params.robot_radius * 1.05 / radius, 1.0))
    u = jax.random.uniform(k_arc, (n,))
    ang = jnp.arange(n) * arc + margin + u * jnp.maximum(arc - 2 * margin, 0.0)
    pos = radius * jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1)
    heading = ang + jnp.pi + jax.random.uniform(k_head, (n,), minval=-HEADING_SPREAD, maxval=HEADING_SPREAD)
    obj_theta = jax.random.uniform(k_obj, (), minval=0.0, maxval=jnp.pi if cfg.shape is None else 2 * jnp.pi)
    return make_bodies(pos, heading, jnp.zeros(2), obj_theta, cfg)


def start_radius(n: int, robot_radius, radius: float = START_RADIUS):
    """``radius``, or the least radius on which ``n`` robots fit one per arc
    with the margin of :func:`evolution_start` (5 % beyond touching) when
    ``radius`` is too small for them (C; 64 e-puck robots: 0.79 m)."""
    if n < 3:
        return radius
    need = robot_radius * 1.05 / math.sin(math.pi / n)
    return jnp.maximum(radius, need)


def clear_distance(shape, robot_radius, margin: float = 0.05):
    """The least distance from a shape's mass centre at which a robot clears
    it in every direction (m): its reach, a robot radius and ``margin``."""
    return shape.bounding_radius + robot_radius + margin


def side_start(
    key: jax.Array,
    params: SimParams,
    cfg: SimConfig,
    side: str = "long",
    distance: float = 0.5,
    spacing: float = 0.12,
    jitter: float = 0.02,
    heading_jitter: float = math.radians(10.0),
) -> Bodies:
    """Fig. 2a: half the group in front of each long (or short) side, in a row
    parallel to that side, ``distance`` m from the object centre, facing it.

    ``ceil(N/2)`` robots on the first side, the rest on the opposite one. Row
    spacing, position jitter (m) and heading jitter (rad) are choices (C).
    More than ``ROW_MAX`` robots on a side stand in rows behind the first,
    ``spacing`` m further out each.

    An object of another shape (``cfg.shape``) starts turned so that its
    principal axis lies along x: its "long sides" are then the faces across
    that axis, its "short sides" the faces at its ends (the cuboid's own
    meaning), and the rows stand at least :func:`clear_distance` from it.
    """
    if side not in ("long", "short"):
        raise ConfigError(f"side must be 'long' or 'short', got {side!r}")
    n = cfg.n_robots
    n_a = (n + 1) // 2
    idx = np.arange(n)
    on_a = idx < n_a
    slot = np.where(on_a, idx, idx - n_a)  # place on its side
    count = np.where(on_a, n_a, n - n_a)
    row, slot = slot // ROW_MAX, slot % ROW_MAX
    in_row = np.minimum(count - row * ROW_MAX, ROW_MAX)  # robots in that row
    offset = (slot - (in_row - 1) / 2) * spacing  # along the row
    sign = np.where(on_a, -1.0, 1.0)  # side a below / left of the object
    obj_theta = 0.0
    if cfg.shape is not None:
        obj_theta = -cfg.shape.principal_angle
        distance = jnp.maximum(distance, clear_distance(cfg.shape, params.robot_radius, 0.02 + jitter))
    distance = distance + row * spacing  # further rows stand behind the first
    k_pos, k_head = jax.random.split(key)
    jit = jax.random.uniform(k_pos, (n, 2), minval=-jitter, maxval=jitter)
    if side == "long":  # rows parallel to the x axis (long axis), at y = -+distance
        pos = jnp.stack([jnp.asarray(offset), jnp.asarray(sign * distance)], -1)
        heading = jnp.where(jnp.asarray(on_a), jnp.pi / 2, -jnp.pi / 2)
    else:
        pos = jnp.stack([jnp.asarray(sign * distance), jnp.asarray(offset)], -1)
        heading = jnp.where(jnp.asarray(on_a), 0.0, jnp.pi)
    heading = heading + jax.random.uniform(k_head, (n,), minval=-heading_jitter, maxval=heading_jitter)
    return make_bodies(pos + jit, heading, jnp.zeros(2), obj_theta, cfg)


def single_start(params: SimParams, cfg: SimConfig, distance: float = 0.2) -> Bodies:
    """Fig. 2b: one robot ``distance`` m from the object (centre to the long face),
    facing the centre of a long side."""
    if cfg.n_robots != 1:
        raise ConfigError(f"single_start needs n_robots = 1, got {cfg.n_robots}")
    y = -(params.obj_width / 2 + distance)
    return make_bodies(jnp.stack([0.0, y])[None], jnp.array([jnp.pi / 2]), jnp.zeros(2), 0.0, cfg)


def face_start(params: SimParams, cfg: SimConfig, offsets, gap: float = 0.001) -> Bodies:
    """Robots touching (``gap`` m away from) the lower long face at the given
    offsets along it (m from the face centre), facing the object: the scripted
    pushers of the calibration checks."""
    offsets = jnp.asarray(offsets, jnp.float32).reshape(cfg.n_robots)
    y = -(params.obj_width / 2 + params.robot_radius + gap)
    pos = jnp.stack([offsets, jnp.full_like(offsets, y)], -1)
    return make_bodies(pos, jnp.full((cfg.n_robots,), jnp.pi / 2), jnp.zeros(2), 0.0, cfg)


def explicit_start(robot_pos, robot_theta, params: SimParams, cfg: SimConfig, obj_theta: float = 0.0) -> Bodies:
    """Explicit poses (robots (N, 2) m and (N,) rad; object at the origin), validated."""
    pos = np.asarray(robot_pos, np.float32)
    if pos.shape != (cfg.n_robots, 2):
        raise ConfigError(f"robot_pos must have shape ({cfg.n_robots}, 2), got {pos.shape}")
    b = make_bodies(pos, robot_theta, jnp.zeros(2), obj_theta, cfg)
    validate_scene(b, params, cfg)
    return b


def validate_scene(b: Bodies, params: SimParams, cfg: SimConfig, tol: float = 1e-6) -> None:
    """Refuse impossible scenes: robots overlapping each other or the object,
    bodies outside the arena walls, non-finite poses. Works on concrete values
    and on batches (any leading axes)."""
    from jaxtransport.config import validate_params

    validate_params(params)
    if cfg.n_robots < 1:
        raise ConfigError("a scene needs at least one robot")
    pos = np.asarray(b.robot_pos, np.float64)
    if not np.all(np.isfinite(pos)) or not np.all(np.isfinite(np.asarray(b.robot_theta))):
        raise ConfigError("robot poses must be finite")
    r = float(params.robot_radius)
    # in numpy (float64): a scene is checked once, on the host, and jax's
    # eager ops would compile a small program per operation and shape
    hx, hy = float(params.obj_length) / 2, float(params.obj_width) / 2
    opos = np.asarray(b.obj_pos, np.float64)[..., None, :]
    oth = np.asarray(b.obj_theta, np.float64)[..., None]
    c, s = np.cos(oth), np.sin(oth)
    dx, dy = pos[..., 0] - opos[..., 0], pos[..., 1] - opos[..., 1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        if cfg.shape is None:
            _, _, pen = box_disc_contact_xy(lx, ly, hx, hy, r, xp=np)
        else:
            pen = np.max(shapes.disc_contact(cfg.shape, lx, ly, r, np)[2], 0)
    if np.any(pen > tol):
        i = int(np.argmax(pen.reshape(-1)) % cfg.n_robots)
        raise ConfigError(f"robot {i} overlaps the object by {1000 * pen.max():.1f} mm")
    if cfg.n_robots > 1:
        d = np.linalg.norm(pos[..., :, None, :] - pos[..., None, :, :], axis=-1)
        d = d + np.eye(cfg.n_robots) * 1e9
        if np.any(d < 2 * r - tol):
            flat = np.argmin(d.reshape(-1, cfg.n_robots, cfg.n_robots).min(0))
            i, j = divmod(int(flat), cfg.n_robots)
            raise ConfigError(f"robots {i} and {j} overlap ({1000 * (2 * r - d.min()):.1f} mm)")
    if cfg.walls:
        a = float(params.arena_half)
        if np.any(np.abs(pos) > a - r + tol):
            raise ConfigError(f"a robot lies outside the {2 * a:.2f} m arena")
        if cfg.shape is None:
            sx, sy = np.array([1.0, -1.0, -1.0, 1.0]) * hx, np.array([1.0, 1.0, -1.0, -1.0]) * hy
        else:
            sx, sy = np.concatenate(cfg.shape.outline).T
        cx = opos[..., 0] + c * sx - s * sy
        cy = opos[..., 1] + s * sx + c * sy
        if np.any(np.abs(cx) > a + tol) or np.any(np.abs(cy) > a + tol):
            raise ConfigError(f"the object does not fit in the {2 * a:.2f} m arena")
