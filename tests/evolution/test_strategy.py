"""The Strategy protocol: the GA and the OpenAI-ES are registered
strategies, and a new one is one Strategy and one register() call (here a
random search, which the whole pipeline then runs: a run directory, a
checkpoint of its state's leaves, a resume to the same bits)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.config import ConfigError
from jaxtransport.evolution import strategy
from jaxtransport.evolution.engine import EvoConfig
from jaxtransport.io.driver import evolve
from jaxtransport.io.rundir import load_checkpoint, load_stats


def _rs_tell(key, state, fitness, cfg, rates):
    """Keep the best genotype seen so far (and its fitness)."""
    pop = _rs_ask(key, state, cfg, rates)
    i = jnp.argmax(fitness)
    better = fitness[i] > state["fitness"]
    return {"best": jnp.where(better, pop[i], state["best"]), "fitness": jnp.maximum(fitness[i], state["fitness"])}


def _rs_ask(key, state, cfg, rates):
    """The best so far, and mutants of it with std ``mutation_sigma``."""
    noise = rates["mutation_sigma"] * jax.random.normal(key, (cfg.population - 1, state["best"].shape[0]))
    return jnp.concatenate([state["best"][None], jnp.clip(state["best"] + noise, 0.0, 1.0)])


RANDOM_SEARCH = strategy.Strategy(
    name="random-search",
    init=lambda cfg, pop: {"best": pop[0], "fitness": jnp.float32(-jnp.inf)},
    ask=_rs_ask,
    tell=_rs_tell,
    rate_fields=("mutation_sigma",),
)


def test_builtin_strategies_are_registered():
    assert {"ga", "openai-es"} <= set(strategy.STRATEGIES)
    assert strategy.get("ga").has_population and not strategy.get("openai-es").has_population
    assert strategy.rate_fields()[:3] == ("crossover", "mutation_rate", "mutation_sigma")
    with pytest.raises(ConfigError, match="unknown algorithm 'nope'; choose from ga, openai-es"):
        EvoConfig(algorithm="nope").validate()
    with pytest.raises(ConfigError, match="only openai-es takes es_sigma; algorithm ga does not"):
        EvoConfig(es_sigma=0.1).validate()
    with pytest.raises(ConfigError, match="population must be even"):
        EvoConfig(algorithm="openai-es", population=9).validate()
    with pytest.raises(ConfigError, match="n_elite must be in"):
        EvoConfig(n_elite=100).validate()


def test_a_new_strategy_is_one_register_call(tmp_path, monkeypatch):
    monkeypatch.setitem(strategy.STRATEGIES, RANDOM_SEARCH.name, RANDOM_SEARCH)
    cfg = EvoConfig(runs=2, generations=3, population=6, trials=2, steps=15, n_elite=1, n_parents=3,
                    algorithm="random-search", checkpoint_every=1).validate()
    with pytest.raises(ConfigError, match="random-search has no population"):
        cfg.replace(init_from="somewhere").validate()
    whole, parts = str(tmp_path / "whole"), str(tmp_path / "parts")
    evolve(whole, cfg, progress=False, log=lambda m: None)
    evolve(parts, cfg.replace(generations=2), progress=False, log=lambda m: None)
    evolve(parts, cfg, resume=True, progress=False, log=lambda m: None)
    a, b = load_stats(whole, components=True), load_stats(parts, components=True)
    assert a.shape == (2, 3, 9) and np.array_equal(a, b)  # resumed to the same bits
    best = a[:, :, 0]  # each generation's best fitness (on that generation's trials)
    st = load_checkpoint(whole, cfg)  # the state's leaves, like every strategy's
    z = np.load(f"{whole}/checkpoint.npz")
    assert {"state_0", "state_1"} <= set(z.files) and "pops" not in z.files
    assert st.state["best"].shape == (2, 165)
    # its state is what its tell kept: the highest generation best so far
    np.testing.assert_allclose(np.asarray(st.state["fitness"]), best.max(axis=1), rtol=1e-6)


def test_old_ga_checkpoints_still_load(tmp_path):
    """A GA checkpoint of 0.8 named its populations ``pops``; it loads as the
    state of today's GA."""
    cfg = EvoConfig(runs=1, generations=2, population=6, trials=2, steps=15, n_elite=1, n_parents=3,
                    checkpoint_every=1).validate()
    d = str(tmp_path / "run")
    evolve(d, cfg, progress=False, log=lambda m: None)
    z = dict(np.load(f"{d}/checkpoint.npz"))
    pops = z.pop("state_0")
    np.savez(f"{d}/checkpoint.npz", pops=pops, **z)
    assert np.array_equal(load_checkpoint(d, cfg).pops, pops)


def test_every_config_field_has_one_tier():
    """EvoConfig's fields are static, traced or host-only in one place: a
    traced or host field leaves the compiled program's key as it is, a static
    one changes it."""
    import dataclasses

    from jaxtransport.evolution import engine

    tiers = {f.name: engine.field_tier(f.name) for f in dataclasses.fields(EvoConfig)}
    assert tiers["seed"] == tiers["mutation_rate"] == tiers["es_sigma"] == tiers["world"] == "traced"
    assert tiers["generations"] == tiers["hooks"] == "host"
    assert tiers["population"] == tiers["trials"] == tiers["algorithm"] == tiers["objective"] == "static"
    # no campaign-specific field outside the objective and the hooks
    assert not set(tiers) & {"trial_set", "fitness_worst", "table1_trials", "init_from", "migrate_every", "keep_every"}
    base = EvoConfig()
    changed = {"seed": 3, "mutation_rate": 0.2, "obj_mass": 0.7, "world": (("mu_contact", 0.35),),
               "generations": 99, "checkpoint_every": 7, "init_from": "x"}
    for name, value in changed.items():
        assert engine.program_config(base.replace(**{name: value})) == engine.program_config(base), name
    for name, value in {"population": 50, "trials": 6, "steps": 100, "n_robots": 5, "table1_trials": 2,
                        "fitness_worst": 0.5}.items():
        assert engine.program_config(base.replace(**{name: value})) != engine.program_config(base), name
    with pytest.raises(ConfigError, match="no field 'nope'"):
        engine.field_tier("nope")
