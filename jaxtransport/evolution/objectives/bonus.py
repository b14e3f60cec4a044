"""Bonus terms: fitness added to f1 + f2 - f3 beyond the trials' own.

A bonus is a small frozen object with ``name`` (its stats.csv columns are
``best_NAME`` and ``mean_NAME``: the term of the generation's best genotype
and the population's mean of it), ``validate(cfg)``, ``__call__(key, pop,
params, comp, cfg) -> (P,)`` (``comp`` the aggregated components (P, 3)),
``env_steps(cfg)`` (its env-steps per genotype and generation),
``describe(cfg)`` and ``to_json()``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from jaxtransport.config import ConfigError, SimParams
from jaxtransport.evolution import contrast


@dataclasses.dataclass(frozen=True)
class Table1Contrast:
    """A named deviation (:mod:`jaxtransport.evolution.contrast`): every
    generation also runs ``trials`` static and ``trials`` non-static
    single-robot trials (60 s each, shared by all genotypes), and fitness
    gains ``weight`` x (share of static trials with a Table 1 repositioning
    event - share of non-static ones).

    ``gate`` D m > 0: the bonus times min(1, f2 / D), f2 the genotype's own
    object displacement, so that moving nothing earns none (ungated, the
    bonus paid "stay at the object, reposition, push nothing" as much as
    transport: research log, "Paying for the contrast"). ``cap`` c > 0: the
    bonus is W x min(contrast, c), the penalty W x max(0, c - contrast) less
    a constant that selection by rank ignores: above the cap only transport
    is selected (research log, "A floor under the contrast")."""

    trials: int = 1
    weight: float = 0.5
    gate: float = 0.0
    cap: float = 0.0
    name = "table1"

    def validate(self, cfg) -> None:
        if self.trials < 1:
            raise ConfigError(f"table1_trials must be >= 0, got {self.trials}")
        if not self.weight > 0:
            raise ConfigError(f"table1_weight must be > 0, got {self.weight}")
        if not self.gate >= 0:
            raise ConfigError(f"table1_gate must be >= 0 m, got {self.gate}")
        if not 0.0 <= self.cap <= 1.0:
            raise ConfigError(f"table1_cap must be in [0, 1] (the contrast is in [-1, 1]), got {self.cap}")

    def __call__(self, key: jax.Array, pop: jnp.ndarray, params: SimParams, comp: jnp.ndarray, cfg) -> jnp.ndarray:
        return self.bonus(contrast.scores(key, pop, params, cfg, self.trials, cfg.input_mask()), comp)

    def bonus(self, scores: jnp.ndarray, comp: jnp.ndarray) -> jnp.ndarray:
        """(P,) ``weight`` x the contrast ``scores`` (P,) (at most ``cap``
        when the cap is on), gated by min(1, f2 / ``gate``) with f2 from the
        genotypes' components ``comp`` (P, 3) when the gate is on."""
        c = jnp.minimum(scores, self.cap) if self.cap else scores
        bonus = self.weight * c
        if self.gate:
            bonus = bonus * jnp.minimum(1.0, comp[:, 1] / self.gate)
        return bonus

    def env_steps(self, cfg) -> int:
        return 2 * self.trials * contrast.STEPS_60S

    def describe(self, cfg) -> str:
        terms = (f", x min(1, f2 / {self.gate:g} m)" if self.gate else "") \
            + (f", capped at {self.cap:g}" if self.cap else "")
        return (f"fitness: + {self.weight:g} x the Table 1 contrast over {self.trials} static and "
                f"{self.trials} non-static single-robot trials{terms} (a deviation from the paper)")

    def to_json(self) -> dict:
        return {"name": self.name, "trials": self.trials, "weight": self.weight, "gate": self.gate, "cap": self.cap}
