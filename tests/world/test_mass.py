"""world/mass.py: mass properties by hand, the projected accumulated
impulse, and impulses on the object summed into force and torque."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.config import default_params
from jaxtransport.world.mass import Vel, clamp_acc, mass, push_object


def test_mass_properties_by_hand():
    m = mass(default_params(obj_mass=0.6, obj_length=0.3))
    assert float(m.inv_m) == pytest.approx(1 / 0.15)
    assert float(m.inv_i) == pytest.approx(1 / (0.5 * 0.15 * 0.037**2), rel=1e-6)  # a uniform disc
    assert float(m.inv_I) == pytest.approx(12 / (0.6 * (0.3**2 + 0.06**2)), rel=1e-6)  # a uniform cuboid


def test_clamp_acc_projects_the_accumulated_impulse():
    new, d = clamp_acc(jnp.array([0.5, 0.5, 0.5]), jnp.array([1.0, -1.0, 0.2]), 0.0, 0.8)
    np.testing.assert_allclose(new, [0.8, 0.0, 0.7])
    np.testing.assert_allclose(d, [0.3, -0.5, 0.2], atol=1e-7)


def test_push_object_sums_impulses_and_their_torque():
    m = mass(default_params())
    v = Vel(*(jnp.zeros(()) for _ in range(6)))
    # two robots (leading axis) push +x at arms y = +-0.1: no torque; one at y = 0.1 alone turns it
    out = push_object(v, jnp.array([0.01, 0.01]), jnp.zeros(2), jnp.zeros(2), jnp.array([0.1, -0.1]), m)
    assert float(out.Vx) == pytest.approx(0.02 * float(m.inv_M)) and float(out.W) == pytest.approx(0.0, abs=1e-9)
    one = push_object(v, jnp.array([0.01]), jnp.zeros(1), jnp.zeros(1), jnp.array([0.1]), m)
    assert float(one.W) == pytest.approx(-0.1 * 0.01 * float(m.inv_I), rel=1e-6)  # tau = x py - y px
