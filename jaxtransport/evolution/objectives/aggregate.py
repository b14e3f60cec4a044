"""Aggregates: a genotype's fitness components from those of its trials.

An aggregate is a small frozen object with ``name``, ``validate(cfg)``,
``__call__(comps (P, E, 3), cfg) -> (P, 3)`` (fitness f1 + f2 - f3 of the
result is the genotype's fitness, being linear in the components),
``describe(cfg)`` (one line, or "" for the paper's) and ``to_json()``.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp

from jaxtransport.config import ConfigError


@dataclasses.dataclass(frozen=True)
class Mean:
    """The paper's: the mean over every trial."""

    name = "mean"

    def validate(self, cfg) -> None:
        pass

    def __call__(self, comps: jnp.ndarray, cfg) -> jnp.ndarray:
        return jnp.mean(comps, -2)

    def describe(self, cfg) -> str:
        return ""

    def to_json(self) -> dict:
        return {"name": self.name}


def worst_trials_mean(comps: jnp.ndarray, k: int) -> jnp.ndarray:
    """Mean components (..., 3) over each genotype's worst ``k`` of its
    trials (..., E, 3), ranked by trial fitness f1 + f2 - f3 (ties: the
    earlier trial counts as worse). Fitness, linear in the components, is
    then the mean trial fitness of those trials."""
    f = comps[..., 0] + comps[..., 1] - comps[..., 2]
    idx = jnp.argsort(f, axis=-1, stable=True)[..., :k]
    return jnp.mean(jnp.take_along_axis(comps, idx[..., None], axis=-2), -2)


@dataclasses.dataclass(frozen=True)
class WorstTrials:
    """A named deviation: the mean over each genotype's worst
    ``ceil(share x trials)`` trials (by trial fitness; the conditional value
    at risk), paying for the trials it fails rather than for more of what it
    already does well; with ``mean_share`` W > 0, (1 - W) x that + W x the
    mean over all trials, which keeps a displacement signal once a
    genotype's worst trials all fail (research log, "From the peak").
    stats.csv's f1, f2, f3 are then those of this mix."""

    share: float = 0.5
    mean_share: float = 0.0
    name = "worst"

    def validate(self, cfg) -> None:
        if not 0.0 < self.share < 1.0:
            raise ConfigError(f"fitness_worst must be in (0, 1], got {self.share}")
        if not 0.0 <= self.mean_share < 1.0:
            raise ConfigError(f"fitness_mean_share must be in [0, 1), got {self.mean_share}")

    def count(self, cfg) -> int:
        """How many of a genotype's trials the worst-trials mean averages."""
        return max(1, math.ceil(self.share * cfg.trials - 1e-9))

    def __call__(self, comps: jnp.ndarray, cfg) -> jnp.ndarray:
        worst = worst_trials_mean(comps, self.count(cfg))
        w = self.mean_share
        return (1.0 - w) * worst + w * jnp.mean(comps, -2) if w else worst

    def describe(self, cfg) -> str:
        mix = f", {self.mean_share:g} of it the mean over all" if self.mean_share else ""
        return (f"fitness: mean over each genotype's worst {self.count(cfg)} of its {cfg.trials} trials{mix} "
                "(a deviation from the paper's mean over all)")

    def to_json(self) -> dict:
        return {"name": self.name, "share": self.share, "mean_share": self.mean_share}
