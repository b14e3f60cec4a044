"""Hooks of the evolution driver: what happens before a run and between its
compiled chunks, outside the generation program (the "host" tier).

:class:`Hooks` holds them as one frozen field of the EvoConfig
(``cfg.hooks``), so that the compiled program never sees them:

* where the populations start (``init_from``, ``init_islands``; read by
  :func:`jaxtransport.io.sources.initial_populations`), and how many
  generations the source had done (``init_generations``, filled in by the
  driver);
* islands: every ``migrate_every`` generations the ``migrants`` best of each
  run replace as many children of the next run (:meth:`Hooks.between_chunks`,
  ``ga.migrate``);
* which populations the run directory keeps (``keep_every``).

The driver (:func:`jaxtransport.io.driver.evolve`) calls them; every one is
off in the paper's protocol (``Hooks()``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxtransport.config import ConfigError

#: the Hooks fields and their flags (every one a flat name of EvoConfig.replace)
FIELDS = ("init_from", "init_islands", "init_generations", "migrate_every", "migrants", "keep_every")


@dataclasses.dataclass(frozen=True)
class Hooks:
    #: start from the last populations of this run directory instead of
    #: random genes (its first ``runs`` runs); ``DIR@G``: those it kept at
    #: generation G (``keep_every``); ``DIR#R``: its run R; several,
    #: comma-separated: each run starts from the same run of every
    #: directory, pooled; a genotype file (.npy / .json): its genotypes and
    #: mutants of them; "" = random (the paper)
    init_from: str = ""
    #: with ``init_from`` A,B,...: run r starts from the whole population of
    #: the r-th source instead of all of them pooled: one lineage per run
    init_islands: bool = False
    #: the generations that source (the most of several) had done when this
    #: run started from it (filled in by the driver; its populations are
    #: saved as ``init_populations.npy`` in the new run directory)
    init_generations: int = 0
    #: (C, a named deviation when > 0) islands on a ring every K generations
    #: (a multiple of ``checkpoint_every``); the paper's runs are independent (0)
    migrate_every: int = 0
    migrants: int = 1
    #: keep the populations every K generations as ``populations/gen-G.npz``
    #: (a multiple of ``checkpoint_every``); 0: keep none
    keep_every: int = 0

    def validate(self, cfg, has_population: bool) -> None:
        """Refuse hooks that ``cfg`` cannot run (``has_population``: the
        strategy's state is its population, so it can start from saved ones
        and exchange migrants)."""
        for name in ("keep_every", "migrate_every"):  # both act at chunk ends, i.e. at checkpoints
            k = getattr(self, name)
            if k < 0 or k % cfg.checkpoint_every:
                raise ConfigError(f"{name} must be 0 or a multiple of checkpoint_every ({cfg.checkpoint_every}), "
                                  f"got {k}")
        if self.migrate_every:
            if not has_population or cfg.runs < 2:
                raise ConfigError("migrate_every moves genotypes between the populations of the GA's runs: it "
                                  "needs algorithm ga and runs >= 2")
            top = min(cfg.n_elite, cfg.population - cfg.n_elite)
            if not 1 <= self.migrants <= top:
                raise ConfigError(f"migrants must be in 1..{top} (the elites, the rows known to be best; "
                                  f"replacing children only), got {self.migrants}")
        if self.init_islands and not self.init_from:
            raise ConfigError("init_islands starts each run from one source of init_from; give init_from")
        if self.init_from and not has_population:
            raise ConfigError(f"init_from starts the GA from saved populations; {cfg.algorithm} has no population")

    def between_chunks(self, states, done: int):
        """The states after a chunk ending at generation ``done``, migrated
        when it is a migration generation (before the checkpoint, so a
        resume continues from the migrated populations); else unchanged."""
        if self.migrate_every and done % self.migrate_every == 0:
            import jax.numpy as jnp

            from jaxtransport.evolution import ga

            return np.asarray(ga.migrate(jnp.asarray(states), self.migrants)), True
        return states, False

    def keeps(self, done: int) -> bool:
        """Whether the run directory keeps the populations of generation ``done``."""
        return bool(self.keep_every) and done % self.keep_every == 0

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, d: dict) -> "Hooks":
        unknown = sorted(set(d) - set(FIELDS))
        if unknown:
            raise ConfigError(f"unknown hooks field(s): {', '.join(unknown)}")
        return cls(**d)
