"""The evolution run directory's format: create it, write and read its
config, checkpoint, statistics and kept populations. The driver that fills
it is :mod:`jaxtransport.io.driver`; where a run's starting populations come
from is :mod:`jaxtransport.io.sources`.

Run directory layout (all files written atomically):

* ``config.json``   full configuration and seed
* ``stats.csv``     run, generation, best, mean, std of the fitness, and the
  components f1, f2, f3 (mean over the trials) of the best genotype and
  averaged over the population (one row per run and generation); then, per
  bonus term of the objective, the best genotype's and the mean
  (``best_table1``, ``mean_table1``; ``engine.stats_columns``)
* ``best_genotypes-runKK.npy``  (generations, genes) for run KK: the best
  genotype of every generation (165 genes: the CTRNN). One file per run, so
  that a 3000-generation history stays ~2 MB a file; read them all with
  :func:`read_best`. A directory written before 0.13 holds one
  ``best_genotypes.npy`` of shape (runs, generations, genes) instead: it
  still loads, and resuming it writes the per-run files in its place
* ``checkpoint.npz`` populations (the ES: its mean and optimiser state),
  generation counter and the fitness statistics, every K generations; the
  best genotypes are not repeated there (since 0.12: they are the files
  above, written first), so a long run's daily commit stays small
* ``populations/gen-GGGGG.npz`` with ``keep_every`` K > 0: the state after
  generation G (entries as the checkpoint's, and ``done``), every K
  generations; ``init_from = "DIR@G"`` starts a new evolution from one
* ``fitness.png``   fitness curves; ``summary.json`` at the end
* ``init_populations.npy`` (runs, population, 165) the populations a run
  started with ``init_from`` began from (copied from that run directory, or
  pooled from several: :func:`jaxtransport.io.sources.initial_populations`)
"""

from __future__ import annotations

import json
import os
import shutil

import jax
import numpy as np

from jaxtransport import parallel
from jaxtransport.config import ConfigError
from jaxtransport.evolution import engine, objectives
from jaxtransport.evolution.engine import STATS_COLUMNS, EvoConfig, stats_columns
from jaxtransport.files import atomic_write, load_npy, npy_bytes, npz_bytes

FORMAT_VERSION = 1


#: what a resume may change (config.json is rewritten with the new values)
RESUMABLE = ("generations", "checkpoint_every", "keep_every")


def config_diff(a: EvoConfig, b: EvoConfig, ignore=RESUMABLE) -> list[str]:
    """The fields in which two configs differ, but for ``ignore``: by their
    flat names (``table1_trials``, ``keep_every``, ...), and ``objective``
    where the objectives differ in a part that has none (a registered one)."""
    da, db = a.flat(), b.flat()
    out = [k for k in da if k not in ignore and da[k] != db[k]]
    if a.objective != b.objective and not set(out) & set(objectives.LEGACY_FIELDS):
        out.append("objective")
    return out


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
        done, stats = int(z["done"]), z["stats"]
        best = z["best"] if "best" in z else _best_history(run_dir, done)
        # written before the fitness components (3 columns) or the bonus terms were recorded: NaN there
        width = len(stats_columns(cfg))
        if stats.ndim == 3 and stats.shape[2] < width:
            stats = np.concatenate([stats, np.full(stats.shape[:2] + (width - stats.shape[2],), np.nan, np.float32)], 2)
    except FileNotFoundError:
        raise ConfigError(f"{run_dir} has no checkpoint.npz to resume from") from None
    except Exception as e:  # zip/npy format errors, missing entries
        raise ConfigError(f"{path} is corrupt: {e}") from None
    state = _checked_state(z, cfg, path)
    if stats.shape[:2] != (cfg.runs, done) or best.shape != (cfg.runs, done, cfg.n_genes):
        raise ConfigError(f"{path} does not match config.json (history {stats.shape[:2]} for {cfg.runs} runs x "
                          f"{done} generations)")
    return RunState(state, done, stats, best)




#: the best-genotype history of a run directory written before 0.13 (all runs in one file)
BEST_SINGLE = "best_genotypes.npy"


def best_path(run_dir: str, run: int) -> str:
    """Where ``run_dir`` keeps run ``run``'s best genotype of every generation."""
    return os.path.join(run_dir, f"best_genotypes-run{run:02d}.npy")


def best_files(run_dir: str) -> list[str]:
    """The per-run best-genotype files of ``run_dir``, in run order (checked to be runs 0..R-1)."""
    try:
        names = os.listdir(run_dir)
    except OSError:
        return []
    runs = {}
    for n in names:
        stem = n[len("best_genotypes-run"):-len(".npy")]
        if n.startswith("best_genotypes-run") and n.endswith(".npy") and stem.isdigit():
            runs[int(stem)] = os.path.join(run_dir, n)
    if runs and sorted(runs) != list(range(len(runs))):
        raise ConfigError(f"{run_dir} holds the best genotypes of runs {sorted(runs)}, not 0..{len(runs) - 1}")
    return [runs[r] for r in range(len(runs))]


def has_best(run_dir: str) -> bool:
    """Whether ``run_dir`` holds a best-genotype history (either form)."""
    return bool(best_files(run_dir)) or os.path.exists(os.path.join(run_dir, BEST_SINGLE))


def read_best(run_dir: str) -> np.ndarray:
    """``(runs, generations, genes)``: the best genotype of every generation
    of every run of ``run_dir``, from its per-run files or, for a directory
    written before 0.13, its one ``best_genotypes.npy``. The per-run files
    are written one after another, so after a crash between two of them the
    runs may differ in length: all are cut to the shortest (the checkpoint is
    written after the last, so it never runs past it)."""
    files = best_files(run_dir)
    if not files:
        path = os.path.join(run_dir, BEST_SINGLE)
        if not os.path.exists(path):
            raise ConfigError(f"{run_dir} is not a run directory (no best_genotypes-run00.npy ...)")
        best = load_npy(path)
        if best.ndim != 3:
            raise ConfigError(f"{path} has shape {best.shape}, not (runs, generations, genes)")
        return best
    parts = [load_npy(f) for f in files]
    for f, b in zip(files, parts):
        if b.ndim != 2 or b.shape[1] != parts[0].shape[1]:
            raise ConfigError(f"{f} has shape {b.shape}, not (generations, {parts[0].shape[1]})")
    g = min(b.shape[0] for b in parts)
    return np.stack([b[:g] for b in parts])


def write_best(run_dir: str, best: np.ndarray) -> None:
    """Write the best-genotype history ``(runs, generations, genes)`` as one
    file per run (each atomic), and remove a pre-0.13 ``best_genotypes.npy``
    it replaces."""
    for r in range(best.shape[0]):
        atomic_write(best_path(run_dir, r), npy_bytes(best[r]))
    single = os.path.join(run_dir, BEST_SINGLE)
    if os.path.exists(single):
        os.remove(single)


def _best_history(run_dir: str, done: int) -> np.ndarray:
    """The best genotypes of the first ``done`` generations (written before
    the checkpoint, so the files may hold generations past it: those are
    dropped)."""
    if not has_best(run_dir):
        raise ConfigError(f"{run_dir} has a checkpoint but no best genotypes (best_genotypes-run00.npy ...)")
    best = read_best(run_dir)
    if best.shape[1] < done:
        raise ConfigError(f"the best genotypes of {run_dir} hold {best.shape[1]} generations, the checkpoint {done}")
    return best[:, :done]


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









def write_outputs(run_dir: str, cfg: EvoConfig, st: RunState, plot: bool = True) -> None:
    """Best genotypes, checkpoint, statistics CSV and the fitness plot (each
    atomic; the best genotypes first, so a checkpoint never runs ahead of them)."""
    state = _state_arrays(st.state, cfg)
    write_best(run_dir, st.best)
    atomic_write(os.path.join(run_dir, "checkpoint.npz"), npz_bytes(**state, done=np.asarray(st.done), stats=st.stats))
    if cfg.hooks.keeps(st.done):
        os.makedirs(os.path.join(run_dir, "populations"), exist_ok=True)
        atomic_write(kept_path(run_dir, st.done), npz_bytes(**state, done=np.asarray(st.done)))
    columns = stats_columns(cfg)
    stats = st.stats
    if stats.shape[2] < len(columns):  # a history from before the bonus terms were recorded: NaN there
        stats = np.concatenate([stats, np.full(stats.shape[:2] + (len(columns) - stats.shape[2],), np.nan)], 2)
    lines = ["run,generation," + ",".join(columns)]
    for r in range(stats.shape[0]):
        for g in range(stats.shape[1]):
            lines.append(f"{r},{g}," + ",".join(f"{x:.6f}" for x in stats[r, g]))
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
    old = ["checkpoint.npz", "summary.json", "stats.csv", BEST_SINGLE, "fitness.png", "init_populations.npy"]
    if overwrite:
        old += [os.path.basename(f) for f in best_files(run_dir)]
    for name in old:
        if overwrite and os.path.exists(os.path.join(run_dir, name)):
            os.remove(os.path.join(run_dir, name))
    if overwrite:  # the kept populations of the run replaced
        shutil.rmtree(os.path.join(run_dir, "populations"), ignore_errors=True)
    meta = run_meta(cfg)
    atomic_write(os.path.join(run_dir, "config.json"), (json.dumps(meta, indent=2) + "\n").encode())




def load_stats(run_dir: str, components: bool = False) -> np.ndarray:
    """(runs, generations, 3) best/mean/std from stats.csv; with
    ``components`` every column it has, at least those of ``STATS_COLUMNS``
    (NaN where a run older than the components lacks them), in the order of
    :func:`stats_header`."""
    data = np.loadtxt(os.path.join(run_dir, "stats.csv"), delimiter=",", skiprows=1, ndmin=2)
    runs = int(data[:, 0].max()) + 1
    cols = data.shape[1] - 2
    out = data[:, 2:].reshape(runs, -1, cols)
    if not components:
        return out[:, :, :3]
    if cols < len(STATS_COLUMNS):
        out = np.concatenate([out, np.full(out.shape[:2] + (len(STATS_COLUMNS) - cols,), np.nan)], 2)
    return out


def stats_header(run_dir: str) -> tuple[str, ...]:
    """The names of stats.csv's columns after run and generation (those of
    ``load_stats(..., components=True)``)."""
    with open(os.path.join(run_dir, "stats.csv")) as f:
        names = tuple(f.readline().strip().split(",")[2:])
    return names + tuple(STATS_COLUMNS[len(names):])
