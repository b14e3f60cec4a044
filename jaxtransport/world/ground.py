"""The object's ground friction, batch-minor: two models (``SimConfig.ground``).

Both are solved as one block per solver pass, after the contacts, on the
accumulated friction impulse of the substep (warm-started from the last
one): remove the block's impulse from the object's velocity, find the
impulse the friction law allows, apply it.

**"ellipse" (default).** An ellipsoidal limit surface (Goyal et al.): the
friction impulse P = (Px, Py, Pt) satisfies
``(|P_lin| / A)^2 + (Pt / Bt)^2 <= 1`` with ``A = h mu_o M g`` and
``Bt = h * ground_torque * (L / 2) * mu_o M g``, and the velocity it leaves is
normal to the surface (maximal dissipation). For the object velocity xi'
without friction, the exact block solve is the prox

    minimise 1/2 |xi - xi'|_M^2 + support of the limit set at xi,

whose solution is either stick (the impulse that stops the object lies inside
the set: xi = 0, so static friction holds exactly, no creep) or
``P_i = -xi'_i / (1/m_i + s D_i)`` with D = (1/A^2, 1/A^2, 1/Bt^2) and the
scalar s >= 0 where P reaches the surface. s is found by Newton steps on
``q(s)^(-1/2) - 1``, which is linear in s when only one of translation and
rotation is present (one step is exact) and nearly linear otherwise; P is
then scaled onto the surface, so it never exceeds the friction law.

With ``ground_torque = 1/sqrt(2 + 2 sqrt 2)`` a push perpendicular to a thin
bar's long axis at one end moves it from (sqrt 2 - 1) mu_o M g, as uniform
distributed friction gives; at the centre from mu_o M g. In between the
ellipse is a little stiffer than distributed friction (0.5 of the half
length from the centre: 0.67 vs 0.62 mu_o M g).

**"points" (reference).** Coulomb friction distributed over a grid of
footprint points with equal shares of the load, each a 2D disc clamp,
projected Gauss-Seidel over the points (``friction_passes`` sweeps). Exact
thresholds at every push point, 16 dependent updates per pass.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxtransport.world.fastmath import lead_sum
from jaxtransport.world.mass import Mass, Vel


def limits(params, h, shape=None):
    """Impulse caps of the ellipse for one substep of ``h`` s: (A, Bt), N s
    and N m s. For a ``shape`` the torque cap is ``ground_torque * 2 * mean
    |r| * A`` (its footprint's load-weighted mean distance from the mass
    centre; for a thin bar 2 mean |r| = L / 2, the cuboid's formula)."""
    f = params.mu_object * params.obj_mass * params.gravity * h
    if shape is not None:
        return f, f * params.ground_torque * 2.0 * shape.mean_radius
    return f, f * params.ground_torque * params.obj_length / 2


def g_pow(q):
    """q^(-3/2)."""
    r = jax.lax.rsqrt(q)
    return r * r * r


def ellipse_impulse(vx, vy, w, inv_M, inv_I, a_cap, t_cap, newton_steps: int):
    """The friction impulse (Px, Py, Pt) that the ellipsoidal limit surface
    applies to an object moving at (vx, vy, w) (without friction), per the
    module docstring."""
    M, I = 1.0 / inv_M, 1.0 / inv_I
    # stick: the impulse that stops the object, if the limit set holds it
    sx, sy, st = -M * vx, -M * vy, -I * w
    q0 = (sx * sx + sy * sy) / (a_cap * a_cap) + (st * st) / (t_cap * t_cap)
    stick = q0 <= 1.0
    lin2 = vx * vx + vy * vy
    w2 = w * w
    al = a_cap * inv_M  # A / M
    be = t_cap * inv_I  # Bt / I
    s = jnp.zeros_like(q0)
    for _ in range(newton_steps):
        dl = al + s / a_cap
        da = be + s / t_cap
        q = jnp.maximum(lin2 / (dl * dl) + w2 / (da * da), 1e-30)
        dq = -2.0 * (lin2 / (a_cap * dl * dl * dl) + w2 / (t_cap * da * da * da))
        g = jax.lax.rsqrt(q) - 1.0
        dg = jnp.maximum(-0.5 * g_pow(q) * dq, 1e-30)  # g' > 0: q falls as s grows
        s = jnp.maximum(s - g / dg, 0.0)
    px = -vx / (inv_M + s / (a_cap * a_cap))
    py = -vy / (inv_M + s / (a_cap * a_cap))
    pt = -w / (inv_I + s / (t_cap * t_cap))
    qp = (px * px + py * py) / (a_cap * a_cap) + (pt * pt) / (t_cap * t_cap)
    scale = jnp.minimum(1.0, jax.lax.rsqrt(jnp.maximum(qp, 1e-30)))
    px, py, pt = px * scale, py * scale, pt * scale
    return jnp.where(stick, sx, px), jnp.where(stick, sy, py), jnp.where(stick, st, pt)


def warm_ellipse(v: Vel, acc, m: Mass) -> Vel:
    g = acc["g"]
    return v._replace(Vx=v.Vx + g[0] * m.inv_M, Vy=v.Vy + g[1] * m.inv_M, W=v.W + g[2] * m.inv_I)


def solve_ellipse(v: Vel, acc, caps, m: Mass, newton_steps: int):
    acc = dict(acc)
    g = acc["g"]
    vx, vy, w = v.Vx - g[0] * m.inv_M, v.Vy - g[1] * m.inv_M, v.W - g[2] * m.inv_I
    px, py, pt = ellipse_impulse(vx, vy, w, m.inv_M, m.inv_I, caps[0], caps[1], newton_steps)
    acc["g"] = jnp.stack([px, py, pt])
    return v._replace(Vx=vx + px * m.inv_M, Vy=vy + py * m.inv_M, W=w + pt * m.inv_I), acc


# --- the reference: friction distributed over footprint points -------------


def grid(params, nx: int, ny: int):
    """Footprint points in the object frame: (gx, gy), each (K, *B) or (K,)."""
    ix = (jnp.arange(nx, dtype=jnp.float32) + 0.5) / nx - 0.5
    iy = (jnp.arange(ny, dtype=jnp.float32) + 0.5) / ny - 0.5
    ux = jnp.repeat(ix, ny)
    uy = jnp.tile(iy, nx)
    L, W = jnp.asarray(params.obj_length), jnp.asarray(params.obj_width)
    return ux.reshape((-1,) + (1,) * L.ndim) * L, uy.reshape((-1,) + (1,) * W.ndim) * W


class Points:
    """Per-substep geometry of the point model (world-frame arms, 2x2 inverse
    point masses), built by :func:`prepare_points`."""

    def __init__(self, ax, ay, i11, i12, i22, cap, co, so, per_point=False):
        self.ax, self.ay, self.i11, self.i12, self.i22, self.cap, self.co, self.so = ax, ay, i11, i12, i22, cap, co, so
        self.per_point = per_point  # cap (K, ...): each point its own share of the load


def prepare_points(co, so, params, m: Mass, h, nx: int, ny: int, shape=None) -> Points:
    """The point model's geometry for this substep: the cuboid's
    ``nx x ny`` grid with equal shares, or a ``shape``'s footprint points
    with their shares of the load (:attr:`jaxtransport.world.shapes.Shape.points`)."""
    if shape is not None:
        x, y, w = shape.points
        pad = (1,) * co.ndim
        gx = jnp.asarray(x, jnp.float32).reshape((-1,) + pad)
        gy = jnp.asarray(y, jnp.float32).reshape((-1,) + pad)
        share = jnp.asarray(w, jnp.float32).reshape((-1,) + pad)
    else:
        gx, gy = grid(params, nx, ny)  # (K,) or (K, *B) with per-trial sizes
        pad = (1,) * (co.ndim - (gx.ndim - 1))
        gx, gy = gx.reshape(gx.shape[:1] + pad + gx.shape[1:]), gy.reshape(gy.shape[:1] + pad + gy.shape[1:])
    ax, ay = co * gx - so * gy, so * gx + co * gy  # (K, *B)
    # point velocity = V + W perp(a), perp(a) = (-ay, ax); K = I/M + perp(a) perp(a)^T / I
    k11 = m.inv_M + ay * ay * m.inv_I
    k22 = m.inv_M + ax * ax * m.inv_I
    k12 = -ax * ay * m.inv_I
    det = k11 * k22 - k12 * k12
    if shape is not None:
        cap = params.mu_object * params.obj_mass * params.gravity * h * share
        return Points(ax, ay, k22 / det, -k12 / det, k11 / det, cap, co, so, per_point=True)
    cap = params.mu_object * params.obj_mass * params.gravity * h / (nx * ny)
    return Points(ax, ay, k22 / det, -k12 / det, k11 / det, cap, co, so)


def warm_points(v: Vel, acc, c: Points, m: Mass) -> Vel:
    lx, ly = acc["gx"], acc["gy"]  # object frame
    px, py = c.co * lx - c.so * ly, c.so * lx + c.co * ly
    return v._replace(
        Vx=v.Vx + lead_sum(px) * m.inv_M,
        Vy=v.Vy + lead_sum(py) * m.inv_M,
        W=v.W + lead_sum(c.ax * py - c.ay * px) * m.inv_I,
    )


def solve_points(v: Vel, acc, c: Points, m: Mass, sweeps: int):
    """Projected Gauss-Seidel over the points, in sequence (a ``fori_loop``
    over them, so XLA does not copy the dependent chain into every consumer)."""
    acc = dict(acc)
    k = c.ax.shape[0]
    lx, ly = acc["gx"], acc["gy"]
    px = c.co * lx - c.so * ly  # world frame
    py = c.so * lx + c.co * ly

    def point(i, carry):
        Vx, Vy, W, px, py = carry
        ax, ay = c.ax[i], c.ay[i]
        vkx, vky = Vx - W * ay, Vy + W * ax
        ox, oy = px[i], py[i]
        nx_ = ox - (c.i11[i] * vkx + c.i12[i] * vky)
        ny_ = oy - (c.i12[i] * vkx + c.i22[i] * vky)
        norm = jnp.sqrt(nx_ * nx_ + ny_ * ny_ + 1e-30)
        f = jnp.minimum(1.0, (c.cap[i] if c.per_point else c.cap) / norm)
        nx_, ny_ = nx_ * f, ny_ * f
        dx, dy = nx_ - ox, ny_ - oy
        Vx, Vy = Vx + dx * m.inv_M, Vy + dy * m.inv_M
        W = W + (ax * dy - ay * dx) * m.inv_I
        return Vx, Vy, W, px.at[i].set(nx_), py.at[i].set(ny_)

    carry = (v.Vx, v.Vy, v.W, px, py)
    for _ in range(sweeps):
        carry = jax.lax.fori_loop(0, k, point, carry)
    Vx, Vy, W, px, py = carry
    acc["gx"] = c.co * px + c.so * py  # back to the object frame
    acc["gy"] = -c.so * px + c.co * py
    return v._replace(Vx=Vx, Vy=Vy, W=W), acc
