"""The evolution driver: :func:`evolve` runs the compiled generation programs
of :mod:`jaxtransport.evolution.engine` chunk by chunk between checkpoints,
with a progress bar, the driver's hooks (``cfg.hooks``: start, islands, kept
populations), stop-at-checkpoint and several processes (:class:`Processes`).
The files it writes are :mod:`jaxtransport.io.rundir`'s."""

from __future__ import annotations

import contextlib
import json
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import parallel
from jaxtransport.config import ConfigError
from jaxtransport.evolution import engine
from jaxtransport.evolution.engine import EvoConfig, stats_columns
from jaxtransport.files import atomic_write, npy_bytes
from jaxtransport.io.rundir import (RESUMABLE, RunState, config_diff, load_checkpoint, load_config, prepare_run_dir,
                                    run_meta, write_outputs)
from jaxtransport.io.sources import initial_populations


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
            if procs.lead and any(cfg.flat()[f] != saved.flat()[f] for f in RESUMABLE):
                meta = run_meta(cfg)
                atomic_write(os.path.join(run_dir, "config.json"), (json.dumps(meta, indent=2) + "\n").encode())
        else:
            if cfg.hooks.init_from:
                init, done = initial_populations(cfg)
                cfg = cfg.replace(init_generations=done)
            if procs.lead:
                prepare_run_dir(run_dir, cfg, overwrite)
                if cfg.hooks.init_from:
                    atomic_write(os.path.join(run_dir, "init_populations.npy"), npy_bytes(init))
            st = RunState(
                init if cfg.hooks.init_from else jax.tree_util.tree_map(np.asarray, engine.initial_state(cfg)),
                0,
                np.zeros((cfg.runs, 0, len(stats_columns(cfg))), np.float32),
                np.zeros((cfg.runs, 0, cfg.n_genes), np.float32),
            )
    except ConfigError as e:
        error = e
    procs.agree(error)
    # this process's runs: the program is the one of a config with that many runs
    local_cfg = cfg.replace(runs=procs.per)
    rkeys = jnp.stack([engine.run_key(cfg.seed, r) for r in procs.mine])
    inputs = engine.program_inputs(cfg)
    states = engine.shard_state(jax.tree_util.tree_map(jnp.asarray, procs.local(st.state)), local_cfg)
    env_per_gen = cfg.runs * cfg.population * cfg.objective.env_steps(cfg)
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
            all_states, moved = cfg.hooks.between_chunks(all_states, done)
            if moved:  # before the checkpoint: a resume continues from the migrated populations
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

