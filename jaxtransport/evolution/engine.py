"""Evolution as compiled programs: the configuration, one generation as a
pure function, a chunk of generations as one jitted ``lax.scan``, runs vmapped.

One generation of one run (build the generation's E trials, evaluate every
genotype on them, breed) is a pure function; a chunk of generations is a
``lax.scan`` over it, and independent runs are vmapped together, so the
paper's 20 runs x K generations are one compiled call. All randomness of run
``r`` at generation ``g`` comes from ``fold_in(fold_in(key(seed), r), g)``, so a
resumed run ends with the same bits as an uninterrupted one.

Only what fixes shapes and loop lengths is static (compiled into the
program): runs, population, trials, steps, group size, elites and parents,
the algorithm and its optimiser, the sensors switched off, the solver
settings. The seed, the object (length, mass, success distance) and the
rates of the GA and the ES are inputs of the program
(:func:`program_inputs`), so changing them reuses the compiled program
(:func:`compiled_chunk` keeps one per process). Run directories (files,
resume, the progress bar) are :mod:`jaxtransport.io.rundir`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxtransport import ctrnn, parallel, policies, scenarios
from jaxtransport.config import (MASS_PER_ROBOT, OBJECT_LENGTHS, ConfigError, SimConfig, SimParams, check_world,
                                 default_params)
from jaxtransport.evolution import contrast, strategy
from jaxtransport.evolution.es import ESParams
from jaxtransport.evolution.ga import GAParams
from jaxtransport.fitness import fitness_components
from jaxtransport.rollout import run_population
from jaxtransport.sensors import SENSOR_SLICES, sensor_mask

#: The trials a genotype is scored on (``EvoConfig.trial_set``): "paper" is
#: MODEL.md section 4 (``n_robots`` robots on a circle around one object);
#: "fig2a" is a named deviation from the paper: every generation's trials are
#: drawn from the Fig. 2a grid (:func:`fig2a_trials`); "mixed" (another
#: named deviation) scores on ``paper_trials`` of the paper's trials and the
#: rest from the Fig. 2a grid.
TRIAL_SETS = ("paper", "fig2a", "mixed")
#: The trial sets that draw (some of) their trials from the Fig. 2a grid.
GRID_TRIAL_SETS = ("fig2a", "mixed")
#: The Fig. 2a grid's group sizes (its lengths and masses per robot are
#: ``config.OBJECT_LENGTHS`` and ``config.MASS_PER_ROBOT``).
FIG2A_GROUPS = (3, 4, 5, 6)


@dataclasses.dataclass(frozen=True)
class EvoConfig:
    """Everything that defines an evolution (all of it is written to config.json)."""

    runs: int = 1
    generations: int = 10
    population: int = 100
    trials: int = 20
    steps: int = 220
    seed: int = 0
    n_robots: int = 4
    obj_length: float = 0.30
    obj_mass: float = 0.600
    success_distance: float = 2.0
    n_elite: int = 8
    n_parents: int = 60
    crossover: float = 0.3
    mutation_rate: float = 0.15
    mutation_sigma: float = 0.1
    disable_sensors: tuple[str, ...] = ()
    checkpoint_every: int = 5
    #: keep the populations (the algorithm state) every K generations as
    #: ``populations/gen-GGGGG.npz`` beside the checkpoint, which holds the
    #: last only; a multiple of ``checkpoint_every``; 0: keep none. A later
    #: evolution starts from one with ``init_from = "DIR@G"`` (a peak of a
    #: lineage that declined, say) without regenerating it.
    keep_every: int = 0
    substeps: int = SimConfig.substeps
    iterations: int = SimConfig.iterations
    friction_nx: int = SimConfig.friction_nx
    friction_ny: int = SimConfig.friction_ny
    ground: str = SimConfig.ground
    #: "ga" (the paper's) or "openai-es" (evolution/es.py, an optax optimiser
    #: on the search mean; the es_* fields apply to it only)
    algorithm: str = "ga"
    es_sigma: float = ESParams().sigma
    es_learning_rate: float = ESParams().learning_rate
    es_weight_decay: float = ESParams().weight_decay
    es_optimizer: str = ESParams().optimizer
    #: "paper" (MODEL.md section 4) or "fig2a" (a named deviation: the trials
    #: of every generation drawn from the Fig. 2a grid, :func:`fig2a_trials`)
    trial_set: str = "paper"
    #: "fig2a" / "mixed": the group sizes of the grid trials, split evenly
    #: over them (empty: the grid's 3, 4, 5, 6)
    group_sizes: tuple[int, ...] = ()
    #: "mixed": how many of the ``trials`` are the paper's (``n_robots`` on a
    #: circle around the ``obj_length`` / ``obj_mass`` object); the rest are
    #: Fig. 2a grid trials. 0 for the other trial sets.
    paper_trials: int = 0
    #: "mixed" (a named deviation): the group sizes of the paper trials,
    #: split evenly over them (empty: ``n_robots`` alone). A group of N gets
    #: the ``obj_length`` object with the same load per robot,
    #: ``obj_mass * N / n_robots``, on the paper's circle start, and its f1
    #: is scaled to ``n_robots`` as the grid trials' is: ``n_robots`` stays
    #: the fitness reference, so a curriculum can add 6-robot paper trials
    #: and keep its 4-robot ones (and f1's weight) as they were.
    paper_groups: tuple[int, ...] = ()
    #: start from the last populations of this run directory instead of
    #: random genes (its first ``runs`` runs); ``DIR@G``: those it kept at
    #: generation G (``keep_every``); ``DIR#R``: its run R; several, comma-separated:
    #: each run starts from the same run of every directory, pooled
    #: (``rundir.initial_populations``); a genotype file (.npy / .json): its
    #: genotypes and mutants of them (``rundir.seeded_populations``); "" =
    #: random (the paper)
    init_from: str = ""
    #: with ``init_from`` A,B,...: run r starts from the whole population of
    #: the r-th source (``DIR#R``: that directory's run R) instead of all of
    #: them pooled: one lineage per run, for islands (``migrate_every``)
    init_islands: bool = False
    #: the generations that run directory (the most of several) had done
    #: when this run started from it (filled in by ``rundir.evolve``; its populations are saved as
    #: ``init_populations.npy`` in the new run directory)
    init_generations: int = 0
    #: (C, a named deviation when not empty) the world changed from the
    #: calibrated model: (SimParams field, value) pairs sorted by name, e.g.
    #: (("mu_contact", 0.35),), for an evolution in a changed world (a
    #: sensitivity study of a modelling choice, a noise ablation). The
    #: object and the success distance stay the fields above. Written to
    #: config.json as a dict; champion selection, evaluate, behaviour and
    #: render read it back and run the run's genotypes in the same world.
    world: tuple[tuple[str, float], ...] = ()
    #: (C, a named deviation below 1) a genotype's fitness is the mean over
    #: its worst ``ceil(fitness_worst x trials)`` trials of the generation
    #: (by trial fitness F_e; the conditional value at risk), not over all of
    #: them: it pays for the trials a genotype fails rather than for more
    #: of what it already does well. stats.csv's f1, f2, f3 are then those of
    #: the same worst trials. 1: the paper's mean over every trial.
    fitness_worst: float = 1.0
    #: (C, a named deviation when > 0, with fitness_worst < 1) the share W
    #: of the paper's mean in the fitness: (1 - W) x the worst-trials mean +
    #: W x the mean over all trials. The worst-trials mean alone holds no
    #: displacement signal once a genotype's worst trials all fail (a run
    #: that mostly does not transport then loses transport: the research log,
    #: "From the peak"); a small W keeps that signal while the worst trials
    #: still weigh most. 0: the worst-trials mean alone.
    fitness_mean_share: float = 0.0
    #: (C, a named deviation when > 0) islands: every ``migrate_every``
    #: generations (a multiple of ``checkpoint_every``) the ``migrants``
    #: best of each run replace as many children of the next run, on a ring
    #: (``ga.migrate``; run r receives from run r - 1). The paper's runs are
    #: independent (0). Lineages that each solve other conditions then meet
    #: by crossover without one population pooling them all at once (where
    #: one lineage takes all, research log "Pooled lineages").
    migrate_every: int = 0
    migrants: int = 1
    #: (C, a named deviation when > 0) selection for Table 1's contrast
    #: (:mod:`jaxtransport.evolution.contrast`): every generation also runs K
    #: static and K non-static single-robot trials (60 s each, shared by all
    #: genotypes), and fitness gains ``table1_weight`` x (share of static
    #: trials with a Table 1 repositioning event - share of non-static ones).
    #: stats.csv's f1, f2, f3 stay the group trials'; best / mean minus
    #: f1 + f2 - f3 is the weight times the contrast. 0: the paper's fitness.
    table1_trials: int = 0
    #: the weight W of that contrast (fitness units; the bonus is in [-W, W])
    table1_weight: float = 0.5
    #: (C, with ``table1_trials``) a gate D m on that bonus: it is multiplied
    #: by min(1, f2 / D), f2 the genotype's own object displacement in its
    #: fitness (over the trials the fitness weighs), so that a genotype that
    #: moves nothing earns no bonus. Ungated (0), the bonus paid "stay at the
    #: object, reposition, push nothing" as much as transport, and both
    #: weights tried traded transport for it (research log, "Paying for the
    #: contrast"). 0: no gate.
    table1_gate: float = 0.0
    #: (C, with ``table1_trials``) a cap c on that contrast: the bonus is
    #: W x min(contrast, c), so that a genotype pays for losing the contrast
    #: below c (W per unit) and earns nothing for more: above the cap only
    #: transport is selected. It is the bonus written as a constraint, the
    #: penalty W x max(0, c - contrast) less a constant that selection by
    #: rank ignores. Uncapped, the lineage with the contrast kept trading
    #: transport for more of it (research log, "A floor under the contrast").
    #: 0: no cap.
    table1_cap: float = 0.0

    def validate(self) -> "EvoConfig":
        ints = dict(runs=1, generations=1, population=2, trials=1, steps=1, n_robots=1, checkpoint_every=1)
        for name, lo in ints.items():
            if getattr(self, name) < lo:
                raise ConfigError(f"{name} must be >= {lo}, got {getattr(self, name)}")
        for name in ("keep_every", "migrate_every"):  # both act at chunk ends, i.e. at checkpoints
            k = getattr(self, name)
            if k < 0 or k % self.checkpoint_every:
                raise ConfigError(f"{name} must be 0 or a multiple of checkpoint_every ({self.checkpoint_every}), "
                                  f"got {k}")
        for name in ("crossover", "mutation_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.mutation_sigma < 0:
            raise ConfigError(f"mutation_sigma must be >= 0, got {self.mutation_sigma}")
        if tuple(check_world(dict(self.world), _WORLD_BY).items()) != tuple(self.world):
            raise ConfigError(f"world must be (name, value) pairs sorted by name, got {self.world}")
        for s in self.disable_sensors:
            if s not in SENSOR_SLICES:
                raise ConfigError(f"unknown sensor {s!r}; choose from {', '.join(SENSOR_SLICES)}")
        algo = strategy.get(self.algorithm)
        algo.validate(self)
        for other in strategy.STRATEGIES.values():
            changed = [f for f in other.own_fields if f not in algo.own_fields
                       and getattr(self, f) != getattr(EvoConfig, f)]
            if changed:
                raise ConfigError(f"only {other.name} takes {', '.join(changed)}; algorithm {self.algorithm} does not")
        if self.trial_set not in TRIAL_SETS:
            raise ConfigError(f"unknown trial_set {self.trial_set!r}; choose from {', '.join(TRIAL_SETS)}")
        if self.group_sizes and self.trial_set not in GRID_TRIAL_SETS:
            raise ConfigError("group_sizes apply to trial_set fig2a or mixed only")
        if self.paper_trials and self.trial_set != "mixed":
            raise ConfigError("paper_trials applies to trial_set mixed only")
        if self.trial_set == "mixed" and not 1 <= self.paper_trials < self.trials:
            raise ConfigError(f"trial_set mixed: paper_trials must be in 1..trials-1 ({self.trials - 1}), "
                              f"got {self.paper_trials}")
        if self.paper_groups:
            if self.trial_set != "mixed":
                raise ConfigError("paper_groups applies to trial_set mixed only")
            sizes = self.paper_groups
            if len(set(sizes)) != len(sizes) or not all(1 <= n <= 16 for n in sizes):
                raise ConfigError(f"paper_groups must be distinct sizes in 1..16, got {list(sizes)}")
            if self.paper_trials % len(sizes):
                raise ConfigError(f"trial_set mixed: the paper trials ({self.paper_trials}) must be a multiple "
                                  f"of the {len(sizes)} paper_groups")
        if self.trial_set in GRID_TRIAL_SETS:
            sizes = self.trial_groups()
            if len(set(sizes)) != len(sizes) or not all(1 <= n <= 16 for n in sizes):
                raise ConfigError(f"group_sizes must be distinct sizes in 1..16, got {list(sizes)}")
            if self.trial_set == "fig2a" and (self.obj_length, self.obj_mass) != (EvoConfig.obj_length,
                                                                                  EvoConfig.obj_mass):
                raise ConfigError("trial_set fig2a draws every trial's object from the Fig. 2a grid; "
                                  "obj_length and obj_mass (--length, --mass) do not apply")
            if self.grid_trials() % len(sizes):
                raise ConfigError(f"trial_set {self.trial_set}: the grid trials ({self.grid_trials()}) must be "
                                  f"a multiple of the {len(sizes)} group sizes")
        if not 0.0 < self.fitness_worst <= 1.0:
            raise ConfigError(f"fitness_worst must be in (0, 1], got {self.fitness_worst}")
        if not 0.0 <= self.fitness_mean_share < 1.0:
            raise ConfigError(f"fitness_mean_share must be in [0, 1), got {self.fitness_mean_share}")
        if self.fitness_mean_share and self.fitness_worst == 1.0:
            raise ConfigError("fitness_mean_share mixes the mean into the worst-trials fitness: it needs "
                              "fitness_worst < 1")
        if self.migrate_every:
            if not algo.has_population or self.runs < 2:
                raise ConfigError("migrate_every moves genotypes between the populations of the GA's runs: it "
                                  "needs algorithm ga and runs >= 2")
            if not 1 <= self.migrants <= min(self.n_elite, self.population - self.n_elite):
                raise ConfigError(f"migrants must be in 1..{min(self.n_elite, self.population - self.n_elite)} "
                                  f"(the elites, the rows known to be best; replacing children only), "
                                  f"got {self.migrants}")
        if self.table1_trials < 0:
            raise ConfigError(f"table1_trials must be >= 0, got {self.table1_trials}")
        if not self.table1_weight > 0:
            raise ConfigError(f"table1_weight must be > 0, got {self.table1_weight}")
        if self.table1_weight != EvoConfig.table1_weight and not self.table1_trials:
            raise ConfigError("table1_weight weighs the Table 1 trials: it needs table1_trials > 0")
        if not self.table1_gate >= 0:
            raise ConfigError(f"table1_gate must be >= 0 m, got {self.table1_gate}")
        if self.table1_gate and not self.table1_trials:
            raise ConfigError("table1_gate gates the Table 1 bonus: it needs table1_trials > 0")
        if not 0.0 <= self.table1_cap <= 1.0:
            raise ConfigError(f"table1_cap must be in [0, 1] (the contrast is in [-1, 1]), got {self.table1_cap}")
        if self.table1_cap and not self.table1_trials:
            raise ConfigError("table1_cap caps the Table 1 contrast: it needs table1_trials > 0")
        if self.init_islands and not self.init_from:
            raise ConfigError("init_islands starts each run from one source of init_from; give init_from")
        if self.init_from and not algo.has_population:
            raise ConfigError(f"init_from starts the GA from saved populations; {self.algorithm} has no population")
        self.sim_config()
        self.sim_params()
        return self

    def trial_groups(self) -> tuple[int, ...]:
        """The group sizes of the trials: ``(n_robots,)`` for the paper's set."""
        if self.trial_set == "paper":
            return (self.n_robots,)
        return tuple(self.group_sizes) or FIG2A_GROUPS

    def paper_trial_groups(self) -> tuple[int, ...]:
        """The group sizes of the paper trials (the circle start around the
        configured object): ``(n_robots,)`` unless ``paper_groups`` names others."""
        return tuple(self.paper_groups) or (self.n_robots,)

    def worst_trials(self) -> int:
        """How many of a genotype's trials its fitness averages: the worst
        ``ceil(fitness_worst x trials)`` (all of them at 1)."""
        return max(1, math.ceil(self.fitness_worst * self.trials - 1e-9))

    def grid_trials(self) -> int:
        """How many of the generation's trials come from the Fig. 2a grid."""
        if self.trial_set == "paper":
            return 0
        return self.trials - self.paper_trials

    def sim_config(self) -> SimConfig:
        return SimConfig(
            n_robots=self.n_robots,
            substeps=self.substeps,
            iterations=self.iterations,
            friction_nx=self.friction_nx,
            friction_ny=self.friction_ny,
            ground=self.ground,
            walls=False,
        ).validate()

    def sim_params(self):
        return default_params(
            obj_length=self.obj_length, obj_mass=self.obj_mass, success_distance=self.success_distance,
            **dict(self.world),
        )

    def ga(self) -> GAParams:
        return GAParams(self.n_elite, self.n_parents, self.crossover, self.mutation_rate, self.mutation_sigma)

    def es(self) -> ESParams:
        return ESParams(self.es_sigma, self.es_learning_rate, self.es_weight_decay, self.es_optimizer)

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["disable_sensors"] = list(self.disable_sensors)
        d["group_sizes"] = list(self.group_sizes)
        d["paper_groups"] = list(self.paper_groups)
        d["world"] = dict(self.world)
        return d

    @classmethod
    def from_json(cls, d: dict) -> "EvoConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ConfigError(f"unknown config field(s): {', '.join(sorted(unknown))}")
        d = dict(d)
        if "disable_sensors" in d:
            d["disable_sensors"] = tuple(d["disable_sensors"])
        for name in ("group_sizes", "paper_groups"):  # paper_groups: absent before 0.8.2
            if name in d:
                d[name] = tuple(d[name])
        if "world" in d:  # absent before 0.8.3
            d["world"] = world_pairs(d["world"])
        return cls(**d)

    def replace(self, **changes) -> "EvoConfig":
        return dataclasses.replace(self, **changes)


_WORLD_BY = "by the evolution's own options (--length, --mass, --success-distance)"


def world_pairs(world: dict | None) -> tuple[tuple[str, float], ...]:
    """A world override ``{name: value}`` as :attr:`EvoConfig.world` holds it
    (checked, sorted by name)."""
    return tuple(check_world(world, _WORLD_BY).items())


#: Named starting points; flags override any field.
PRESETS = {
    # a few minutes on a 2-core laptop CPU: one run of the paper's setup
    # (100 genotypes x 12 trials of 900 steps, MODEL.md section 4) for 40
    # generations, 43.2 M env-steps (the README gives the measured time).
    "quick": EvoConfig(generations=40, trials=12, steps=900),
    # MODEL.md section 4: 20 runs x 3000 generations x 100 genotypes x 12 trials x 900 steps
    "paper": EvoConfig(
        runs=20, generations=3000, population=100, trials=12, steps=900, n_parents=60, checkpoint_every=50
    ),
}


def run_key(seed, run) -> jax.Array:
    """The key of run ``run`` (``seed`` an int or a traced integer)."""
    return jax.random.fold_in(jax.random.key(seed), run)


def run_keys(cfg: EvoConfig) -> jax.Array:
    """(R,) the keys of every run of ``cfg``."""
    return jnp.stack([run_key(cfg.seed, r) for r in range(cfg.runs)])


#: Columns of the per-generation statistics (stats.csv after run, generation).
STATS_COLUMNS = ("best", "mean", "std", "best_f1", "best_f2", "best_f3", "mean_f1", "mean_f2", "mean_f3")

#: The config fields that are inputs of the compiled program rather than part
#: of it (besides the seed, which enters through the run keys, and the object,
#: which enters through the SimParams): the built-in strategies' rates
#: (``strategy.rate_fields()`` adds those of strategies registered later).
RATE_FIELDS = strategy.rate_fields()


class ProgramInputs(NamedTuple):
    """What a generation program takes besides the states and run keys."""

    params: SimParams  # the world (object length and mass, success distance, ...)
    rates: dict  # RATE_FIELDS -> float32 scalars


def program_inputs(cfg: EvoConfig) -> ProgramInputs:
    """The traced inputs of ``cfg``'s generation program.

    ``params`` (SimParams) are passed in rather than built inside the
    program: as traced inputs they also keep XLA from constant-folding the
    whole simulator, which makes compilation minutes slower."""
    return ProgramInputs(cfg.sim_params(), {f: jnp.float32(getattr(cfg, f)) for f in strategy.rate_fields()})


def evaluate_generation(key: jax.Array, pop: jnp.ndarray, params: SimParams, cfg: EvoConfig) -> jnp.ndarray:
    """Fitness components (P, 3) = mean f1, f2, f3 of every genotype over the
    generation's shared trials (fitness = f1 + f2 - f3); with
    ``cfg.fitness_worst`` < 1, over its worst trials (:func:`worst_trials_mean`),
    mixed with the mean over all by ``cfg.fitness_mean_share``."""
    mask = input_mask(cfg)
    comps = []
    if cfg.trial_set in GRID_TRIAL_SETS:
        for n, (keys, bodies, trial_params) in fig2a_trials(key, params, cfg).items():
            sim = cfg.sim_config().replace(n_robots=n)
            final = run_population(keys, bodies, pop, trial_params, sim, policies.CTRNN, cfg.steps, mask,
                                   share=cfg.runs, params_batched=True)
            comp = fitness_components(final, cfg.steps)
            # f1 sums over the robots: scaled to the reference group (n_robots)
            # so that every trial weighs as one of the paper's
            comps.append(comp * jnp.array([cfg.n_robots / n, 1.0, 1.0]))
    paper = cfg.trials - cfg.grid_trials()
    # "mixed" keys its paper trials apart from the grid's (fold_in 0 is no
    # group size); "paper" keeps the paper's keys as they always were
    paper_key = key if cfg.trial_set == "paper" else jax.random.fold_in(key, 0)
    groups = cfg.paper_trial_groups() if paper else ()
    for n in groups:
        sim = cfg.sim_config().replace(n_robots=n)
        # n_robots alone (paper_groups empty or just that) keeps the keys of
        # before paper_groups existed; other groups draw theirs per size
        one = groups == (cfg.n_robots,)
        keys = jax.random.split(paper_key if one else jax.random.fold_in(paper_key, n), paper // len(groups))
        p = params if n == cfg.n_robots else params.replace(obj_mass=params.obj_mass * (n / cfg.n_robots))
        bodies = jax.vmap(lambda k, p=p, sim=sim: scenarios.evolution_start(k, p, sim))(keys)
        final = run_population(keys, bodies, pop, p, sim, policies.CTRNN, cfg.steps, mask, share=cfg.runs)
        comp = fitness_components(final, cfg.steps)
        comps.append(comp if n == cfg.n_robots else comp * jnp.array([cfg.n_robots / n, 1.0, 1.0]))
    comps = jnp.concatenate(comps, -2)  # (P, E, 3)
    if cfg.fitness_worst == 1.0:
        return jnp.mean(comps, -2)
    worst = worst_trials_mean(comps, cfg.worst_trials())
    w = cfg.fitness_mean_share
    return (1.0 - w) * worst + w * jnp.mean(comps, -2) if w else worst


def input_mask(cfg: EvoConfig):
    """The (15,) mask of the inputs ``cfg.disable_sensors`` zeroes, or None."""
    return sensor_mask(cfg.disable_sensors) if cfg.disable_sensors else None


def table1_bonus(contrast_scores: jnp.ndarray, comp: jnp.ndarray, cfg: EvoConfig) -> jnp.ndarray:
    """(P,) fitness bonus of :mod:`contrast`: ``table1_weight`` x the
    contrast (P,) (at most ``table1_cap`` when the cap is on), gated by
    min(1, f2 / ``table1_gate``) with f2 the genotypes' fitness components
    ``comp`` (P, 3) when the gate is on."""
    c = jnp.minimum(contrast_scores, cfg.table1_cap) if cfg.table1_cap else contrast_scores
    bonus = cfg.table1_weight * c
    if cfg.table1_gate:
        bonus = bonus * jnp.minimum(1.0, comp[:, 1] / cfg.table1_gate)
    return bonus


def worst_trials_mean(comps: jnp.ndarray, k: int) -> jnp.ndarray:
    """Mean components (..., 3) over each genotype's worst ``k`` of its
    trials (..., E, 3), ranked by trial fitness f1 + f2 - f3 (ties: the
    earlier trial counts as worse). Fitness, linear in the components, is
    then the mean trial fitness of those trials."""
    f = comps[..., 0] + comps[..., 1] - comps[..., 2]
    idx = jnp.argsort(f, axis=-1, stable=True)[..., :k]
    return jnp.mean(jnp.take_along_axis(comps, idx[..., None], axis=-2), -2)


def fig2a_trials(key: jax.Array, params: SimParams, cfg: EvoConfig) -> dict:
    """The trials of one generation under ``trial_set`` "fig2a" (a named
    deviation from the paper's evolution, MODEL.md section 4): for every
    group size N of :meth:`EvoConfig.trial_groups`, ``trials / len(sizes)``
    trials, each with an object drawn from the Fig. 2a grid (length 30 or
    40 cm, mass N x 150 g or N x 163.3 g, each with probability 1/2) and the
    grid's start (half the group in front of each long side, or of each
    short side, with probability 1/2; :func:`scenarios.side_start`).
    Everything else is the evolution's: the boundless plane, ``cfg.steps``
    steps, the trial ends at ``success_distance``.

    Under "mixed" the grid trials are ``trials - paper_trials``.

    Returns ``{N: (keys (E_N,), bodies, params with leading axis E_N)}``.
    ``params`` supplies everything but the object length and mass."""
    sizes = cfg.trial_groups()
    per = cfg.grid_trials() // len(sizes)
    out = {}
    for n in sizes:
        sim = cfg.sim_config().replace(n_robots=n)
        split = jax.vmap(lambda k: jax.random.split(k, 5))(jax.random.split(jax.random.fold_in(key, n), per))
        keys, k_len, k_mass, k_side, k_pose = (split[:, i] for i in range(5))
        draw = jax.vmap(jax.random.bernoulli)
        length = jnp.where(draw(k_len), OBJECT_LENGTHS[1], OBJECT_LENGTHS[0])
        mass = n * jnp.where(draw(k_mass), MASS_PER_ROBOT[1], MASS_PER_ROBOT[0])
        trial_params = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (per,) + x.shape), params)
        trial_params = trial_params.replace(obj_length=length.astype(jnp.float32), obj_mass=mass.astype(jnp.float32))

        def start(k, p, side, sim=sim):
            return scenarios.side_start(k, p, sim, side)

        along = jax.vmap(partial(start, side="long"))(k_pose, trial_params)
        across = jax.vmap(partial(start, side="short"))(k_pose, trial_params)
        on_long = draw(k_side)
        bodies = jax.tree_util.tree_map(
            lambda a, b: jnp.where(on_long.reshape((per,) + (1,) * (a.ndim - 1)), a, b), along, across)
        out[n] = (keys, bodies, trial_params)
    return out


def ask(key: jax.Array, state, cfg: EvoConfig, rates: dict | None = None) -> jnp.ndarray:
    """The genotypes (P, 165) one run evaluates this generation (the
    strategy's ``ask``: the GA's state is its population; the ES samples
    around its mean). ``rates``: :attr:`ProgramInputs.rates` (default: ``cfg``'s)."""
    rates = program_inputs(cfg).rates if rates is None else rates
    return strategy.get(cfg.algorithm).ask(key, state, cfg, rates)


def tell(key: jax.Array, state, fitness: jnp.ndarray, cfg: EvoConfig, rates: dict | None = None):
    """The next state of one run from the fitness (P,) of ``ask(key, state)``."""
    rates = program_inputs(cfg).rates if rates is None else rates
    return strategy.get(cfg.algorithm).tell(key, state, fitness, cfg, rates)


def generation_step(state, gen: jnp.ndarray, rkey: jax.Array, inputs: ProgramInputs, cfg: EvoConfig):
    """One generation of one run: evaluate the genotypes of ``state`` (the
    GA: its population (P, 165)), then breed (or, the ES, move the mean).

    Returns ``(next_state, (stats, best_genotype))`` with ``stats`` the
    ``STATS_COLUMNS``."""
    k = jax.random.fold_in(rkey, gen)
    k_eval, k_ga = jax.random.split(k)
    pop = ask(k_ga, state, cfg, inputs.rates)
    comp = evaluate_generation(k_eval, pop, inputs.params, cfg)
    fit = comp[:, 0] + comp[:, 1] - comp[:, 2]
    if cfg.table1_trials:  # a named deviation: pay for Table 1's contrast (evolution/contrast.py)
        fit = fit + table1_bonus(contrast.scores(k_eval, pop, inputs.params, cfg, input_mask(cfg)), comp, cfg)
    best = jnp.argmax(fit)
    row = jnp.concatenate([jnp.stack([fit[best], jnp.mean(fit), jnp.std(fit)]), comp[best], jnp.mean(comp, 0)])
    stats = (row, pop[best])
    return tell(k_ga, state, fit, cfg, inputs.rates), stats


#: Listeners of finished generations (innermost last); see :func:`reporting`.
_LISTENERS: list = []


def _generation_done(g) -> None:
    if _LISTENERS:
        _LISTENERS[-1](int(g))


@contextlib.contextmanager
def reporting(on_generation):
    """Within this block, programs compiled with ``tick=True`` call
    ``on_generation(g)`` on the host as each generation ``g`` finishes (once
    per device that runs a share of it): the progress bar of
    ``rundir.evolve``. Outside any block the ticks do nothing."""
    _LISTENERS.append(on_generation)
    try:
        yield
    finally:
        _LISTENERS.remove(on_generation)


@partial(jax.jit, static_argnames=("cfg", "length", "tick"))
def evolve_chunk(states, start: jnp.ndarray, rkeys: jax.Array, inputs: ProgramInputs, cfg: EvoConfig, length: int,
                 tick: bool = False):
    """``length`` generations of every run, as one program.

    ``states`` every run's algorithm state (leading axis R; the GA:
    populations (R, P, 165)), ``rkeys`` (R,) run keys, ``start`` the first
    generation index, ``inputs`` from :func:`program_inputs`. Returns the
    states after the chunk and per-generation stats with leading axes (R,
    length). ``tick``: report each finished generation to the host
    (:func:`reporting`; the loop counter only, no data, so the results are
    the same bits)."""

    def one_run(state, rkey):
        def body(s, g):
            out = generation_step(s, g, rkey, inputs, cfg)
            if tick:
                jax.debug.callback(_generation_done, g)
            return out

        return jax.lax.scan(body, state, start + jnp.arange(length))

    return jax.vmap(one_run)(states, rkeys)


#: Compiled generation programs of this process, keyed by what fixes the
#: program: the config without the fields that are its inputs (seed, object,
#: rates) or never enter it (generations, checkpoint_every, keep_every,
#: migration between the chunks: the chunk length
#: is its own key), the chunk length, and the shapes and placement of the
#: inputs. A second run with another seed, mutation rate, object mass or
#: length, or world (they enter through the SimParams input) reuses the program.
_PROGRAMS: dict = {}


def release_programs() -> None:
    """Forget this process's compiled generation programs (the next call of
    each recompiles it; ``jaxtransport.release_compiled`` calls this)."""
    _PROGRAMS.clear()


#: Where each EvoConfig field acts, in one place (as Jax2D marks its tiers).
#: "traced": an input of the compiled generation program (the seed through the
#: run keys; the object, the success distance and the world through the
#: SimParams; the strategies' rates, ``strategy.rate_fields()``, are traced
#: too). "host": acts outside the program, before the run or between its
#: compiled chunks (how long, checkpoints, kept populations, migration, the
#: start). Every other field is "static": it fixes shapes, loop lengths or
#: branches, and another value compiles another program.
TRACED_FIELDS = ("seed", "obj_length", "obj_mass", "success_distance", "world")
HOST_FIELDS = ("generations", "checkpoint_every", "keep_every", "migrate_every", "migrants", "init_from",
               "init_islands", "init_generations")


def field_tier(name: str) -> str:
    """"traced", "host" or "static" for an EvoConfig field (:data:`TRACED_FIELDS`)."""
    if name not in {f.name for f in dataclasses.fields(EvoConfig)}:
        raise ConfigError(f"EvoConfig has no field {name!r}")
    if name in TRACED_FIELDS or name in strategy.rate_fields():
        return "traced"
    return "host" if name in HOST_FIELDS else "static"


def program_config(cfg: EvoConfig) -> EvoConfig:
    """``cfg`` with every field that does not fix the compiled program (the
    traced and host tiers) set to its default."""
    base = EvoConfig()
    return cfg.replace(**{f.name: getattr(base, f.name) for f in dataclasses.fields(EvoConfig)
                          if field_tier(f.name) != "static"})


def compiled_chunk(states, rkeys, inputs: ProgramInputs, cfg: EvoConfig, length: int, tick: bool = False):
    """The compiled :func:`evolve_chunk` for these inputs (compiled once per
    process); call it as ``program(states, start, rkeys, inputs)``."""
    spec = lambda x: (x.shape, str(x.dtype), str(getattr(x, "sharding", None)))  # noqa: E731
    key = (program_config(cfg), length, tick,
           tuple(spec(x) for x in jax.tree_util.tree_leaves((states, rkeys, inputs))))
    if key not in _PROGRAMS:
        _PROGRAMS[key] = evolve_chunk.lower(states, jnp.int32(0), rkeys, inputs, program_config(cfg), length,
                                            tick).compile()
    return _PROGRAMS[key]


def initial_population(cfg: EvoConfig) -> jnp.ndarray:
    """(R, P, 165) uniform random genes, one independent stream per run."""
    keys = jnp.stack([jax.random.fold_in(run_key(cfg.seed, r), 0xFFFFFFFF) for r in range(cfg.runs)])
    return jax.vmap(lambda k: jax.random.uniform(k, (cfg.population, ctrnn.N_GENES)))(keys)


def initial_state(cfg: EvoConfig):
    """Every run's starting state (leading axis R) from its random population
    (the strategy's ``init``: the GA's state is that population; the ES's
    mean is its first genotype)."""
    algo = strategy.get(cfg.algorithm)
    return jax.vmap(lambda p: algo.init(cfg, p))(initial_population(cfg))


def shard_state(state, cfg: EvoConfig):
    """Place the runs' states across the devices (:func:`shard_population`
    for a population; another state along the runs axis when it divides,
    else as it is)."""
    if strategy.get(cfg.algorithm).has_population:
        return shard_population(state)
    return parallel.shard(state, 0)


def shard_population(x: jnp.ndarray) -> jnp.ndarray:
    """Place the populations (R, P, 165) across all visible devices: the runs
    axis when it divides evenly by the device count, else the genotypes axis
    (one run on a 2-core CPU: half the population per core), else unchanged.

    Runs and genotypes are independent; the GA's selection gathers one
    run's fitness values (P floats) across devices each generation. A
    different device count splits the batch differently, which can change
    float rounding (not the model), so runs record their device count."""
    if parallel.splits(x.shape[0]):
        return parallel.shard(x, 0)
    return parallel.shard(x, 1)


