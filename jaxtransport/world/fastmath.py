"""Vectorised sine, cosine and arctangent for the hot path.

XLA:CPU evaluates ``jnp.sin``, ``jnp.cos`` and ``jnp.arctan2`` element by
element through libm (measured on the 2-core CPU: 4-5 ns per cosine, 21 ns
per arctan2, against 0.25 ns for a fused multiply-add over a batch-minor
array), and it recomputes them in every fusion that reads them (16 copies of
the robots' heading cosine in one substep). These are polynomials written
with jax.numpy, which XLA fuses and vectorises like any other arithmetic:

* :func:`sincos`: Cody-Waite reduction to [-pi/4, pi/4] with a three-part
  pi/4 and the Cephes ``sinf``/``cosf`` minimax polynomials: within 2e-7 of
  float64 for |x| < 8192 rad (tests/world/test_geometry.py);
* :func:`atan2`: octant reduction and Abramowitz & Stegun 4.4.49 (error
  < 2e-8 on [0, 1]): within 1e-6 rad of float64.

:func:`lead_sum` and :func:`fold` reduce a short static axis as written-out
elementwise ops: XLA:CPU runs a reduce over a short leading axis of a
batch-minor array ~10x slower than the same adds fused (CTRNN step: 1,187 vs
116 ns per env-step, 4 robots, 3,000 trials).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

_DP1, _DP2, _DP3 = 0.78515625, 2.4187564849853515625e-4, 3.77489497744594108e-8
_ATAN = (0.9999993329, -0.3332985605, 0.1994653599, -0.1390853351, 0.0964200441, -0.0559098861, 0.0218612288,
         -0.0040540580)


def sincos(x):
    """(sin x, cos x) for float32 arrays."""
    ax = jnp.abs(x)
    j = jnp.floor(ax * (4.0 / math.pi)).astype(jnp.int32)
    j = j + (j & 1)
    y = j.astype(jnp.float32)
    r = ((ax - y * _DP1) - y * _DP2) - y * _DP3
    z = r * r
    ps = ((-1.9515295891e-4 * z + 8.3321608736e-3) * z - 1.6666654611e-1) * z * r + r
    pc = ((2.443315711809948e-5 * z - 1.388731625493765e-3) * z + 4.166664568298827e-2) * z * z - 0.5 * z + 1.0
    q = (j >> 1) & 3
    odd = (q & 1) == 1
    s = jnp.where(odd, pc, ps)
    c = jnp.where(odd, ps, pc)
    s = jnp.where(q >= 2, -s, s)
    c = jnp.where((q == 1) | (q == 2), -c, c)
    return jnp.where(x < 0, -s, s), c


def atan2(y, x):
    """arctan2(y, x) in (-pi, pi] for float32 arrays (0 at the origin)."""
    ay, ax = jnp.abs(y), jnp.abs(x)
    mx = jnp.maximum(ax, ay)
    a = jnp.minimum(ax, ay) / jnp.where(mx > 0, mx, 1.0)
    s = a * a
    p = _ATAN[-1]
    for c in _ATAN[-2::-1]:
        p = p * s + c
    r = p * a
    r = jnp.where(ay > ax, 0.5 * math.pi - r, r)
    r = jnp.where(x < 0, math.pi - r, r)
    return jnp.where(y < 0, -r, r)


def fold(x, op, axis: int = 0):
    """Reduce the static ``axis`` of ``x`` with the binary ``op``, written out."""
    parts = [jnp.take(x, i, axis) for i in range(x.shape[axis])]
    out = parts[0]
    for q in parts[1:]:
        out = op(out, q)
    return out


def lead_sum(x, axes: int = 1):
    """Sum over the first ``axes`` axes of ``x``, written out."""
    for _ in range(axes):
        x = fold(x, jnp.add, 0)
    return x
