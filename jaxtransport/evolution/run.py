"""Evolutionary runs as compiled programs, with run directories and resume.

One generation of one run (build the generation's E trials, evaluate every
genotype on them, breed) is a pure function; a chunk of generations is a
``lax.scan`` over it, and independent runs are vmapped together, so the
paper's 20 runs x K generations are one compiled call. All randomness of run
``r`` at generation ``g`` comes from ``fold_in(fold_in(key(seed), r), g)``, so a
resumed run ends with the same bits as an uninterrupted one.

Run directory layout (all files written atomically):

* ``config.json``   full configuration and seed
* ``stats.csv``     run, generation, best, mean, std of the fitness, and the
  components f1, f2, f3 (mean over the trials) of the best genotype and
  averaged over the population (one row per run and generation)
* ``best_genotypes.npy``  (runs, generations, 165) best genotype of every generation
* ``checkpoint.npz`` populations (the ES: its mean and optimiser state) and
  generation counter, every K generations
* ``fitness.png``   fitness curves; ``summary.json`` at the end
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import ctrnn, parallel, policies, scenarios
from jaxtransport.config import ConfigError, SimConfig, default_params
from jaxtransport.evolution import es
from jaxtransport.evolution.es import ESParams
from jaxtransport.evolution.ga import GAParams, next_generation
from jaxtransport.files import atomic_write, npy_bytes, npz_bytes
from jaxtransport.fitness import fitness_components
from jaxtransport.rollout import run_population
from jaxtransport.sensors import SENSOR_SLICES, sensor_mask

FORMAT_VERSION = 1
#: "ga": the paper's GA (evolution/ga.py); "openai-es": evolution/es.py
ALGORITHMS = ("ga", "openai-es")
ES_FIELDS = ("es_sigma", "es_learning_rate", "es_weight_decay", "es_optimizer")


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

    def validate(self) -> "EvoConfig":
        ints = dict(runs=1, generations=1, population=2, trials=1, steps=1, n_robots=1, checkpoint_every=1)
        for name, lo in ints.items():
            if getattr(self, name) < lo:
                raise ConfigError(f"{name} must be >= {lo}, got {getattr(self, name)}")
        if self.algorithm == "ga" and not 0 <= self.n_elite < self.population:
            raise ConfigError(f"n_elite must be in [0, population), got {self.n_elite}")
        if self.algorithm == "ga" and not 1 <= self.n_parents <= self.population:
            raise ConfigError(f"n_parents must be in [1, population], got {self.n_parents}")
        for name in ("crossover", "mutation_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.mutation_sigma < 0:
            raise ConfigError(f"mutation_sigma must be >= 0, got {self.mutation_sigma}")
        for s in self.disable_sensors:
            if s not in SENSOR_SLICES:
                raise ConfigError(f"unknown sensor {s!r}; choose from {', '.join(SENSOR_SLICES)}")
        if self.algorithm not in ALGORITHMS:
            raise ConfigError(f"unknown algorithm {self.algorithm!r}; choose from {', '.join(ALGORITHMS)}")
        if self.algorithm == "ga":
            changed = [f for f in ES_FIELDS if getattr(self, f) != getattr(EvoConfig, f)]
            if changed:
                raise ConfigError(f"only the evolution strategy (algorithm openai-es) takes {', '.join(changed)}; "
                                  f"the GA does not")
        else:
            if self.population % 2:
                raise ConfigError(f"openai-es samples antithetic pairs: population must be even, got {self.population}")
            if not self.es_sigma > 0 or not self.es_learning_rate > 0 or self.es_weight_decay < 0:
                raise ConfigError("es_sigma and es_learning_rate must be > 0 and es_weight_decay >= 0")
            if self.es_optimizer not in es.OPTIMIZERS:
                raise ConfigError(f"unknown es_optimizer {self.es_optimizer!r}; choose from {', '.join(es.OPTIMIZERS)}")
        self.sim_config()
        self.sim_params()
        return self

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
            obj_length=self.obj_length, obj_mass=self.obj_mass, success_distance=self.success_distance
        )

    def ga(self) -> GAParams:
        return GAParams(self.n_elite, self.n_parents, self.crossover, self.mutation_rate, self.mutation_sigma)

    def es(self) -> ESParams:
        return ESParams(self.es_sigma, self.es_learning_rate, self.es_weight_decay, self.es_optimizer)

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["disable_sensors"] = list(self.disable_sensors)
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
        return cls(**d)

    def replace(self, **changes) -> "EvoConfig":
        return dataclasses.replace(self, **changes)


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


def run_key(seed: int, run: int) -> jax.Array:
    return jax.random.fold_in(jax.random.key(seed), run)


#: Columns of the per-generation statistics (stats.csv after run, generation).
STATS_COLUMNS = ("best", "mean", "std", "best_f1", "best_f2", "best_f3", "mean_f1", "mean_f2", "mean_f3")


def evaluate_generation(key: jax.Array, pop: jnp.ndarray, params, cfg: EvoConfig) -> jnp.ndarray:
    """Fitness components (P, 3) = mean f1, f2, f3 of every genotype over the
    generation's shared trials (fitness = f1 + f2 - f3).

    ``params`` (SimParams) is passed in rather than built here: as traced
    inputs they keep XLA from constant-folding the whole simulator, which
    makes compilation minutes slower."""
    sim = cfg.sim_config()
    keys = jax.random.split(key, cfg.trials)
    bodies = jax.vmap(lambda k: scenarios.evolution_start(k, params, sim))(keys)
    mask = sensor_mask(cfg.disable_sensors) if cfg.disable_sensors else None
    final = run_population(keys, bodies, pop, params, sim, policies.CTRNN, cfg.steps, mask, share=cfg.runs)
    return jnp.mean(fitness_components(final, cfg.steps), -2)


def ask(key: jax.Array, state, cfg: EvoConfig) -> jnp.ndarray:
    """The genotypes (P, 165) one run evaluates this generation: the GA's
    state is its population; the ES samples around its mean."""
    if cfg.algorithm == "ga":
        return state
    pop = es.ask(key, state, cfg.population, cfg.es())
    # one run on several devices: split its genotypes as the GA's are
    return pop if parallel.splits(cfg.runs) else parallel.constrain(pop, 0)


def tell(key: jax.Array, state, fitness: jnp.ndarray, cfg: EvoConfig):
    """The next state of one run from the fitness (P,) of ``ask(key, state)``."""
    if cfg.algorithm == "ga":
        return next_generation(key, state, fitness, cfg.ga())
    return es.tell(key, state, fitness, cfg.es())


def generation_step(state, gen: jnp.ndarray, rkey: jax.Array, params, cfg: EvoConfig):
    """One generation of one run: evaluate the genotypes of ``state`` (the
    GA: its population (P, 165)), then breed (or, the ES, move the mean).

    Returns ``(next_state, (stats, best_genotype))`` with ``stats`` the
    ``STATS_COLUMNS``."""
    k = jax.random.fold_in(rkey, gen)
    k_eval, k_ga = jax.random.split(k)
    pop = ask(k_ga, state, cfg)
    comp = evaluate_generation(k_eval, pop, params, cfg)
    fit = comp[:, 0] + comp[:, 1] - comp[:, 2]
    best = jnp.argmax(fit)
    row = jnp.concatenate([jnp.stack([fit[best], jnp.mean(fit), jnp.std(fit)]), comp[best], jnp.mean(comp, 0)])
    stats = (row, pop[best])
    return tell(k_ga, state, fit, cfg), stats


#: Called with the index of every generation the running chunk finishes
#: (from inside the compiled program, ``tick=True``): the progress bar.
_ON_GENERATION = None


def _generation_done(g) -> None:
    if _ON_GENERATION is not None:
        _ON_GENERATION(int(g))


@partial(jax.jit, static_argnames=("cfg", "length", "tick"))
def evolve_chunk(pops: jnp.ndarray, start: jnp.ndarray, rkeys: jax.Array, params, cfg: EvoConfig, length: int,
                 tick: bool = False):
    """``length`` generations of every run, as one program.

    ``pops`` (R, P, 165), ``rkeys`` (R,) run keys, ``start`` the first generation
    index. Returns the populations after the chunk and per-generation stats
    with leading axes (R, length). ``tick``: report each finished generation
    to the host (``_ON_GENERATION``; the loop counter only, no data, so the
    results are the same bits)."""

    def one_run(pop, rkey):
        def body(p, g):
            out = generation_step(p, g, rkey, params, cfg)
            if tick:
                jax.debug.callback(_generation_done, g)
            return out

        return jax.lax.scan(body, pop, start + jnp.arange(length))

    return jax.vmap(one_run)(pops, rkeys)


#: Compiled generation programs of this process, keyed by what fixes the
#: program: the config without the fields that never enter it (seed: the run
#: keys are inputs; generations, checkpoint_every: the chunk length is its own
#: key), the chunk length, and the shapes and placement of the inputs. A
#: second run with another seed or length reuses the program.
_PROGRAMS: dict = {}


def program_config(cfg: EvoConfig) -> EvoConfig:
    """``cfg`` with the fields that do not enter the compiled program set to fixed values."""
    return cfg.replace(seed=0, generations=1, checkpoint_every=1)


def compiled_chunk(pops, rkeys, params, cfg: EvoConfig, length: int, tick: bool = False):
    """The compiled :func:`evolve_chunk` for these inputs (compiled once per process)."""
    spec = lambda x: (x.shape, str(x.dtype), str(getattr(x, "sharding", None)))  # noqa: E731
    key = (program_config(cfg), length, tick,
           tuple(spec(x) for x in jax.tree_util.tree_leaves((pops, rkeys, params))))
    if key not in _PROGRAMS:
        _PROGRAMS[key] = evolve_chunk.lower(pops, jnp.int32(0), rkeys, params, program_config(cfg), length,
                                            tick).compile()
    return _PROGRAMS[key]


def initial_population(cfg: EvoConfig) -> jnp.ndarray:
    """(R, P, 165) uniform random genes, one independent stream per run."""
    keys = jnp.stack([jax.random.fold_in(run_key(cfg.seed, r), 0xFFFFFFFF) for r in range(cfg.runs)])
    return jax.vmap(lambda k: jax.random.uniform(k, (cfg.population, ctrnn.N_GENES)))(keys)


def initial_state(cfg: EvoConfig):
    """Every run's starting state (leading axis R): the GA's random
    populations; the ES's mean is the first genotype of that population."""
    pops = initial_population(cfg)
    if cfg.algorithm == "ga":
        return pops
    return jax.vmap(lambda m: es.init(m, cfg.es()))(pops[:, 0])


def shard_state(state, cfg: EvoConfig):
    """Place the runs' states across the devices (:func:`shard_population`
    for the GA; the ES's mean and optimiser state along the runs axis when
    it divides, else as they are)."""
    if cfg.algorithm == "ga":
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


# --- run directories ---------------------------------------------------------


def config_diff(a: EvoConfig, b: EvoConfig, ignore=("generations", "checkpoint_every")) -> list[str]:
    da, db = a.to_json(), b.to_json()
    return [k for k in da if k not in ignore and da[k] != db[k]]


def load_config(run_dir: str) -> EvoConfig:
    path = os.path.join(run_dir, "config.json")
    try:
        with open(path) as f:
            d = json.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{run_dir} is not a run directory (no config.json)") from None
    except json.JSONDecodeError as e:
        raise ConfigError(f"{path} is corrupt: {e}") from None
    if d.get("format") != FORMAT_VERSION:
        raise ConfigError(f"{path} has format {d.get('format')!r}, expected {FORMAT_VERSION}")
    return EvoConfig.from_json(d["config"])


class RunState:
    """What a checkpoint holds: the algorithm's state of every run (the GA:
    populations (R, P, 165)), generations done, history."""

    def __init__(self, state, done, stats, best):
        self.state = state  # GA: (R, P, 165); ES: es.ESState with leading axis R
        self.done = done  # generations completed
        self.stats = stats  # (R, done, len(STATS_COLUMNS))
        self.best = best  # (R, done, 165)

    @property
    def pops(self):
        """The GA's populations (R, P, 165)."""
        return self.state


def _state_arrays(state, cfg: EvoConfig) -> dict:
    """The checkpoint entries of an algorithm state: ``pops`` for the GA (as
    ever), ``state_0``, ``state_1``, ... (its pytree leaves) for the ES."""
    if cfg.algorithm == "ga":
        return {"pops": np.asarray(state)}
    return {f"state_{i}": np.asarray(x) for i, x in enumerate(jax.tree_util.tree_leaves(state))}


def _state_from(z, cfg: EvoConfig):
    """The algorithm state of ``cfg`` from checkpoint entries, shapes checked."""
    template = jax.eval_shape(lambda: initial_state(cfg))
    leaves, tree = jax.tree_util.tree_flatten(template)
    names = ["pops"] if cfg.algorithm == "ga" else [f"state_{i}" for i in range(len(leaves))]
    missing = [n for n in names if n not in z]
    if missing:
        raise ValueError(f"no {', '.join(missing)} (a checkpoint of another algorithm than {cfg.algorithm}?)")
    out = []
    for n, t in zip(names, leaves):
        x = z[n]
        if x.shape != t.shape:
            raise ValueError(f"{n} has shape {x.shape}, config.json implies {t.shape}")
        out.append(x.astype(t.dtype))
    return jax.tree_util.tree_unflatten(tree, out)


def load_checkpoint(run_dir: str, cfg: EvoConfig) -> RunState:
    path = os.path.join(run_dir, "checkpoint.npz")
    try:
        with np.load(path) as z:
            z = {k: z[k] for k in z.files}
        done, stats, best = int(z["done"]), z["stats"], z["best"]
        if stats.ndim == 3 and stats.shape[2] == 3:  # written before the fitness components were recorded
            stats = np.concatenate([stats, np.full(stats.shape[:2] + (len(STATS_COLUMNS) - 3,), np.nan, np.float32)], 2)
    except FileNotFoundError:
        raise ConfigError(f"{run_dir} has no checkpoint.npz to resume from") from None
    except Exception as e:  # zip/npy format errors, missing entries
        raise ConfigError(f"{path} is corrupt: {e}") from None
    try:
        state = _state_from(z, cfg)
    except ValueError as e:
        raise ConfigError(f"{path} does not match config.json: {e}") from None
    if stats.shape[:2] != (cfg.runs, done) or best.shape != (cfg.runs, done, ctrnn.N_GENES):
        raise ConfigError(f"{path} does not match config.json (history {stats.shape[:2]} for {cfg.runs} runs x "
                          f"{done} generations)")
    return RunState(state, done, stats, best)


def write_outputs(run_dir: str, cfg: EvoConfig, st: RunState, plot: bool = True) -> None:
    """Checkpoint, statistics CSV, best genotypes and the fitness plot (atomic)."""
    atomic_write(
        os.path.join(run_dir, "checkpoint.npz"),
        npz_bytes(**_state_arrays(st.state, cfg), done=np.asarray(st.done), stats=st.stats, best=st.best),
    )
    atomic_write(os.path.join(run_dir, "best_genotypes.npy"), npy_bytes(st.best))
    lines = ["run,generation," + ",".join(STATS_COLUMNS)]
    for r in range(st.stats.shape[0]):
        for g in range(st.stats.shape[1]):
            lines.append(f"{r},{g}," + ",".join(f"{x:.6f}" for x in st.stats[r, g]))
    atomic_write(os.path.join(run_dir, "stats.csv"), ("\n".join(lines) + "\n").encode())
    if plot and st.stats.shape[1] > 0:
        from jaxtransport.plots import fitness_curves

        fitness_curves(st.stats, os.path.join(run_dir, "fitness.png"), title=f"{cfg.runs} run(s), seed {cfg.seed}")


def run_meta(cfg: EvoConfig) -> dict:
    """What config.json holds: the full config, and the JAX version, backend
    and device count the run was made with (the split of its batches)."""
    from jaxtransport import __version__

    return {"format": FORMAT_VERSION, "config": cfg.to_json(), "jaxtransport": __version__, "jax": jax.__version__,
            "backend": jax.default_backend(), "devices": parallel.n_devices()}


def prepare_run_dir(run_dir: str, cfg: EvoConfig, overwrite: bool = False) -> None:
    """Create a fresh run directory; refuse to replace an existing run."""
    if os.path.exists(os.path.join(run_dir, "config.json")) and not overwrite:
        raise ConfigError(f"{run_dir} already holds a run; use --resume {run_dir} or --overwrite")
    os.makedirs(run_dir, exist_ok=True)
    for name in ("checkpoint.npz", "summary.json", "stats.csv", "best_genotypes.npy", "fitness.png"):
        if overwrite and os.path.exists(os.path.join(run_dir, name)):
            os.remove(os.path.join(run_dir, name))
    meta = run_meta(cfg)
    atomic_write(os.path.join(run_dir, "config.json"), (json.dumps(meta, indent=2) + "\n").encode())


def evolve(
    run_dir: str,
    cfg: EvoConfig,
    resume: bool = False,
    progress: bool = True,
    overwrite: bool = False,
    log=print,
) -> dict:
    """Run (or continue) an evolution in ``run_dir`` up to ``cfg.generations``.

    Returns the summary dict (also written to summary.json)."""
    if resume:
        saved = load_config(run_dir)
        diff = config_diff(saved, cfg)
        if diff:
            raise ConfigError(f"cannot resume {run_dir}: config differs in {', '.join(diff)}")
    cfg.validate()
    if resume:
        st = load_checkpoint(run_dir, saved)
        if cfg.generations != saved.generations or cfg.checkpoint_every != saved.checkpoint_every:
            meta = run_meta(cfg)
            atomic_write(os.path.join(run_dir, "config.json"), (json.dumps(meta, indent=2) + "\n").encode())
    else:
        prepare_run_dir(run_dir, cfg, overwrite)
        st = RunState(
            jax.tree_util.tree_map(np.asarray, initial_state(cfg)),
            0,
            np.zeros((cfg.runs, 0, len(STATS_COLUMNS)), np.float32),
            np.zeros((cfg.runs, 0, ctrnn.N_GENES), np.float32),
        )
    rkeys = jnp.stack([run_key(cfg.seed, r) for r in range(cfg.runs)])
    params = cfg.sim_params()
    pops = shard_state(jax.tree_util.tree_map(jnp.asarray, st.state), cfg)
    env_per_gen = cfg.runs * cfg.population * cfg.trials * cfg.steps
    total = cfg.generations
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, initial=st.done, unit="gen", dynamic_ncols=True)
        shown = {"done": st.done}

        def on_generation(g: int) -> None:
            # every device running a share of the runs reports; count each generation once
            if g + 1 > shown["done"]:
                bar.update(g + 1 - shown["done"])
                shown["done"] = g + 1

        global _ON_GENERATION
        _ON_GENERATION = on_generation
    t0 = time.time()
    run_env = 0
    while st.done < total:
        length = min(cfg.checkpoint_every - st.done % cfg.checkpoint_every, total - st.done)
        program = compiled_chunk(pops, rkeys, params, cfg, length, tick=bar is not None)
        tc = time.time()
        pops, (stats, best_g) = program(pops, jnp.int32(st.done), rkeys, params)
        stats = np.asarray(stats)
        best, mean = stats[..., 0], stats[..., 1]
        dt = time.time() - tc
        run_env += env_per_gen * length
        st = RunState(
            jax.tree_util.tree_map(np.asarray, pops),
            st.done + length,
            np.concatenate([st.stats, stats], 1),
            np.concatenate([st.best, np.asarray(best_g)], 1),
        )
        write_outputs(run_dir, cfg, st)
        if bar is not None:
            bar.update(st.done - bar.n)
            bar.set_postfix(best=f"{best[:, -1].max():.3f}", mean=f"{float(np.mean(mean[:, -1])):.3f}",
                            env_s=f"{env_per_gen * length / dt:.3g}")
    if bar is not None:
        bar.close()
        _ON_GENERATION = None
    wall = time.time() - t0
    path = os.path.join(run_dir, "summary.json")
    previous = {}
    if resume and os.path.exists(path):
        try:
            with open(path) as f:
                previous = json.load(f)
        except (OSError, json.JSONDecodeError):
            previous = {}
    if run_env == 0 and previous:  # nothing to run: nothing changes
        return {**previous, "env_steps": 0, "wall_seconds": 0.0, "env_steps_per_second": None}
    summary = {
        "run_dir": run_dir,
        "runs": cfg.runs,
        "generations": st.done,
        "best_fitness_per_run": [float(x) for x in st.stats[:, :, 0].max(1)],
        "final_best_per_run": [float(x) for x in st.stats[:, -1, 0]],
        "first_best_per_run": [float(x) for x in st.stats[:, 0, 0]],
        "env_steps": int(run_env),
        "wall_seconds": round(wall, 3),
        "env_steps_per_second": round(run_env / wall, 1) if wall > 0 and run_env else None,
        # over every invocation of this run directory (the wall time of those
        # that wrote a summary.json before this one)
        "total_env_steps": int(env_per_gen * st.done),
        "total_wall_seconds": round(float(previous.get("total_wall_seconds", previous.get("wall_seconds", 0.0)))
                                    + wall, 3),
        "backend": jax.default_backend(),
        "devices": len(jax.devices()),
    }
    atomic_write(path, (json.dumps(summary, indent=2) + "\n").encode())
    return summary


def load_stats(run_dir: str, components: bool = False) -> np.ndarray:
    """(runs, generations, 3) best/mean/std from stats.csv; with
    ``components`` every column of ``STATS_COLUMNS`` (NaN where a run older
    than the components lacks them)."""
    data = np.loadtxt(os.path.join(run_dir, "stats.csv"), delimiter=",", skiprows=1, ndmin=2)
    runs = int(data[:, 0].max()) + 1
    cols = data.shape[1] - 2
    out = data[:, 2:].reshape(runs, -1, cols)
    if not components:
        return out[:, :, :3]
    if cols < len(STATS_COLUMNS):
        out = np.concatenate([out, np.full(out.shape[:2] + (len(STATS_COLUMNS) - cols,), np.nan)], 2)
    return out
