"""Counter-based noise: bounds, determinism, independence from the batch."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import noise


def test_lowbias32_known_values():
    # lowbias32 (Wellons): 0 -> 0 and 1 -> 0x5cbeca17? computed here with Python ints as the reference
    def ref(x):
        x ^= x >> 16
        x = (x * 0x7FEB352D) & 0xFFFFFFFF
        x ^= x >> 15
        x = (x * 0x846CA68B) & 0xFFFFFFFF
        return x ^ (x >> 16)

    xs = np.array([0, 1, 2, 12345, 0xDEADBEEF, 0xFFFFFFFF], np.uint32)
    got = np.asarray(noise.lowbias32(jnp.asarray(xs)))
    assert got.tolist() == [ref(int(x)) for x in xs]


def test_uniform_bounds_moments_and_determinism():
    seeds = noise.trial_seeds(jax.random.split(jax.random.key(0), 1000))
    assert seeds.shape == (2, 1000) and seeds.dtype == jnp.uint32
    u = np.asarray(noise.uniform(seeds, 7, (19, 4)))
    assert u.shape == (19, 4, 1000)
    assert u.min() >= -1.0 and u.max() < 1.0
    assert abs(u.mean()) < 0.01 and abs(u.var() - 1 / 3) < 0.01
    assert np.array_equal(u, np.asarray(noise.uniform(seeds, 7, (19, 4))))  # same seed, same bits
    v = np.asarray(noise.uniform(seeds, 8, (19, 4)))
    assert np.mean(u == v) < 1e-3  # another step, other numbers
    # no correlation between consecutive steps or neighbouring slots
    assert abs(np.corrcoef(u.ravel(), v.ravel())[0, 1]) < 0.01
    assert abs(np.corrcoef(u[0].ravel(), u[1].ravel())[0, 1]) < 0.02


def test_a_trials_numbers_do_not_depend_on_its_batch():
    keys = jax.random.split(jax.random.key(3), 64)
    seeds = noise.trial_seeds(keys)
    whole = np.asarray(noise.uniform(seeds, 5, (3, 2)))
    alone = np.asarray(noise.uniform(noise.trial_seeds(keys[10:11]), 5, (3, 2)))
    assert np.array_equal(whole[..., 10:11], alone)
    # a leading batch axis (runs vmapped above) changes nothing either
    nested = np.asarray(jax.vmap(lambda s: noise.uniform(s, 5, (3, 2)))(seeds.reshape(2, 8, 8).swapaxes(0, 1)))
    np.testing.assert_array_equal(nested.transpose(1, 2, 0, 3).reshape(3, 2, 64), whole)
