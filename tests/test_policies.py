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


def test_controllers_by_name_and_their_gene_counts():
    import pytest

    from jaxtransport.config import ConfigError

    assert policies.controller() is policies.CTRNN and policies.controller("ctrnn", 6) is policies.CTRNN
    assert policies.controller("ctrnn", 3).n_genes == ctrnn.n_genes(3) == 15 * 3 + 9 + 12 + 6 + 3
    assert policies.controller("mlp").n_genes == 15 * 8 + 8 + 8 * 2 + 2 and policies.controller("linear").n_genes == 32
    assert policies.controller("mlp") is policies.controller("mlp", 8)  # one object: one compiled program
    for name, hidden, message in (("rnn", None, "unknown controller"), ("mlp", 0, "--hidden must be >= 1"),
                                  ("linear", 2, "no hidden units"), ("json:dumps", None, "not a Policy")):
        with pytest.raises(ConfigError, match=message):
            policies.controller(name, hidden)
    mine = policies.Policy("mine", policies.CONSTANT.prepare, policies.CONSTANT.init, policies.CONSTANT.act,
                           n_genes=2)
    try:
        assert policies.controller(policies.register(mine).name) is mine
    finally:
        policies.REGISTERED.pop("mine", None)
    with pytest.raises(ConfigError, match="needs its own name"):
        policies.register(mine._replace(name="mlp"))


def test_feed_forward_controllers_by_hand():
    """linear: wheels = tanh(W x + b) with genes 0.5 -> 0 and 1 -> +4."""
    lin = policies.controller("linear")
    genes = np.full(32, 0.5, np.float32)
    genes[30:] = 1.0  # the two biases: +4
    th = lin.prepare(genes, False)
    _, wheels = lin.act(th, lin.init(th, 1, (1,)), jnp.full((15, 1, 1), 0.7), None, 0.13)
    np.testing.assert_allclose(np.asarray(wheels)[:, 0, 0], [np.tanh(4.0)] * 2, rtol=1e-6)
    mlp = policies.controller("mlp", 2)
    g = jax.random.uniform(jax.random.key(0), (mlp.n_genes,))
    x = jax.random.uniform(jax.random.key(1), (15, 3, 1))
    _, got = mlp.act(mlp.prepare(g, False), None, x, None, 0.13)
    w1 = (-4 + 8 * g[:30]).reshape(15, 2)
    b1, w2, b2 = -4 + 8 * g[30:32], (-4 + 8 * g[32:36]).reshape(2, 2), -4 + 8 * g[36:38]
    want = np.tanh(np.tanh(np.asarray(x)[:, :, 0].T @ w1 + b1) @ w2 + b2)  # (3 robots, 2)
    np.testing.assert_allclose(np.asarray(got)[:, :, 0].T, want, rtol=1e-5, atol=1e-6)
