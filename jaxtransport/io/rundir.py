"""Evolution run directories: create, checkpoint, resume, and the driver
:func:`evolve` that runs the compiled generation programs of
:mod:`jaxtransport.evolution.engine` chunk by chunk between checkpoints.

Run directory layout (all files written atomically):

* ``config.json``   full configuration and seed
* ``stats.csv``     run, generation, best, mean, std of the fitness, and the
  components f1, f2, f3 (mean over the trials) of the best genotype and
  averaged over the population (one row per run and generation)
* ``best_genotypes.npy``  (runs, generations, 165) best genotype of every generation
* ``checkpoint.npz`` populations (the ES: its mean and optimiser state) and
  generation counter, every K generations
* ``populations/gen-GGGGG.npz`` with ``keep_every`` K > 0: the state after
  generation G (entries as the checkpoint's, and ``done``), every K
  generations; ``init_from = "DIR@G"`` starts a new evolution from one
* ``fitness.png``   fitness curves; ``summary.json`` at the end
* ``init_populations.npy`` (runs, population, 165) the populations a run
  started with ``init_from`` began from (copied from that run directory, or
  pooled from several: :func:`initial_populations`)
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import ctrnn, parallel
from jaxtransport.config import ConfigError
from jaxtransport.evolution import contrast, engine, ga, strategy
from jaxtransport.evolution.engine import STATS_COLUMNS, EvoConfig
from jaxtransport.files import atomic_write, npy_bytes, npz_bytes, read_genotype_file

FORMAT_VERSION = 1


#: what a resume may change (config.json is rewritten with the new values)
RESUMABLE = ("generations", "checkpoint_every", "keep_every")


def config_diff(a: EvoConfig, b: EvoConfig, ignore=RESUMABLE) -> list[str]:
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
    """The checkpoint entries of an algorithm state, the same for every
    strategy: its pytree leaves as ``state_0``, ``state_1``, ... (the GA's
    one leaf is its populations)."""
    return {f"state_{i}": np.asarray(x) for i, x in enumerate(jax.tree_util.tree_leaves(state))}


def _state_from(z, cfg: EvoConfig):
    """The algorithm state of ``cfg`` from checkpoint entries, shapes checked.
    A GA checkpoint written before 0.9 names its populations ``pops``."""
    template = jax.eval_shape(lambda: engine.initial_state(cfg))
    leaves, tree = jax.tree_util.tree_flatten(template)
    names = [f"state_{i}" for i in range(len(leaves))]
    if "state_0" not in z and "pops" in z and len(leaves) == 1:
        names = ["pops"]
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


def _checked_state(z: dict, cfg: EvoConfig, path: str):
    """:func:`_state_from` with its mismatch as a ConfigError naming ``path``."""
    try:
        return _state_from(z, cfg)
    except ValueError as e:
        raise ConfigError(f"{path} does not match config.json: {e}") from None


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
    state = _checked_state(z, cfg, path)
    if stats.shape[:2] != (cfg.runs, done) or best.shape != (cfg.runs, done, ctrnn.N_GENES):
        raise ConfigError(f"{path} does not match config.json (history {stats.shape[:2]} for {cfg.runs} runs x "
                          f"{done} generations)")
    return RunState(state, done, stats, best)


def split_source(source: str) -> tuple[str, int | None, int | None]:
    """``"DIR#R@G"`` -> (DIR, R, G): run R of DIR (None: every run r of this
    evolution takes DIR's run r), at generation G (None: its last
    checkpoint); ``#R`` and ``@G`` are optional."""
    d, at, g = source.rpartition("@")
    if not at:
        d, gen = source, None
    elif not g.isdigit():
        raise ConfigError(f"--init-from: {source!r}: after '@' comes a generation number")
    else:
        gen = int(g)
    base, hashed, r = d.rpartition("#")
    if not hashed:
        return d, None, gen
    if not r.isdigit():
        raise ConfigError(f"--init-from: {source!r}: after '#' comes a run number")
    return base, int(r), gen


def init_sources(init_from: str) -> list[str]:
    """The sources of ``init_from``: one run directory, or several separated
    by commas (a pooled start, or islands), each normalised ("a/" is "a"),
    each with its "#R" (one run of it) and "@G" (the populations kept at
    generation G) if it has them."""
    out = []
    for s in init_from.split(","):
        if s.strip():
            d, r, g = split_source(s.strip())
            out.append(os.path.normpath(d) + ("" if r is None else f"#{r}") + ("" if g is None else f"@{g}"))
    return out


def kept_path(run_dir: str, generation: int) -> str:
    """Where ``run_dir`` keeps its populations after ``generation`` (``keep_every``)."""
    return os.path.join(run_dir, "populations", f"gen-{generation:05d}.npz")


def kept_generations(run_dir: str) -> list[int]:
    """The generations whose populations ``run_dir`` kept, in order."""
    try:
        names = os.listdir(os.path.join(run_dir, "populations"))
    except OSError:
        return []
    out = []
    for n in names:
        stem = n[len("gen-"):-len(".npz")]
        if n.startswith("gen-") and n.endswith(".npz") and stem.isdigit():
            out.append(int(stem))
    return sorted(out)


def load_kept(run_dir: str, cfg: EvoConfig, generation: int):
    """The algorithm state ``run_dir`` kept after ``generation``, shapes checked."""
    path = kept_path(run_dir, generation)
    try:
        with np.load(path) as z:
            z = {k: z[k] for k in z.files}
        done = int(z["done"])
    except FileNotFoundError:
        kept = kept_generations(run_dir)
        raise ConfigError(f"{run_dir} kept no populations at generation {generation} (kept: "
                          f"{', '.join(map(str, kept)) if kept else 'none; evolve with --keep-every K'})") from None
    except Exception as e:  # zip/npy format errors, missing entries
        raise ConfigError(f"{path} is corrupt: {e}") from None
    if done != generation:
        raise ConfigError(f"{path} holds generation {done}, not {generation}")
    return _checked_state(z, cfg, path)


def pool_shares(population: int, k: int) -> list[int]:
    """Rows of a pooled start taken from each of k populations: P/k each, the
    first P % k one more."""
    return [population // k + (i < population % k) for i in range(k)]


#: what ends a genotype file's name for ``init_from`` (the genotype sources
#: of ``results.load_genotype``: 165 genes, or K x 165, as .npy; a .json with
#: a "genotype" list, e.g. a champion.json or scripts/research/export_genotype.py's)
GENOTYPE_FILES = (".npy", ".json")


def is_genotype_file(source: str) -> bool:
    """Whether an ``init_from`` source names a genotype file, not a run directory."""
    return source.endswith(GENOTYPE_FILES) and not os.path.isdir(source)


#: stream of the mutation keys of a seeded start (apart from the runs' own keys)
_SEED_STREAM = 0x5EED


def read_genotypes(path: str) -> tuple[np.ndarray, int]:
    """``(genotypes (K, 165), generations done)`` of a genotype file: a .npy
    of one genotype or K of them, or a .json with a ``genotype`` list (or
    ``genotypes``, K lists) and, where it has one, the ``generation`` it was
    the best of (the generations done are that plus one; else 0)."""
    g, fields = read_genotype_file(path)
    gen = fields.get("generation")
    done = int(gen) + 1 if isinstance(gen, int) and gen >= 0 else 0
    g = g[None] if g.ndim == 1 else g
    if g.ndim != 2 or g.shape[0] < 1:
        raise ConfigError(f"{path}: expected 165 genes or K x 165, got shape {g.shape}")
    for row in g:
        ctrnn.check_genotype(row)
    return g, done


def seeded_populations(cfg: EvoConfig, path: str) -> tuple[np.ndarray, int]:
    """The populations (R, P, 165) a genotype file seeds, and the generations
    it had done: every run begins with the file's K genotypes unchanged (rows
    0..K-1, so its best is kept until a child beats it) and P - K mutants of
    them in turn (row i mutates genotype i mod K with the GA's
    ``mutation_rate`` and ``mutation_sigma``), each run's from its own key
    (``cfg.seed``): a lineage continued from one genotype, where the source
    kept no populations."""
    try:
        g, done = read_genotypes(path)
    except ConfigError as e:
        raise ConfigError(f"--init-from: {e}") from None
    if g.shape[0] > cfg.population:
        raise ConfigError(f"--init-from: {path} holds {g.shape[0]} genotypes, more than the "
                          f"{cfg.population} of a population")
    parents = jnp.asarray(g[np.arange(cfg.population - g.shape[0]) % g.shape[0]])
    pops = []
    for r in range(cfg.runs):
        key = jax.random.fold_in(engine.run_key(cfg.seed, r), _SEED_STREAM)
        children = ga.mutate(key, parents, cfg.mutation_rate, cfg.mutation_sigma)
        pops.append(np.concatenate([g, np.asarray(children, np.float32)], 0))
    return np.stack(pops), done


def initial_populations(cfg: EvoConfig) -> tuple[np.ndarray, int]:
    """The populations (R, P, 165) that ``cfg.init_from`` holds and the most
    generations any of its sources had done.

    One directory: the last checkpoint of its first ``cfg.runs`` runs
    (``DIR@G``: the populations it kept at generation G, which is then the
    generations it had done; ``DIR#R``: its run R for every run). Several
    (``A,B,C``): run r starts from run r of every directory (or the run
    ``#R`` names), pooled: the first P/k rows of each of the k populations
    (the first holding one more while P is not a multiple of k), in the
    order given. The rows of a saved GA population begin with its elites,
    best first (``ga.next_generation``), so each lineage brings its elites
    and then its newest children. With ``cfg.init_islands``: one source per
    run, run r starting from the whole population of the r-th (each naming
    its run, ``DIR#R``, unless its directory holds one run). A genotype
    file (.npy or .json) instead: :func:`seeded_populations`."""
    srcs = init_sources(cfg.init_from)
    islands = cfg.init_islands
    files = [s for s in srcs if is_genotype_file(s)]
    if files:
        if len(srcs) > 1 or islands:
            raise ConfigError(f"--init-from: a genotype file ({files[0]}) starts every run alone; "
                              "it pools with no other source")
        return seeded_populations(cfg, files[0])
    if not srcs:
        raise ConfigError(f"--init-from: no run directory in {cfg.init_from!r}")
    if len(set(srcs)) != len(srcs):
        raise ConfigError(f"--init-from: a run directory is named twice in {cfg.init_from}")
    if islands and len(srcs) != cfg.runs:
        raise ConfigError(f"--init-islands: {len(srcs)} source(s) for {cfg.runs} runs; name one per run")
    if not islands and len(srcs) > cfg.population:
        raise ConfigError(f"--init-from: {len(srcs)} run directories to pool into {cfg.population} genotypes")
    pops, done = [], 0
    for src in srcs:
        src, run, at = split_source(src)
        try:
            src_cfg = load_config(src)
        except ConfigError as e:
            raise ConfigError(f"--init-from: {e}") from None
        if not strategy.get(src_cfg.algorithm).has_population:
            raise ConfigError(f"--init-from: {src} is a run of {src_cfg.algorithm}, not of the GA")
        if src_cfg.population != cfg.population:
            raise ConfigError(f"--init-from: {src} has {src_cfg.population} genotypes per run, this run "
                              f"{cfg.population}")
        if run is not None and run >= src_cfg.runs:
            raise ConfigError(f"--init-from: {src} has {src_cfg.runs} run(s); it has no run {run}")
        if islands and run is None:
            if src_cfg.runs > 1:
                raise ConfigError(f"--init-islands: name the run of {src} (it has {src_cfg.runs}): "
                                  f"{src}#0 to {src}#{src_cfg.runs - 1}")
            run = 0
        if run is None and src_cfg.runs < cfg.runs:
            raise ConfigError(f"--init-from: {src} has {src_cfg.runs} run(s), fewer than the {cfg.runs} asked for")
        if at is None:
            st = load_checkpoint(src, src_cfg)
            state, src_done = st.state, st.done
        else:
            state, src_done = load_kept(src, src_cfg, at), at
        state = np.asarray(state, np.float32)
        if islands:
            pops.append(state[run][None])
        else:
            pops.append(state[: cfg.runs] if run is None else np.repeat(state[run][None], cfg.runs, 0))
        done = max(done, src_done)
    if islands:
        return np.concatenate(pops, 0), done
    shares = pool_shares(cfg.population, len(pops))
    return np.concatenate([p[:, :n] for p, n in zip(pops, shares)], 1), done


def write_outputs(run_dir: str, cfg: EvoConfig, st: RunState, plot: bool = True) -> None:
    """Checkpoint, statistics CSV, best genotypes and the fitness plot (atomic)."""
    state = _state_arrays(st.state, cfg)
    atomic_write(
        os.path.join(run_dir, "checkpoint.npz"),
        npz_bytes(**state, done=np.asarray(st.done), stats=st.stats, best=st.best),
    )
    atomic_write(os.path.join(run_dir, "best_genotypes.npy"), npy_bytes(st.best))
    if cfg.keep_every and st.done % cfg.keep_every == 0:
        os.makedirs(os.path.join(run_dir, "populations"), exist_ok=True)
        atomic_write(kept_path(run_dir, st.done), npz_bytes(**state, done=np.asarray(st.done)))
    lines = ["run,generation," + ",".join(STATS_COLUMNS)]
    for r in range(st.stats.shape[0]):
        for g in range(st.stats.shape[1]):
            lines.append(f"{r},{g}," + ",".join(f"{x:.6f}" for x in st.stats[r, g]))
    atomic_write(os.path.join(run_dir, "stats.csv"), ("\n".join(lines) + "\n").encode())
    if plot and st.stats.shape[1] > 0:
        from jaxtransport.viz.plots import fitness_curves

        fitness_curves(st.stats, os.path.join(run_dir, "fitness.png"), title=f"{cfg.runs} run(s), seed {cfg.seed}")


def run_meta(cfg: EvoConfig) -> dict:
    """What config.json holds: the full config, and the JAX version, backend
    and device count the run was made with (the split of its batches)."""
    from jaxtransport import __version__

    return {"format": FORMAT_VERSION, "config": cfg.to_json(), "jaxtransport": __version__, "jax": jax.__version__,
            "backend": jax.default_backend(), "devices": parallel.n_devices(), "processes": jax.process_count()}


def prepare_run_dir(run_dir: str, cfg: EvoConfig, overwrite: bool = False) -> None:
    """Create a fresh run directory; refuse to replace an existing run."""
    if os.path.exists(os.path.join(run_dir, "config.json")) and not overwrite:
        raise ConfigError(f"{run_dir} already holds a run; use --resume {run_dir} or --overwrite")
    os.makedirs(run_dir, exist_ok=True)
    for name in ("checkpoint.npz", "summary.json", "stats.csv", "best_genotypes.npy", "fitness.png",
                 "init_populations.npy"):
        if overwrite and os.path.exists(os.path.join(run_dir, name)):
            os.remove(os.path.join(run_dir, name))
    if overwrite:  # the kept populations of the run replaced
        shutil.rmtree(os.path.join(run_dir, "populations"), ignore_errors=True)
    meta = run_meta(cfg)
    atomic_write(os.path.join(run_dir, "config.json"), (json.dumps(meta, indent=2) + "\n").encode())


class Processes:
    """This process's part of a multi-process evolution (``jax.distributed``).

    With ``jax.process_count() == P`` processes, process ``k`` evolves the
    runs ``k * R / P`` to ``(k + 1) * R / P - 1`` on its own devices (runs are
    independent: nothing crosses processes inside a generation); after every
    chunk the processes gather the chunk's statistics, best genotypes and
    states (``multihost_utils.process_allgather``, a few kB per run), and
    process 0 alone writes the run directory. One process: everything is
    local and nothing is gathered."""

    def __init__(self, runs: int):
        self.count, self.index = jax.process_count(), jax.process_index()
        if runs % self.count:
            raise ConfigError(f"{runs} runs cannot be split over {self.count} processes; use a multiple of "
                              f"{self.count} runs")
        self.per = runs // self.count
        self.mine = range(self.index * self.per, (self.index + 1) * self.per)
        self.lead = self.index == 0

    def local(self, tree):
        """This process's runs of a pytree with a leading runs axis."""
        if self.count == 1:
            return tree
        return jax.tree_util.tree_map(lambda x: x[self.mine.start:self.mine.stop], tree)

    def gather(self, tree):
        """Every process's runs (leading axis) of ``tree``, in run order, as numpy arrays."""
        tree = jax.tree_util.tree_map(np.asarray, tree)
        if self.count == 1:
            return tree
        from jax.experimental import multihost_utils

        return jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:]),
                                      multihost_utils.process_allgather(tree))

    def flags(self, flag: bool) -> np.ndarray:
        """``flag`` of every process, in process order (one process: just its own)."""
        if self.count == 1:
            return np.array([flag])
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(np.int32(flag))).astype(bool)

    def any(self, flag: bool) -> bool:
        """Whether ``flag`` holds on any process (every process gets the same answer)."""
        return bool(self.flags(flag).any())

    def agree(self, error: Exception | None) -> None:
        """Raise ``error`` on every process if any process has one (so that no
        process waits for a gather that will never come)."""
        failed = self.flags(error is not None)
        if error is None and failed.any():
            error = ConfigError(f"process {int(np.argmax(failed))} of {self.count} failed (see its output)")
        if error is not None:
            raise error


def evolve(
    run_dir: str,
    cfg: EvoConfig,
    resume: bool = False,
    progress: bool = True,
    overwrite: bool = False,
    log=print,
    stop=None,
) -> dict:
    """Run (or continue) an evolution in ``run_dir`` up to ``cfg.generations``.

    Returns the summary dict (also written to summary.json). ``stop``: a
    callable asked after every chunk (every checkpoint): when it returns
    True the run stops there, at a checkpoint, and writes the summary of
    the generations done (``"stopped": true``); config.json keeps
    ``cfg.generations``, so a plain ``--resume`` continues to it (the CLI
    asks it on SIGTERM / Ctrl-C). Under
    ``jax.distributed`` with several processes, the runs are split over the
    processes (:class:`Processes`) and only process 0 writes ``run_dir``;
    ``resume`` then needs ``run_dir`` readable by every process."""
    procs = Processes(cfg.runs)
    error, st = None, None
    try:
        if resume:
            saved = load_config(run_dir)
            diff = config_diff(saved, cfg)
            if diff:
                raise ConfigError(f"cannot resume {run_dir}: config differs in {', '.join(diff)}")
        cfg.validate()
        if resume:
            st = load_checkpoint(run_dir, saved)
            if procs.lead and any(getattr(cfg, f) != getattr(saved, f) for f in RESUMABLE):
                meta = run_meta(cfg)
                atomic_write(os.path.join(run_dir, "config.json"), (json.dumps(meta, indent=2) + "\n").encode())
        else:
            if cfg.init_from:
                init, done = initial_populations(cfg)
                cfg = cfg.replace(init_generations=done)
            if procs.lead:
                prepare_run_dir(run_dir, cfg, overwrite)
                if cfg.init_from:
                    atomic_write(os.path.join(run_dir, "init_populations.npy"), npy_bytes(init))
            st = RunState(
                init if cfg.init_from else jax.tree_util.tree_map(np.asarray, engine.initial_state(cfg)),
                0,
                np.zeros((cfg.runs, 0, len(STATS_COLUMNS)), np.float32),
                np.zeros((cfg.runs, 0, ctrnn.N_GENES), np.float32),
            )
    except ConfigError as e:
        error = e
    procs.agree(error)
    # this process's runs: the program is the one of a config with that many runs
    local_cfg = cfg.replace(runs=procs.per)
    rkeys = jnp.stack([engine.run_key(cfg.seed, r) for r in procs.mine])
    inputs = engine.program_inputs(cfg)
    states = engine.shard_state(jax.tree_util.tree_map(jnp.asarray, procs.local(st.state)), local_cfg)
    env_per_gen = cfg.runs * cfg.population * cfg.trials * cfg.steps
    if cfg.table1_trials:  # the single-robot trials of evolution/contrast.py
        env_per_gen += cfg.runs * cfg.population * 2 * cfg.table1_trials * contrast.STEPS_60S
    total = cfg.generations
    bar = None
    if progress and procs.lead:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, initial=st.done, unit="gen", dynamic_ncols=True)

    def on_generation(g: int) -> None:
        # every device running a share of the runs reports; count each generation once
        if g + 1 > bar.n:
            bar.update(g + 1 - bar.n)

    t0 = time.time()
    run_env, stopped = 0, False
    with engine.reporting(on_generation) if bar is not None else contextlib.nullcontext():
        while st.done < total:
            length = min(cfg.checkpoint_every - st.done % cfg.checkpoint_every, total - st.done)
            program = engine.compiled_chunk(states, rkeys, inputs, local_cfg, length, tick=bar is not None)
            tc = time.time()
            states, (stats, best_g) = program(states, jnp.int32(st.done), rkeys, inputs)
            all_states, stats, best_g = procs.gather((states, stats, best_g))
            done = st.done + length
            if cfg.migrate_every and done % cfg.migrate_every == 0:
                # between chunks, before the checkpoint: a resume continues from the migrated populations
                all_states = np.asarray(ga.migrate(jnp.asarray(all_states), cfg.migrants))
                states = engine.shard_state(jnp.asarray(procs.local(all_states)), local_cfg)
            best, mean = stats[..., 0], stats[..., 1]
            dt = time.time() - tc
            run_env += env_per_gen * length
            st = RunState(
                all_states,
                done,
                np.concatenate([st.stats, stats], 1),
                np.concatenate([st.best, best_g], 1),
            )
            if procs.lead:
                write_outputs(run_dir, cfg, st)
            if bar is not None:
                bar.update(st.done - bar.n)
                bar.set_postfix(best=f"{best[:, -1].max():.3f}", mean=f"{float(np.mean(mean[:, -1])):.3f}",
                                env_s=f"{env_per_gen * length / dt:.3g}")
            # every process asks (a gather under several processes): a signal to any stops all
            if st.done < total and procs.any(stop is not None and bool(stop())):
                stopped = True
                break
    if bar is not None:
        bar.close()
    wall = time.time() - t0
    path = os.path.join(run_dir, "summary.json")
    previous = {}
    if resume and os.path.exists(path):
        try:
            with open(path) as f:
                previous = json.load(f)
        except (OSError, json.JSONDecodeError):
            previous = {}
    # nothing to run and the summary describes these files: nothing changes.
    # A summary of fewer generations is stale (an invocation killed after a
    # checkpoint past it, e.g. by a time limit) and is written anew below;
    # its total wall time then misses the killed invocation's.
    # (A summary of a stopped run names another target than a resume to its
    # generations: written anew too, as finished.)
    if (run_env == 0 and previous and previous.get("generations") == st.done
            and previous.get("target_generations", total) == total):
        return {**previous, "env_steps": 0, "wall_seconds": 0.0, "env_steps_per_second": None}
    summary = {
        "run_dir": run_dir,
        "runs": cfg.runs,
        "generations": st.done,
        "target_generations": total,
        "stopped": stopped,  # asked to stop (stop()) at the checkpoint st.done, short of total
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
        "devices": parallel.n_devices(),
        "processes": procs.count,
        "cpu": parallel.cpu_model(),  # of this invocation (a resume may run elsewhere)
    }
    if procs.lead:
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
