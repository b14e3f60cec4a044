"""Evolutionary algorithms behind one small interface (as evosax's
``Strategy``): ``init`` / ``ask`` / ``tell`` over a state pytree.

A :class:`Strategy` is a hashable bundle of pure functions; the generation
program (``engine.generation_step``) calls ``ask`` for the genotypes to
evaluate and ``tell`` with their fitness, vmapped over runs and jitted, and
the run directory saves the state's leaves (``state_0``, ``state_1``, ...)
whatever the strategy. Its rates (the EvoConfig fields in ``rate_fields``)
enter the compiled program as traced inputs, so another rate reuses it.

The paper's GA and the OpenAI-ES are registered here. Adding a strategy is
one module that builds a :class:`Strategy` and one :func:`register` call
(``tests/evolution/test_strategy.py`` adds a random search that way).
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax.numpy as jnp

from jaxtransport import parallel
from jaxtransport.config import ConfigError
from jaxtransport.evolution import es
from jaxtransport.evolution.ga import GAParams, next_generation


class Strategy(NamedTuple):
    """An evolutionary algorithm over (P, 165) genotypes in [0, 1].

    * ``init(cfg, population) -> state``: one run's state from a random
      starting population (P, 165);
    * ``ask(key, state, cfg, rates) -> genotypes (P, 165)``;
    * ``tell(key, state, fitness, cfg, rates) -> state`` (``key``: the one
      ``ask`` got);
    * ``validate(cfg)``: refuse a config it cannot run (ConfigError);
    * ``rate_fields``: the EvoConfig fields it reads from ``rates`` (traced);
    * ``own_fields``: EvoConfig fields only it takes (refused with others);
    * ``reads``: every EvoConfig field of its own that it reads (the CLI
      refuses their flags under another strategy: ``--elite`` with the ES);
    * ``has_population``: its state is the population itself (GA), so it can
      start from saved populations and exchange migrants.
    """

    name: str
    init: Callable[[Any, jnp.ndarray], Any]
    ask: Callable
    tell: Callable
    validate: Callable[[Any], None] = lambda cfg: None
    rate_fields: tuple[str, ...] = ()
    own_fields: tuple[str, ...] = ()
    reads: tuple[str, ...] = ()
    has_population: bool = False


# --- the paper's GA ----------------------------------------------------------


def _ga_params(cfg, rates: dict) -> GAParams:
    return GAParams(cfg.n_elite, cfg.n_parents, rates["crossover"], rates["mutation_rate"], rates["mutation_sigma"])


def _ga_validate(cfg) -> None:
    if not 0 <= cfg.n_elite < cfg.population:
        raise ConfigError(f"n_elite must be in [0, population), got {cfg.n_elite}")
    if not 1 <= cfg.n_parents <= cfg.population:
        raise ConfigError(f"n_parents must be in [1, population], got {cfg.n_parents}")


GA = Strategy(
    name="ga",
    init=lambda cfg, pop: pop,
    ask=lambda key, state, cfg, rates: state,
    tell=lambda key, state, fitness, cfg, rates: next_generation(key, state, fitness, _ga_params(cfg, rates)),
    validate=_ga_validate,
    rate_fields=("crossover", "mutation_rate", "mutation_sigma"),
    reads=("n_elite", "n_parents", "crossover", "mutation_rate", "mutation_sigma"),
    has_population=True,
)


# --- OpenAI-ES with an optax optimiser ------------------------------------------------


def _es_params(cfg, rates: dict) -> es.ESParams:
    return es.ESParams(rates["es_sigma"], rates["es_learning_rate"], rates["es_weight_decay"], cfg.es_optimizer)


def _es_ask(key, state, cfg, rates):
    pop = es.ask(key, state, cfg.population, _es_params(cfg, rates))
    # one run on several devices: split its genotypes as the GA's are
    return pop if parallel.splits(cfg.runs) else parallel.constrain(pop, 0)


def _es_validate(cfg) -> None:
    if cfg.population % 2:
        raise ConfigError(f"openai-es samples antithetic pairs: population must be even, got {cfg.population}")
    if not cfg.es_sigma > 0 or not cfg.es_learning_rate > 0 or cfg.es_weight_decay < 0:
        raise ConfigError("es_sigma and es_learning_rate must be > 0 and es_weight_decay >= 0")
    if cfg.es_optimizer not in es.OPTIMIZERS:
        raise ConfigError(f"unknown es_optimizer {cfg.es_optimizer!r}; choose from {', '.join(es.OPTIMIZERS)}")


OPENAI_ES = Strategy(
    name="openai-es",
    # the mean starts at the first genotype of the random population
    init=lambda cfg, pop: es.init(pop[0], cfg.es()),
    ask=_es_ask,
    tell=lambda key, state, fitness, cfg, rates: es.tell(key, state, fitness, _es_params(cfg, rates)),
    validate=_es_validate,
    rate_fields=("es_sigma", "es_learning_rate", "es_weight_decay"),
    own_fields=("es_sigma", "es_learning_rate", "es_weight_decay", "es_optimizer"),
    reads=("es_sigma", "es_learning_rate", "es_weight_decay", "es_optimizer"),
)


#: the registered strategies, by the name ``EvoConfig.algorithm`` / ``--algorithm`` gives
STRATEGIES: dict[str, Strategy] = {}


def register(strategy: Strategy) -> Strategy:
    """Make ``strategy`` available as ``EvoConfig(algorithm=strategy.name)``."""
    if not isinstance(strategy, Strategy):
        raise TypeError(f"expected a Strategy, got {type(strategy).__name__}")
    STRATEGIES[strategy.name] = strategy
    return strategy


def get(name: str) -> Strategy:
    """The registered strategy ``name`` (ConfigError if there is none)."""
    if name not in STRATEGIES:
        raise ConfigError(f"unknown algorithm {name!r}; choose from {', '.join(STRATEGIES)}")
    return STRATEGIES[name]


def rate_fields() -> tuple[str, ...]:
    """Every registered strategy's traced rates, in registration order (the
    generation program's ``rates`` input)."""
    out: list[str] = []
    for s in STRATEGIES.values():
        out += [f for f in s.rate_fields if f not in out]
    return tuple(out)


register(GA)
register(OPENAI_ES)
