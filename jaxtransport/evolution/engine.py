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
resume, the progress bar) are :mod:`jaxtransport.io`.
"""

from __future__ import annotations

import contextlib
import dataclasses
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxtransport import parallel, policies
from jaxtransport.config import ConfigError, SimConfig, SimParams, check_world, default_params
from jaxtransport.evolution import objectives, strategy
from jaxtransport.evolution.es import ESParams
from jaxtransport.evolution.ga import GAParams
from jaxtransport.evolution.hooks import FIELDS as hooks_fields
from jaxtransport.evolution.hooks import Hooks
from jaxtransport.sensors import SENSOR_SLICES, sensor_mask

#: The built-in trial sets by name (``--trial-set``; :mod:`.objectives.trials`).
TRIAL_SETS = ("paper", "fig2a", "mixed")


@dataclasses.dataclass(frozen=True)
class EvoConfig:
    """Everything that defines an evolution (all of it is written to config.json).

    Each field acts in one tier (:func:`field_tier`): static (fixes the
    compiled program), traced (an input of it) or host (the driver's). The
    objective (trial set, aggregate, bonus terms) and the driver's hooks
    (start, islands, kept populations) are one field each; :meth:`replace`
    also takes their flat names (``trial_set=...``, ``init_from=...``; the
    CLI's flags)."""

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
    substeps: int = SimConfig.substeps
    iterations: int = SimConfig.iterations
    friction_nx: int = SimConfig.friction_nx
    friction_ny: int = SimConfig.friction_ny
    ground: str = SimConfig.ground
    #: a registered strategy (evolution/strategy.py): "ga" (the paper's) or
    #: "openai-es" (evolution/es.py, an optax optimiser on the search mean;
    #: the es_* fields apply to it only)
    algorithm: str = "ga"
    es_sigma: float = ESParams().sigma
    es_learning_rate: float = ESParams().learning_rate
    es_weight_decay: float = ESParams().weight_decay
    es_optimizer: str = ESParams().optimizer
    #: (C, a named deviation when not empty) the world changed from the
    #: calibrated model: (SimParams field, value) pairs sorted by name, e.g.
    #: (("mu_contact", 0.35),), for an evolution in a changed world (a
    #: sensitivity study of a modelling choice, a noise ablation). The
    #: object and the success distance stay the fields above. Written to
    #: config.json as a dict; champion selection, evaluate, behaviour and
    #: render read it back and run the run's genotypes in the same world.
    world: tuple[tuple[str, float], ...] = ()
    #: the evolved controller (:func:`jaxtransport.policies.controller`): "ctrnn"
    #: (the paper's), "mlp", "linear", or a user's "module:ATTRIBUTE"; ``hidden``
    #: its hidden units (None: the controller's default, the paper's 6 for the CTRNN)
    controller: str = "ctrnn"
    hidden: int | None = None
    #: what a genotype is scored on (:mod:`jaxtransport.evolution.objectives`;
    #: the paper's: its trials, the mean, no bonus)
    objective: objectives.Objective = objectives.Objective()
    #: the driver's hooks (:mod:`jaxtransport.evolution.hooks`: start, islands,
    #: kept populations; all off in the paper's protocol)
    hooks: Hooks = Hooks()

    def validate(self) -> "EvoConfig":
        ints = dict(runs=1, generations=1, population=2, trials=1, steps=1, n_robots=1, checkpoint_every=1)
        for name, lo in ints.items():
            if getattr(self, name) < lo:
                raise ConfigError(f"{name} must be >= {lo}, got {getattr(self, name)}")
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
        self.policy()
        self.objective.validate(self)
        self.hooks.validate(self, algo.has_population)
        self.sim_config()
        self.sim_params()
        return self

    def policy(self) -> policies.Policy:
        """The evolved controller (ConfigError for an unknown one or a bad ``hidden``)."""
        return policies.controller(self.controller, self.hidden)

    @property
    def n_genes(self) -> int:
        """Genes of a genotype of the evolved controller (the paper's CTRNN: 165)."""
        return self.policy().n_genes

    def input_mask(self):
        """The (15,) mask of the inputs ``disable_sensors`` zeroes, or None."""
        return sensor_mask(self.disable_sensors) if self.disable_sensors else None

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
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["disable_sensors"] = list(self.disable_sensors)
        d["world"] = dict(self.world)
        d["objective"] = self.objective.to_json()
        d["hooks"] = self.hooks.to_json()
        return d

    @classmethod
    def from_json(cls, d: dict) -> "EvoConfig":
        """From config.json's ``config``: this version's, or one before 0.10
        with the objective and the hooks as flat fields (read as such)."""
        d = dict(d)
        flat = {k: d.pop(k) for k in list(d) if k in objectives.LEGACY_FIELDS or k in hooks_fields}
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ConfigError(f"unknown config field(s): {', '.join(sorted(unknown))}")
        if "disable_sensors" in d:
            d["disable_sensors"] = tuple(d["disable_sensors"])
        if "world" in d:  # absent before 0.8.3
            d["world"] = world_pairs(d["world"])
        if "objective" in d:
            d["objective"] = objectives.Objective.from_json(d["objective"])
        if "hooks" in d:
            d["hooks"] = Hooks.from_json(d["hooks"])
        return cls(**d).replace(**flat) if flat else cls(**d)

    def replace(self, **changes) -> "EvoConfig":
        """A copy with ``changes``: fields, or the flat names of the
        objective's built-in parts (``trial_set``, ``group_sizes``,
        ``paper_trials``, ``paper_groups``, ``fitness_worst``,
        ``fitness_mean_share``, ``table1_trials``, ``table1_weight``,
        ``table1_gate``, ``table1_cap``) and of the hooks (``init_from``,
        ``init_islands``, ``init_generations``, ``migrate_every``,
        ``migrants``, ``keep_every``)."""
        obj = {k: changes.pop(k) for k in list(changes) if k in objectives.LEGACY_FIELDS}
        hk = {k: changes.pop(k) for k in list(changes) if k in hooks_fields}
        if obj:
            changes["objective"] = objectives.from_legacy(obj, changes.get("objective", self.objective))
        if hk:
            changes["hooks"] = dataclasses.replace(changes.get("hooks", self.hooks), **hk)
        return dataclasses.replace(self, **changes)

    def flat(self) -> dict:
        """config.json's fields with the objective's and the hooks' as flat
        names (their form before 0.10; lists for tuples): the form a card's
        deviations and ``config_diff`` compare."""
        d = self.to_json()
        del d["objective"]
        d.update({k: list(v) if isinstance(v, tuple) else v for k, v in self.objective.legacy().items()})
        d.update(d.pop("hooks"))
        return d

    @property
    def trial_set(self) -> str:
        """The name of the objective's trial set (``--trial-set``)."""
        return self.objective.trials.name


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


#: Columns of the per-generation statistics (stats.csv after run, generation);
#: an objective with bonus terms adds two per term (:func:`stats_columns`).
STATS_COLUMNS = ("best", "mean", "std", "best_f1", "best_f2", "best_f3", "mean_f1", "mean_f2", "mean_f3")


def stats_columns(cfg: EvoConfig) -> tuple[str, ...]:
    """stats.csv's columns for ``cfg``: :data:`STATS_COLUMNS`, then
    ``best_NAME``, ``mean_NAME`` for every bonus term of its objective."""
    return STATS_COLUMNS + cfg.objective.stats_columns()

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
    """Fitness components (P, 3) = f1, f2, f3 of every genotype over the
    generation's shared trials, aggregated (the paper's: the mean; fitness
    = f1 + f2 - f3): ``cfg.objective.components`` without the bonus terms."""
    return cfg.objective.components(key, pop, params, cfg)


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
    GA: its population (P, 165)) on the objective, then breed (or, the ES,
    move the mean).

    Returns ``(next_state, (stats, best_genotype))`` with ``stats`` the
    columns of :func:`stats_columns`."""
    k = jax.random.fold_in(rkey, gen)
    k_eval, k_ga = jax.random.split(k)
    pop = ask(k_ga, state, cfg, inputs.rates)
    fit, comp, terms = cfg.objective.evaluate(k_eval, pop, inputs.params, cfg)
    best = jnp.argmax(fit)
    parts = [jnp.stack([fit[best], jnp.mean(fit), jnp.std(fit)]), comp[best], jnp.mean(comp, 0)]
    if terms.shape[0]:  # per bonus term: the best genotype's and the mean
        parts.append(jnp.stack([terms[:, best], jnp.mean(terms, 1)], 1).reshape(-1))
    stats = (jnp.concatenate(parts), pop[best])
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
    ``io.driver.evolve``. Outside any block the ticks do nothing."""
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
HOST_FIELDS = ("generations", "checkpoint_every", "hooks")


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
    """(R, P, G) uniform random genes (G = ``cfg.n_genes``, 165 for the
    paper's CTRNN), one independent stream per run."""
    keys = jnp.stack([jax.random.fold_in(run_key(cfg.seed, r), 0xFFFFFFFF) for r in range(cfg.runs)])
    return jax.vmap(lambda k: jax.random.uniform(k, (cfg.population, cfg.n_genes)))(keys)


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


