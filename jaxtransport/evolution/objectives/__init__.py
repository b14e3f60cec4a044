"""What a genotype is scored on and how: pluggable objectives.

An :class:`Objective` is three small static (frozen, hashable) parts:

* a **trial set** (:mod:`.trials`): which scenes every genotype plays in a
  generation: the paper's (:class:`PaperTrials`), the Fig. 2a grid
  (:class:`Fig2aTrials`), a mix (:class:`MixedTrials`) or objects of
  several shapes (:class:`ShapesTrials`);
* an **aggregate** (:mod:`.aggregate`): the fitness components of a
  genotype from those of its trials: the paper's mean (:class:`Mean`) or the
  mean over its worst trials (:class:`WorstTrials`);
* **bonus terms** (:mod:`.bonus`): fitness added beyond the trials', each
  recorded in stats.csv as ``best_NAME`` and ``mean_NAME``
  (:class:`Table1Contrast`).

The paper's objective is ``Objective()``. Each part is named in config.json
(``{"name": ..., fields}``); a new part is one class and one entry of
:data:`TRIAL_SETS`, :data:`AGGREGATES` or :data:`BONUSES` (:func:`register`).
Before 0.10 config.json held the same choices as flat fields (``trial_set``,
``fitness_worst``, ``table1_trials``, ...): :func:`from_legacy` reads them,
and the CLI's flags are those names (:data:`LEGACY_FIELDS`).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from jaxtransport.config import ConfigError
from jaxtransport.evolution.objectives.aggregate import Mean, WorstTrials, worst_trials_mean
from jaxtransport.evolution.objectives.bonus import Table1Contrast
from jaxtransport.evolution.objectives.trials import (FIG2A_GROUPS, Fig2aTrials, MixedTrials, PaperTrials,
                                                      ShapesTrials, grid_trials)

__all__ = ["Objective", "PaperTrials", "Fig2aTrials", "MixedTrials", "ShapesTrials", "Mean", "WorstTrials", "Table1Contrast",
           "FIG2A_GROUPS", "grid_trials", "worst_trials_mean", "register", "from_legacy", "LEGACY_FIELDS"]

#: registered parts by their config.json name
TRIAL_SETS: dict[str, type] = {}
AGGREGATES: dict[str, type] = {}
BONUSES: dict[str, type] = {}


def register(kind: str, cls: type) -> type:
    """Make ``cls`` readable from config.json as a part of ``kind``
    ("trials", "aggregate" or "bonus") named ``cls.name``."""
    table = {"trials": TRIAL_SETS, "aggregate": AGGREGATES, "bonus": BONUSES}.get(kind)
    if table is None:
        raise ValueError(f"kind must be trials, aggregate or bonus, got {kind!r}")
    table[cls.name] = cls
    return cls


for _cls in (PaperTrials, Fig2aTrials, MixedTrials, ShapesTrials):
    register("trials", _cls)
for _cls in (Mean, WorstTrials):
    register("aggregate", _cls)
register("bonus", Table1Contrast)


def _part(table: dict, d: dict, what: str):
    d = dict(d)
    name = d.pop("name", None)
    if name not in table:
        raise ConfigError(f"unknown {what} {name!r}; choose from {', '.join(table)}")
    cls = table[name]
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - set(fields))
    if unknown:
        raise ConfigError(f"{what} {name} has no field(s) {', '.join(unknown)}")
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


@dataclasses.dataclass(frozen=True)
class Objective:
    """A genotype's fitness in one generation: the mean (or other
    :attr:`aggregate`) of f1 + f2 - f3 over the :attr:`trials`, plus every
    :attr:`bonuses` term. Static: another objective compiles another program."""

    trials: object = PaperTrials()
    aggregate: object = Mean()
    bonuses: tuple = ()

    def validate(self, cfg) -> None:
        for part in (self.trials, self.aggregate, *self.bonuses):
            part.validate(cfg)
        names = [b.name for b in self.bonuses]
        if len(set(names)) != len(names):
            raise ConfigError(f"a bonus term is named twice: {names}")

    def components(self, key, pop, params, cfg) -> jnp.ndarray:
        """(P, 3) the aggregated f1, f2, f3 of every genotype of ``pop``."""
        return self.aggregate(self.trials.components(key, pop, params, cfg), cfg)

    def evaluate(self, key, pop, params, cfg):
        """``(fitness (P,), components (P, 3), bonus terms (B, P))``: fitness
        is f1 + f2 - f3 of the components plus every bonus term."""
        comp = self.components(key, pop, params, cfg)
        fit = comp[:, 0] + comp[:, 1] - comp[:, 2]
        terms = []
        for b in self.bonuses:
            t = b(key, pop, params, comp, cfg)
            fit = fit + t
            terms.append(t)
        return fit, comp, (jnp.stack(terms) if terms else jnp.zeros((0, pop.shape[0]), fit.dtype))

    def stats_columns(self) -> tuple[str, ...]:
        """stats.csv's columns for the bonus terms (after the fitness's)."""
        return tuple(f"{who}_{b.name}" for b in self.bonuses for who in ("best", "mean"))

    def env_steps(self, cfg) -> int:
        """Env-steps of one genotype in one generation."""
        return cfg.trials * cfg.steps + sum(b.env_steps(cfg) for b in self.bonuses)

    def bonus(self, name: str):
        """The bonus term ``name``, or None."""
        return next((b for b in self.bonuses if b.name == name), None)

    def describe(self, cfg) -> list[str]:
        """What ``evolve`` prints about the objective beyond the scene."""
        return [line for line in [self.aggregate.describe(cfg)] + [b.describe(cfg) for b in self.bonuses] if line]

    def to_json(self) -> dict:
        return {"trials": self.trials.to_json(), "aggregate": self.aggregate.to_json(),
                "bonuses": [b.to_json() for b in self.bonuses]}

    @classmethod
    def from_json(cls, d: dict) -> "Objective":
        unknown = sorted(set(d) - {"trials", "aggregate", "bonuses"})
        if unknown:
            raise ConfigError(f"unknown objective field(s): {', '.join(unknown)}")
        return cls(_part(TRIAL_SETS, d.get("trials", {"name": "paper"}), "trial set"),
                   _part(AGGREGATES, d.get("aggregate", {"name": "mean"}), "aggregate"),
                   tuple(_part(BONUSES, b, "bonus term") for b in d.get("bonuses", ())))

    def legacy(self) -> dict:
        """The flat fields (:data:`LEGACY_FIELDS`) of a built-in objective:
        the ``--trial-set``, ``--fitness-worst``, ``--table1-*`` flags' values."""
        out = dict(LEGACY_FIELDS)
        t, a = self.trials, self.aggregate
        out["trial_set"] = t.name
        for k in ("group_sizes", "paper_trials", "paper_groups", "objects"):
            if hasattr(t, k):
                out[k] = getattr(t, k)
        if isinstance(a, WorstTrials):
            out.update(fitness_worst=a.share, fitness_mean_share=a.mean_share)
        t1 = self.bonus("table1")
        if t1 is not None:
            out.update(table1_trials=t1.trials, table1_weight=t1.weight, table1_gate=t1.gate, table1_cap=t1.cap)
        return out


#: The flat names of the built-in objectives' choices (the CLI's flags and
#: config.json before 0.10), with the paper's values.
LEGACY_FIELDS = {"trial_set": "paper", "group_sizes": (), "paper_trials": 0, "paper_groups": (), "objects": (),
                 "fitness_worst": 1.0, "fitness_mean_share": 0.0, "table1_trials": 0, "table1_weight": 0.5,
                 "table1_gate": 0.0, "table1_cap": 0.0}


def from_legacy(d: dict, base: Objective | None = None) -> Objective:
    """The objective of flat fields (:data:`LEGACY_FIELDS`; those not given
    are ``base``'s, default the paper's); a field that the chosen part does
    not take is refused (ConfigError)."""
    unknown = sorted(set(d) - set(LEGACY_FIELDS))
    if unknown:
        raise ConfigError(f"unknown objective field(s): {', '.join(unknown)}")
    v = {**(base or Objective()).legacy(), **{k: tuple(x) if isinstance(x, list) else x for k, x in d.items()}}
    kind = v["trial_set"]
    if v["objects"] and kind != "shapes":
        raise ConfigError("objects apply to trial_set shapes only")
    if kind == "shapes":
        for k in ("group_sizes", "paper_trials", "paper_groups"):
            if v[k]:
                raise ConfigError(f"{k} applies to trial_set fig2a or mixed, not shapes")
        trials = ShapesTrials(tuple(v["objects"]))
    elif kind == "paper":
        if v["group_sizes"]:
            raise ConfigError("group_sizes apply to trial_set fig2a or mixed only")
        if v["paper_trials"]:
            raise ConfigError("paper_trials applies to trial_set mixed only")
        if v["paper_groups"]:
            raise ConfigError("paper_groups applies to trial_set mixed only")
        trials = PaperTrials()
    elif kind == "fig2a":
        if v["paper_trials"]:
            raise ConfigError("paper_trials applies to trial_set mixed only")
        if v["paper_groups"]:
            raise ConfigError("paper_groups applies to trial_set mixed only")
        trials = Fig2aTrials(tuple(v["group_sizes"]))
    elif kind == "mixed":
        trials = MixedTrials(int(v["paper_trials"]), tuple(v["paper_groups"]), tuple(v["group_sizes"]))
    elif kind in TRIAL_SETS:
        raise ConfigError(f"trial set {kind!r} has no flat fields; give it as an Objective")
    else:
        raise ConfigError(f"unknown trial_set {kind!r}; choose from {', '.join(TRIAL_SETS)}")
    if v["fitness_worst"] == 1.0:
        if v["fitness_mean_share"]:
            raise ConfigError("fitness_mean_share mixes the mean into the worst-trials fitness: it needs "
                              "fitness_worst < 1")
        aggregate = Mean()
    else:
        aggregate = WorstTrials(float(v["fitness_worst"]), float(v["fitness_mean_share"]))
    others = tuple(b for b in (base or Objective()).bonuses if b.name != "table1")
    if v["table1_trials"] < 0:
        raise ConfigError(f"table1_trials must be >= 0, got {v['table1_trials']}")
    if v["table1_trials"]:
        bonuses = (Table1Contrast(int(v["table1_trials"]), float(v["table1_weight"]), float(v["table1_gate"]),
                                  float(v["table1_cap"])),) + others
    else:
        for k, what in (("table1_weight", "weighs the Table 1 trials"), ("table1_gate", "gates the Table 1 bonus"),
                        ("table1_cap", "caps the Table 1 contrast")):
            if v[k] != LEGACY_FIELDS[k]:
                raise ConfigError(f"{k} {what}: it needs table1_trials > 0")
        bonuses = others
    return Objective(trials, aggregate, bonuses)
