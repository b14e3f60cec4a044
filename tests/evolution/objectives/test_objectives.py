"""evolution/objectives/__init__.py: the Objective (trial set, aggregate,
bonus terms), its config.json form, the flat names of its built-in parts,
and a part registered from outside the package."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.config import ConfigError
from jaxtransport.evolution import contrast
from jaxtransport.evolution import engine as E
from jaxtransport.evolution import objectives as O
from jaxtransport.io.controllers import evolution_deviations


def test_the_paper_objective_is_the_default():
    o = O.Objective()
    assert isinstance(o.trials, O.PaperTrials) and isinstance(o.aggregate, O.Mean) and o.bonuses == ()
    assert o.legacy() == O.LEGACY_FIELDS and o.stats_columns() == ()
    assert evolution_deviations(E.PRESETS["paper"].replace(objective=o).to_json()) == []
    cfg = E.EvoConfig(trials=12, steps=900)
    assert o.env_steps(cfg) == 12 * 900


def test_flat_names_build_the_parts_and_round_trip():
    o = O.from_legacy(dict(trial_set="mixed", paper_trials=4, paper_groups=[4, 6], fitness_worst=0.75,
                           table1_trials=8, table1_cap=0.5))
    assert o.trials == O.MixedTrials(4, (4, 6), ()) and o.aggregate == O.WorstTrials(0.75, 0.0)
    assert o.bonuses == (O.Table1Contrast(8, 0.5, 0.0, 0.5),)
    assert o.stats_columns() == ("best_table1", "mean_table1")
    assert O.Objective.from_json(json.loads(json.dumps(o.to_json()))) == o
    assert O.from_legacy(o.legacy()) == o
    lines = evolution_deviations(E.PRESETS["paper"].replace(objective=o).to_json())
    assert "table1_cap = 0.5" in lines and "paper_groups = [4, 6]" in lines
    cfg = E.EvoConfig(trials=12, steps=900)
    assert o.env_steps(cfg) == 12 * 900 + 2 * 8 * contrast.STEPS_60S  # the single-robot trials, 60 s each
    hash(o)  # static: part of the compiled program's key


@pytest.mark.parametrize("flat, message", [
    (dict(trial_set="paper", group_sizes=(3,)), "group_sizes apply to trial_set fig2a or mixed only"),
    (dict(trial_set="fig2a", paper_trials=2), "paper_trials applies to trial_set mixed only"),
    (dict(trial_set="grid"), "unknown trial_set 'grid'"),
    (dict(fitness_mean_share=0.2), "needs fitness_worst < 1"),
    (dict(table1_gate=1.0), "needs table1_trials > 0"),
    (dict(table1_trials=-1), "table1_trials must be >= 0"),
    (dict(fitness=1), "unknown objective field"),
])
def test_flat_names_a_part_does_not_take_are_refused(flat, message):
    with pytest.raises(ConfigError, match=message):
        O.from_legacy(flat)


def test_config_json_of_before_0_10_reads_as_the_same_config():
    """A config.json with the flat fields (0.9 and before) reads back as the
    nested config, and the nested one writes back as it was read."""
    new = E.EvoConfig(trials=6).replace(trial_set="fig2a", group_sizes=(3, 6), fitness_worst=0.5, keep_every=5)
    old = {k: v for k, v in new.flat().items()}
    assert "objective" not in old and old["trial_set"] == "fig2a" and old["keep_every"] == 5
    assert E.EvoConfig.from_json(old) == new
    assert E.EvoConfig.from_json(json.loads(json.dumps(new.to_json()))) == new
    with pytest.raises(ConfigError, match="unknown trial set 'grid'"):
        E.EvoConfig.from_json({**new.to_json(), "objective": {"trials": {"name": "grid"}}})
    with pytest.raises(ConfigError, match="trial set fig2a has no field"):
        E.EvoConfig.from_json({**new.to_json(), "objective": {"trials": {"name": "fig2a", "size": 3}}})


@dataclasses.dataclass(frozen=True)
class Best:
    """A user's aggregate: each genotype's best trial (for the test)."""

    name = "best-trial"

    def validate(self, cfg):
        pass

    def __call__(self, comps, cfg):
        f = comps[..., 0] + comps[..., 1] - comps[..., 2]
        return jnp.take_along_axis(comps, jnp.argmax(f, -1)[..., None, None], -2)[..., 0, :]

    def describe(self, cfg):
        return "fitness: each genotype's best trial"

    def to_json(self):
        return {"name": self.name}


def test_a_registered_part_runs_in_a_generation_and_round_trips(monkeypatch):
    monkeypatch.setitem(O.AGGREGATES, "best-trial", Best)
    cfg = E.EvoConfig(population=2, n_elite=1, n_parents=2, trials=3, steps=2, n_robots=2)
    mine = cfg.replace(objective=O.Objective(aggregate=Best())).validate()
    assert E.EvoConfig.from_json(json.loads(json.dumps(mine.to_json()))) == mine
    key, pop = jax.random.key(3), jax.random.uniform(jax.random.key(4), (2, 165))
    comps = O.PaperTrials().components(key, pop, cfg.sim_params(), cfg)  # (P, E, 3)
    got = np.asarray(E.evaluate_generation(key, pop, cfg.sim_params(), mine))
    f = np.asarray(comps[..., 0] + comps[..., 1] - comps[..., 2])
    np.testing.assert_allclose(got, np.asarray(comps)[np.arange(2), f.argmax(1)])
    assert mine.objective.describe(mine) == ["fitness: each genotype's best trial"]
