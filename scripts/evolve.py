"""The jitted evolution, written with the library API instead of the CLI.

What `jaxtransport evolve` does, in one page: a config (`EvoConfig`), the
generation program compiled once (evaluate every genotype on the shared
trials, select, breed: `engine.evolve_chunk`, all runs vmapped), a host loop
over chunks of generations that writes an atomic checkpoint after each, and a
fitness plot. Interrupt it and run the same command again: it resumes from
the checkpoint and gives the same bits as an uninterrupted run.

    python scripts/evolve.py                                # 1 run x 10 generations, about 30 s on 2 cores
    python scripts/evolve.py --generations 40 --out my-run  # the quick preset's length
    python scripts/evolve.py --generations 60 --out my-run  # continue my-run to 60

Writes OUT/config.json (the full config and seed), OUT/stats.csv (best, mean
and std of the fitness per run and generation), OUT/checkpoint.npz (the
populations, the next generation, the history) and OUT/fitness.png. The
`jaxtransport` commands do not read this directory (use `jaxtransport evolve`
for a run directory that `champion`, `evaluate` and `--resume` understand).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

import numpy as np


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=1, help="independent runs, vmapped together (default 1)")
    p.add_argument("--generations", type=int, default=10, help="generations in total (default 10)")
    p.add_argument("--population", type=int, default=100, help="genotypes per run (default 100, the paper's)")
    p.add_argument("--trials", type=int, default=12, help="trials per genotype (default 12, the paper's)")
    p.add_argument("--steps", type=int, default=900, help="control steps per trial (default 900, the paper's)")
    p.add_argument("--chunk", type=int, default=5, help="generations per compiled call, checkpoint after each")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/evolve-script", help="output directory (default runs/evolve-script)")
    a = p.parse_args(argv)
    for name in ("runs", "generations", "population", "trials", "steps", "chunk"):
        if getattr(a, name) < 1:
            print(f"evolve.py: error: --{name} must be >= 1", file=sys.stderr)
            return 2
    if a.population < 10:
        print("evolve.py: error: --population must be >= 10 (8 % elites, 60 % parents)", file=sys.stderr)
        return 2

    import jaxtransport

    jaxtransport.configure_cpu()  # one JAX device per core, before the first computation
    import jax

    from jaxtransport.evolution import engine
    from jaxtransport.evolution.engine import EvoConfig
    from jaxtransport.files import atomic_write, npz_bytes, write_json
    from jaxtransport.viz import plots

    # 1. the config: the paper's setup, scaled to this command line
    cfg = EvoConfig(runs=a.runs, generations=a.generations, population=a.population, trials=a.trials,
                    steps=a.steps, seed=a.seed, n_elite=max(1, round(0.08 * a.population)),
                    n_parents=max(2, round(0.6 * a.population))).validate()
    os.makedirs(a.out, exist_ok=True)
    ckpt = os.path.join(a.out, "checkpoint.npz")
    saved = os.path.join(a.out, "config.json")
    program_fields = {k: v for k, v in dataclasses.asdict(cfg).items() if k != "generations"}

    # 2. where to start: the checkpoint of the same config, or random genes
    if os.path.exists(ckpt):
        with open(saved) as f:
            before = {k: v for k, v in json.load(f).items() if k != "generations"}
        if before != json.loads(json.dumps(program_fields)):
            print(f"evolve.py: error: {a.out} holds a run with another config; choose another --out",
                  file=sys.stderr)
            return 2
        z = np.load(ckpt)
        start, states, stats = int(z["next_generation"]), jax.numpy.asarray(z["populations"]), list(z["stats"])
        print(f"resuming {a.out} at generation {start}")
    else:
        start, states, stats = 0, engine.initial_state(cfg), []
    write_json(saved, dataclasses.asdict(cfg))
    states = engine.shard_state(states, cfg)
    rkeys, inputs = engine.run_keys(cfg), engine.program_inputs(cfg)

    # 3. the loop: one compiled program per chunk length, a checkpoint after each chunk
    t0, steps_done = time.time(), 0
    while start < cfg.generations:
        n = min(a.chunk, cfg.generations - start)
        program = engine.compiled_chunk(states, rkeys, inputs, cfg, n)  # compiled once per chunk length
        states, (rows, _best) = program(states, jax.numpy.int32(start), rkeys, inputs)
        rows = np.asarray(rows)  # (runs, n, len(STATS_COLUMNS))
        stats.extend(np.moveaxis(rows, 1, 0))  # one (runs, columns) entry per generation
        start += n
        steps_done += cfg.runs * cfg.population * cfg.trials * cfg.steps * n
        atomic_write(ckpt, npz_bytes(populations=np.asarray(states), next_generation=np.int64(start),
                                     stats=np.asarray(stats)))
        best = rows[:, -1, 0]
        print(f"generation {start}/{cfg.generations}: best fitness per run "
              f"{', '.join(f'{b:.3f}' for b in best)} ({steps_done / (time.time() - t0):,.0f} env-steps/s "
              "incl. compilation)", flush=True)

    # 4. the outputs: stats.csv and the fitness plot (runs, generations, columns)
    hist = np.moveaxis(np.asarray(stats), 0, 1)
    lines = ["run,generation," + ",".join(engine.STATS_COLUMNS)]
    lines += [f"{r},{g}," + ",".join(f"{x:.6g}" for x in hist[r, g]) for r in range(hist.shape[0])
              for g in range(hist.shape[1])]
    atomic_write(os.path.join(a.out, "stats.csv"), ("\n".join(lines) + "\n").encode())
    plots.fitness_curves(hist, os.path.join(a.out, "fitness.png"), title=f"scripts/evolve.py, seed {cfg.seed}")
    print(f"wrote {a.out}/: config.json stats.csv checkpoint.npz fitness.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
