"""Planar geometry helpers (pure jax.numpy, one body at a time; vmap outside)."""

from __future__ import annotations

import jax.numpy as jnp

EPS = 1e-9


def rot(theta: jnp.ndarray) -> jnp.ndarray:
    """Rotation matrix (..., 2, 2) for angle(s) theta (rad)."""
    c, s = jnp.cos(theta), jnp.sin(theta)
    return jnp.stack([jnp.stack([c, -s], -1), jnp.stack([s, c], -1)], -2)


def perp(v: jnp.ndarray) -> jnp.ndarray:
    """v rotated by +90 deg: (x, y) -> (-y, x). omega x r == omega * perp(r)."""
    return jnp.stack([-v[..., 1], v[..., 0]], -1)


def cross(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """2D cross product a_x b_y - a_y b_x."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def to_local(points: jnp.ndarray, origin: jnp.ndarray, theta: jnp.ndarray) -> jnp.ndarray:
    """World points (..., 2) into the frame at ``origin`` rotated by ``theta``."""
    d = points - origin
    c, s = jnp.cos(theta), jnp.sin(theta)
    return jnp.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)


def to_world(vectors: jnp.ndarray, theta: jnp.ndarray) -> jnp.ndarray:
    """Rotate local vectors (..., 2) by theta into the world frame."""
    c, s = jnp.cos(theta), jnp.sin(theta)
    return jnp.stack([c * vectors[..., 0] - s * vectors[..., 1], s * vectors[..., 0] + c * vectors[..., 1]], -1)


def wrap_angle(a: jnp.ndarray) -> jnp.ndarray:
    """Wrap angles to (-pi, pi]."""
    return jnp.pi - jnp.mod(jnp.pi - a, 2 * jnp.pi)


def box_disc_contact(center: jnp.ndarray, half: jnp.ndarray, radius: jnp.ndarray):
    """Contact between an axis-aligned box (half extents ``half``, at the origin)
    and a disc at ``center`` (box frame, m).

    Returns ``(normal, penetration, point)``: the unit normal pointing from the
    box towards the disc, the penetration depth (m, negative = gap), and the
    closest point of the box surface. A disc centre inside the box is pushed out
    through the nearest face.
    """
    q = jnp.clip(center, -half, half)
    d = center - q
    dist = jnp.sqrt(jnp.sum(d * d, -1))
    outside = dist > EPS
    n_out = d / jnp.maximum(dist, EPS)[..., None]
    depth = half - jnp.abs(center)  # (..., 2) distance to each face pair, > 0 inside
    use_x = depth[..., 0] < depth[..., 1]
    sx = jnp.where(center[..., 0] >= 0, 1.0, -1.0)
    sy = jnp.where(center[..., 1] >= 0, 1.0, -1.0)
    zero = jnp.zeros_like(sx)
    n_in = jnp.where(use_x[..., None], jnp.stack([sx, zero], -1), jnp.stack([zero, sy], -1))
    p_in = jnp.where(
        use_x[..., None],
        jnp.stack([sx * half[..., 0], center[..., 1]], -1),
        jnp.stack([center[..., 0], sy * half[..., 1]], -1),
    )
    pen_in = radius + jnp.min(depth, -1)
    normal = jnp.where(outside[..., None], n_out, n_in)
    pen = jnp.where(outside, radius - dist, pen_in)
    point = jnp.where(outside[..., None], q, p_in)
    return normal, pen, point


def box_corners(half: jnp.ndarray) -> jnp.ndarray:
    """The 4 corners (4, 2) of a box with half extents ``half`` (box frame)."""
    sx = jnp.array([1.0, -1.0, -1.0, 1.0])
    sy = jnp.array([1.0, 1.0, -1.0, -1.0])
    return jnp.stack([sx * half[0], sy * half[1]], -1)


def ray_box(origin: jnp.ndarray, direction: jnp.ndarray, half: jnp.ndarray) -> jnp.ndarray:
    """Distance along a ray (box frame) to an axis-aligned box; inf if missed.

    An origin inside the box gives 0. Slab method with guarded divisions.
    """
    safe = jnp.where(jnp.abs(direction) > EPS, direction, EPS)
    t1 = (-half - origin) / safe
    t2 = (half - origin) / safe
    tmin = jnp.minimum(t1, t2)
    tmax = jnp.maximum(t1, t2)
    # a ray parallel to a slab misses unless its origin lies inside that slab
    parallel = jnp.abs(direction) <= EPS
    in_slab = jnp.abs(origin) <= half
    tmin = jnp.where(parallel, jnp.where(in_slab, -jnp.inf, jnp.inf), tmin)
    tmax = jnp.where(parallel, jnp.where(in_slab, jnp.inf, -jnp.inf), tmax)
    t_enter = jnp.max(tmin, -1)
    t_exit = jnp.min(tmax, -1)
    hit = (t_exit >= jnp.maximum(t_enter, 0.0)) & (t_exit >= 0)
    return jnp.where(hit, jnp.maximum(t_enter, 0.0), jnp.inf)


def ray_circle(origin: jnp.ndarray, direction: jnp.ndarray, center: jnp.ndarray, radius: jnp.ndarray) -> jnp.ndarray:
    """Distance along a unit-direction ray to a circle; 0 if inside, inf if missed."""
    oc = origin - center
    b = jnp.sum(oc * direction, -1)
    c = jnp.sum(oc * oc, -1) - radius**2
    disc = b * b - c
    t = -b - jnp.sqrt(jnp.maximum(disc, 0.0))
    inside = c <= 0
    hit = (disc >= 0) & (t >= 0)
    return jnp.where(inside, 0.0, jnp.where(hit, t, jnp.inf))


def ray_walls(origin: jnp.ndarray, direction: jnp.ndarray, half: jnp.ndarray) -> jnp.ndarray:
    """Distance along a ray from inside a square arena |x|,|y| <= half to its walls."""
    safe = jnp.where(jnp.abs(direction) > EPS, direction, EPS)
    t = jnp.where(direction > 0, (half - origin) / safe, (-half - origin) / safe)
    t = jnp.where(jnp.abs(direction) > EPS, t, jnp.inf)
    return jnp.maximum(jnp.min(t, -1), 0.0)


# --- batch-minor forms: components as separate arrays, any shapes that broadcast ---


def rotate_xy(x, y, c, s):
    """(x, y) rotated by the angle with cosine ``c`` and sine ``s``."""
    return c * x - s * y, s * x + c * y


def box_disc_contact_xy(lx, ly, hx, hy, radius, xp=jnp):
    """:func:`box_disc_contact` on components: a disc at (lx, ly) in the frame
    of a box with half extents (hx, hy). Returns ``(nx, ny, pen)``: the unit
    normal from the box to the disc (box frame) and the penetration depth (m,
    negative = gap); a centre inside the box leaves through the nearest face.
    ``xp``: the array module (numpy checks a scene on the host without jax)."""
    qx = xp.clip(lx, -hx, hx)
    qy = xp.clip(ly, -hy, hy)
    dx, dy = lx - qx, ly - qy
    dist = xp.sqrt(dx * dx + dy * dy)
    outside = dist > EPS
    inv = 1.0 / xp.maximum(dist, EPS)
    depth_x, depth_y = hx - xp.abs(lx), hy - xp.abs(ly)
    use_x = depth_x < depth_y
    sx = xp.where(lx >= 0, 1.0, -1.0)
    sy = xp.where(ly >= 0, 1.0, -1.0)
    nx = xp.where(outside, dx * inv, xp.where(use_x, sx, 0.0))
    ny = xp.where(outside, dy * inv, xp.where(use_x, 0.0, sy))
    pen = xp.where(outside, radius - dist, radius + xp.minimum(depth_x, depth_y))
    return nx, ny, pen
