"""GA operators: pure functions over a ``(population, genes)`` array.

Each generation: the ``n_elite`` best genotypes are copied unchanged; the
others are bred by fitness-proportional (roulette-wheel) selection among the
``n_parents`` best, uniform crossover of two parents with probability
``crossover``, then per-gene Gaussian mutation (probability ``mutation_rate``,
std ``mutation_sigma``), clipped to [0, 1]. Roulette needs non-negative
weights: the parents' scores are shifted by their minimum (C).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class GAParams(NamedTuple):
    n_elite: int = 8
    n_parents: int = 60
    crossover: float = 0.3
    mutation_rate: float = 0.15
    mutation_sigma: float = 0.1


def rank(fitness: jnp.ndarray) -> jnp.ndarray:
    """Indices sorting ``fitness`` (P,) from best to worst (stable)."""
    return jnp.argsort(-fitness, stable=True)


def roulette_weights(scores: jnp.ndarray) -> jnp.ndarray:
    """Selection probabilities proportional to ``scores - min(scores)``;
    uniform when all scores are equal."""
    w = scores - jnp.min(scores)
    total = jnp.sum(w)
    return jnp.where(total > 0, w / jnp.where(total > 0, total, 1.0), 1.0 / scores.shape[0])


def select_parents(key: jax.Array, fitness: jnp.ndarray, n: int, n_parents: int) -> jnp.ndarray:
    """``n`` indices drawn with replacement by roulette wheel from the
    ``n_parents`` best of ``fitness``."""
    order = rank(fitness)[:n_parents]
    p = roulette_weights(fitness[order])
    pick = jax.random.choice(key, n_parents, (n,), replace=True, p=p)
    return order[pick]


def crossover(key: jax.Array, a: jnp.ndarray, b: jnp.ndarray, rate: float) -> jnp.ndarray:
    """Uniform crossover row-wise with probability ``rate``; else the first parent."""
    k_do, k_mask = jax.random.split(key)
    do = jax.random.uniform(k_do, (a.shape[0], 1)) < rate
    mask = jax.random.bernoulli(k_mask, 0.5, a.shape)
    return jnp.where(do & mask, b, a)


def mutate(key: jax.Array, x: jnp.ndarray, rate: float, sigma: float) -> jnp.ndarray:
    """Each gene with probability ``rate`` gets N(0, sigma) noise; clipped to [0, 1]."""
    k_m, k_n = jax.random.split(key)
    hit = jax.random.uniform(k_m, x.shape) < rate
    return jnp.clip(x + jnp.where(hit, sigma * jax.random.normal(k_n, x.shape), 0.0), 0.0, 1.0)


def next_generation(key: jax.Array, pop: jnp.ndarray, fitness: jnp.ndarray, ga: GAParams) -> jnp.ndarray:
    """Breed the next population (P, genes) from ``pop`` and its ``fitness`` (P,).

    Rows 0..n_elite-1 of the result are the elites, best first, unchanged.
    """
    size = pop.shape[0]
    n_child = size - ga.n_elite
    k_a, k_b, k_x, k_m = jax.random.split(key, 4)
    elites = pop[rank(fitness)[: ga.n_elite]]
    pa = pop[select_parents(k_a, fitness, n_child, ga.n_parents)]
    pb = pop[select_parents(k_b, fitness, n_child, ga.n_parents)]
    children = mutate(k_m, crossover(k_x, pa, pb, ga.crossover), ga.mutation_rate, ga.mutation_sigma)
    return jnp.concatenate([elites, children], 0)


def migrate(pops: jnp.ndarray, migrants: int) -> jnp.ndarray:
    """Islands on a ring: the ``migrants`` best of every run's population
    (its first rows, the elites of :func:`next_generation`, best first)
    replace the last ``migrants`` rows (children) of the next run's;
    ``pops`` is (runs, P, genes) and run r receives from run r - 1 (mod runs)."""
    incoming = jnp.roll(pops[:, :migrants], 1, axis=0)
    return pops.at[:, pops.shape[1] - migrants:].set(incoming)
