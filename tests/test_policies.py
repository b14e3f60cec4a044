"""policies.py: the Policy protocol and the built-in controllers (CTRNN, constant, random)."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import ctrnn, policies


def test_registry_names_every_builtin_policy():
    assert set(policies.POLICIES) == {"ctrnn", "constant", "random"}
    assert policies.POLICIES["random"].n_random == 2 and policies.CTRNN.n_random == 0


def test_constant_policy_drives_its_wheels_everywhere():
    th = policies.CONSTANT.prepare(jnp.array([0.5, -0.25]), False)
    state = policies.CONSTANT.init(th, 3, (4,))
    _, wheels = policies.CONSTANT.act(th, state, jnp.zeros((15, 3, 4)), None, 0.13)
    assert wheels.shape == (2, 3, 4)
    np.testing.assert_allclose(wheels[0], 0.5)
    np.testing.assert_allclose(wheels[1], -0.25)


def test_random_policy_uses_its_own_numbers():
    th = policies.RANDOM.prepare(jnp.zeros(2), False)
    rand = jax.random.uniform(jax.random.key(0), (2, 3, 4), minval=-1.0, maxval=1.0)
    _, wheels = policies.RANDOM.act(th, policies.RANDOM.init(th, 3, (4,)), jnp.zeros((15, 3, 4)), rand, 0.13)
    assert wheels.shape == (2, 3, 4) and float(jnp.max(jnp.abs(wheels))) <= 1.0
    np.testing.assert_array_equal(wheels, rand)  # the numbers drawn for it, as they are


def test_ctrnn_policy_is_the_network_with_wheels_in_range():
    genes = jax.random.uniform(jax.random.key(1), (ctrnn.N_GENES,))
    th = policies.CTRNN.prepare(genes, False)
    y = policies.CTRNN.init(th, 2, (5,))
    inputs = jax.random.uniform(jax.random.key(2), (15, 2, 5))
    y2, wheels = policies.CTRNN.act(th, y, inputs, None, 0.13)
    assert wheels.shape == (2, 2, 5) and float(jnp.max(jnp.abs(wheels))) <= 1.0
    assert jax.tree_util.tree_structure(y2) == jax.tree_util.tree_structure(y)  # the state keeps its shape
