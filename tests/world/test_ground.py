"""The ellipsoidal limit surface: hand-computed stick and slip, maximal
dissipation, the thresholds it is tuned to, and its Newton solve."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.config import GROUND_TORQUE, SimConfig, default_params
from jaxtransport.world.ground import ellipse_impulse, limits


M, I = 0.6, 0.6 * (0.30**2 + 0.06**2) / 12
A, B = 0.02, 0.02 * 0.15 * GROUND_TORQUE  # N s, N m s


def _imp(vx, vy, w, steps=3):
    f = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    return [float(x) for x in ellipse_impulse(f(vx), f(vy), f(w), f(1 / M), f(1 / I), f(A), f(B), steps)]


def test_stick_stops_the_object_exactly():
    px, py, pt = _imp(0.01, -0.02, 0.05)  # stopping impulse (0.006, 0.012, ...) lies inside the set
    assert (px, py) == pytest.approx((-M * 0.01, M * 0.02), rel=1e-6)
    assert pt == pytest.approx(-I * 0.05, rel=1e-6)


def test_pure_slip_is_capped_coulomb():
    px, py, pt = _imp(0.3, -0.4, 0.0)  # |M v| = 0.3 > A: slides, impulse A against the motion
    assert (px, py, pt) == pytest.approx((-A * 0.6, A * 0.8, 0.0), abs=1e-7)
    px, py, pt = _imp(0.0, 0.0, 20.0)  # pure spin: torque impulse capped at B
    assert (px, py, pt) == pytest.approx((0.0, 0.0, -B), abs=1e-9)


@pytest.mark.parametrize("v", [(0.2, 0.05, 3.0), (-0.05, 0.1, -8.0), (0.4, 0.0, 1.0)])
def test_slip_lies_on_the_surface_and_dissipates_maximally(v):
    px, py, pt = _imp(*v)
    assert (px * px + py * py) / A**2 + pt * pt / B**2 == pytest.approx(1.0, abs=2e-6)
    after = np.array([v[0] + px / M, v[1] + py / M, v[2] + pt / I])
    normal = np.array([px / A**2, py / A**2, pt / B**2])  # outward normal of the set at P
    cos = after @ normal / (np.linalg.norm(after) * np.linalg.norm(normal))
    assert cos == pytest.approx(-1.0, abs=1e-5)  # velocity left opposite to the normal


def test_newton_converges_to_float32_rounding():
    rng = np.random.default_rng(0)
    for _ in range(50):
        v = rng.normal(size=3) * (0.1, 0.1, 5.0)
        a, b = _imp(*v, steps=3), _imp(*v, steps=8)
        np.testing.assert_allclose(a, b, atol=1e-7 * A / min(A, 1))


def test_thresholds_of_a_thin_bar():
    """A steady perpendicular force f at distance a from the centre sticks
    while (f/F)^2 + (f a / T)^2 <= 1: at the centre f* = mu m g, at the end of
    the bar f* = (sqrt 2 - 1) mu m g, as distributed friction gives."""
    p = default_params(obj_length=0.4, obj_mass=0.4)
    h = float(p.dt) / SimConfig().substeps
    a_cap, t_cap = (float(x) for x in limits(p, h))
    mg = float(p.mu_object * p.obj_mass * p.gravity)
    assert a_cap / h == pytest.approx(mg, rel=1e-6)
    end = 1.0 / math.sqrt(1.0 / a_cap**2 + (0.2 / t_cap) ** 2) / h
    assert end / mg == pytest.approx(math.sqrt(2) - 1, rel=1e-6)
