"""world/fastmath.py: the polynomial sine, cosine and arctangent against
float64, and the written-out reductions against jnp's."""

import math

import jax.numpy as jnp
import numpy as np

from jaxtransport.world import fastmath as F


def test_sincos_within_2e7_of_float64():
    x = np.concatenate([np.linspace(-8192, 8192, 20001), np.linspace(-7, 7, 5001),
                        [0.0, math.pi / 4, -math.pi / 2, math.pi, 3 * math.pi / 4]]).astype(np.float32)
    s, c = (np.asarray(v, np.float64) for v in F.sincos(jnp.asarray(x)))
    x64 = x.astype(np.float64)
    assert np.max(np.abs(s - np.sin(x64))) < 2e-7
    assert np.max(np.abs(c - np.cos(x64))) < 2e-7


def test_atan2_within_1e6_rad_in_every_quadrant():
    rng = np.random.default_rng(0)
    y, x = (rng.normal(size=20000) * 10 ** rng.uniform(-3, 3, 20000)).astype(np.float32), \
        (rng.normal(size=20000) * 10 ** rng.uniform(-3, 3, 20000)).astype(np.float32)
    got = np.asarray(F.atan2(jnp.asarray(y), jnp.asarray(x)), np.float64)
    assert np.max(np.abs(got - np.arctan2(y.astype(np.float64), x.astype(np.float64)))) < 1e-6
    axes = np.asarray(F.atan2(jnp.array([0.0, 1.0, 0.0, -1.0, 0.0]), jnp.array([1.0, 0.0, -1.0, 0.0, 0.0])))
    np.testing.assert_allclose(axes, [0.0, math.pi / 2, math.pi, -math.pi / 2, 0.0], atol=1e-6)


def test_written_out_reductions_equal_jnp():
    x = jnp.arange(24, dtype=jnp.float32).reshape(4, 3, 2)
    np.testing.assert_array_equal(F.lead_sum(x), jnp.sum(x, 0))
    np.testing.assert_array_equal(F.lead_sum(x, 2), jnp.sum(x, (0, 1)))
    np.testing.assert_array_equal(F.fold(x, jnp.maximum, 1), jnp.max(x, 1))
