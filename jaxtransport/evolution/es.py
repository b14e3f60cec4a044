"""OpenAI-ES (Salimans et al. 2017) over the same 165-gene genotype as the GA,
with an optax optimiser on the search mean: an alternative to the paper's GA
(not part of the paper; every choice here is (C)).

Each generation samples ``P`` genotypes around the mean ``mu`` with
antithetic Gaussian perturbations, ``x_i = clip(mu +/- sigma eps_i, 0, 1)``,
so the population is evaluated exactly like the GA's. The fitness values are
turned into centred ranks in [-0.5, 0.5] (invariant to the fitness scale and
robust to outliers), the search gradient is
``g = -1 / (P sigma) sum_i r_i eps_i`` (minus: optax minimises), plus
``weight_decay * mu`` when asked, and the optimiser (Adam by default) moves
``mu``, which stays in [0, 1]. Pure functions over arrays, jitted and vmapped
over runs inside the generation program like the GA.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

OPTIMIZERS = ("adam", "sgd")


class ESParams(NamedTuple):
    sigma: float = 0.05  # std of the perturbations, in gene units ([0, 1])
    learning_rate: float = 0.02
    weight_decay: float = 0.0  # pull of mu towards 0 (L2 on the gene vector)
    optimizer: str = "adam"


class ESState(NamedTuple):
    mean: jnp.ndarray  # (genes,)
    opt_state: Any  # the optax state of ``mean``


def optimizer(es: ESParams):
    import optax

    if es.optimizer == "adam":
        return optax.adam(es.learning_rate)
    if es.optimizer == "sgd":
        return optax.sgd(es.learning_rate)
    raise ValueError(f"unknown optimizer {es.optimizer!r}; choose from {', '.join(OPTIMIZERS)}")


def init(mean: jnp.ndarray, es: ESParams) -> ESState:
    """The search state around the starting genotype ``mean`` (genes,)."""
    return ESState(mean, optimizer(es).init(mean))


def centred_ranks(fitness: jnp.ndarray) -> jnp.ndarray:
    """Ranks of ``fitness`` (P,) scaled to [-0.5, 0.5], the best 0.5 (ties by position)."""
    p = fitness.shape[0]
    r = jnp.zeros(p).at[jnp.argsort(fitness, stable=True)].set(jnp.arange(p, dtype=jnp.float32))
    return r / (p - 1) - 0.5


def perturbations(key: jax.Array, population: int, genes: int) -> jnp.ndarray:
    """(P, genes) antithetic standard normal noise: rows P/2.. are minus rows 0..P/2-1."""
    half = jax.random.normal(key, (population // 2, genes))
    return jnp.concatenate([half, -half], 0)


def ask(key: jax.Array, state: ESState, population: int, es: ESParams) -> jnp.ndarray:
    """The generation's genotypes (P, genes) around ``state.mean``."""
    eps = perturbations(key, population, state.mean.shape[0])
    return jnp.clip(state.mean + es.sigma * eps, 0.0, 1.0)


def tell(key: jax.Array, state: ESState, fitness: jnp.ndarray, es: ESParams) -> ESState:
    """Move the mean along the rank-weighted perturbations of the population
    that ``ask(key, state, ...)`` sampled (the same key regenerates them)."""
    import optax

    p = fitness.shape[0]
    eps = perturbations(key, p, state.mean.shape[0])
    grad = -(centred_ranks(fitness) @ eps) / (p * es.sigma)
    grad = grad + es.weight_decay * state.mean
    updates, opt_state = optimizer(es).update(grad, state.opt_state, state.mean)
    mean = jnp.clip(optax.apply_updates(state.mean, updates), 0.0, 1.0)
    return ESState(mean, opt_state)
