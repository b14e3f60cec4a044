"""struct.py: the frozen pytree dataclass and the tree stacking helpers."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.struct import concat_trees, pytree_dataclass, stack_trees


@pytree_dataclass
class Pair:
    a: jnp.ndarray
    b: jnp.ndarray


def test_pytree_dataclass_is_frozen_flattens_and_replaces():
    p = Pair(jnp.ones(2), jnp.zeros(()))
    leaves, tree = jax.tree_util.tree_flatten(p)
    assert len(leaves) == 2
    back = jax.tree_util.tree_unflatten(tree, leaves)
    assert isinstance(back, Pair) and back.a is p.a and back.b is p.b
    q = p.replace(b=jnp.float32(3.0))
    assert float(q.b) == 3.0 and float(p.b) == 0.0  # a copy, the original unchanged
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.a = jnp.zeros(2)
    # every field is data: a jitted function maps over both
    doubled = jax.jit(lambda x: jax.tree_util.tree_map(lambda v: 2 * v, x))(q)
    np.testing.assert_array_equal(doubled.a, [2.0, 2.0])
    np.testing.assert_array_equal(doubled.b, 6.0)


def test_stack_and_concat_trees():
    p, q = Pair(jnp.ones(2), jnp.float32(1.0)), Pair(jnp.zeros(2), jnp.float32(2.0))
    s = stack_trees([p, q])
    assert s.a.shape == (2, 2) and s.b.shape == (2,)
    np.testing.assert_array_equal(s.b, [1.0, 2.0])
    c = concat_trees([s, s])
    assert c.a.shape == (4, 2)
    np.testing.assert_array_equal(c.b, [1.0, 2.0, 1.0, 2.0])
