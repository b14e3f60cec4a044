"""GA operators over (population, genes) arrays."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport.evolution import ga


GA = ga.GAParams()


def test_elites_survive_unchanged_and_bounds_hold():
    pop = jax.random.uniform(jax.random.key(0), (100, 165))
    fit = jax.random.normal(jax.random.key(1), (100,))
    nxt = ga.next_generation(jax.random.key(2), pop, fit, GA)
    order = np.argsort(-np.asarray(fit), kind="stable")
    np.testing.assert_array_equal(np.asarray(nxt[:8]), np.asarray(pop)[order[:8]])
    assert nxt.shape == pop.shape
    assert float(nxt.min()) >= 0 and float(nxt.max()) <= 1


def test_parents_only_from_the_best():
    fit = jax.random.normal(jax.random.key(3), (100,))
    idx = np.asarray(ga.select_parents(jax.random.key(4), fit, 5000, 60))
    best60 = set(np.argsort(-np.asarray(fit))[:60].tolist())
    assert set(idx.tolist()) <= best60


def test_selection_frequencies_follow_shifted_fitness():
    fit = jnp.array([5.0, 4.0, 3.0, 2.0, 1.0, -10.0])
    n = 200_000
    idx = np.asarray(ga.select_parents(jax.random.key(5), fit, n, 5))
    freq = np.bincount(idx, minlength=6) / n
    w = np.array([4.0, 3.0, 2.0, 1.0, 0.0]) / 10.0  # shifted by the minimum of the 5 best
    np.testing.assert_allclose(freq[:5], w, atol=0.005)
    assert freq[5] == 0 and freq[4] == 0  # the worst of the pool has weight 0


def test_equal_fitness_gives_uniform_selection():
    idx = np.asarray(ga.select_parents(jax.random.key(6), jnp.zeros(10), 100_000, 10))
    np.testing.assert_allclose(np.bincount(idx) / 1e5, 0.1, atol=0.01)


def test_mutation_rate_and_bounds():
    x = jnp.full((2000, 165), 0.5)
    y = np.asarray(ga.mutate(jax.random.key(7), x, 0.15, 0.1))
    changed = np.mean(y != 0.5)
    assert abs(changed - 0.15) < 0.01
    z = np.asarray(ga.mutate(jax.random.key(8), jnp.ones((100, 165)), 1.0, 1.0))
    assert z.max() <= 1 and z.min() >= 0


def test_crossover_mixes_genes():
    a, b = jnp.zeros((500, 165)), jnp.ones((500, 165))
    c = np.asarray(ga.crossover(jax.random.key(9), a, b, 1.0))
    frac = c.mean(1)
    assert np.all((frac > 0.2) & (frac < 0.8))  # every child mixes both parents
    d = np.asarray(ga.crossover(jax.random.key(9), a, b, 0.3))
    crossed = np.mean(d.max(1) > 0)
    assert abs(crossed - 0.3) < 0.06


def test_migrate_on_a_ring_by_hand():
    """Run r's first m rows (its elites, best first) replace the last m rows of run r + 1."""
    pops = jnp.arange(3 * 4 * 2, dtype=jnp.float32).reshape(3, 4, 2)
    out = np.asarray(ga.migrate(pops, 1))
    p = np.asarray(pops)
    np.testing.assert_array_equal(out[:, :3], p[:, :3])  # elites and the other children stay
    np.testing.assert_array_equal(out[0, 3], p[2, 0])
    np.testing.assert_array_equal(out[1, 3], p[0, 0])
    np.testing.assert_array_equal(out[2, 3], p[1, 0])
    two = np.asarray(ga.migrate(pops, 2))
    np.testing.assert_array_equal(two[1, 2:], p[0, :2])
