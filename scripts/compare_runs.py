"""Compare evolution runs at equal budget: the GA against the optax ES, the
full sensor set against an ablation, two seeds...

Reads each RUN_DIR's config.json and stats.csv, cuts every run to the same
number of env-steps (the smallest budget among them, or --env-steps), and
writes a plot (fitness and f2 of the best genotype against env-steps) and a
table (markdown and CSV): best fitness and f2 at the end of the budget, mean
over runs and per run, and the first env-step at which the best genotype moved
the object 1 m on average (f2 >= 1).

    python scripts/compare_runs.py results/compare-ga-r2-g60 results/compare-es-r2-g60 --out results/compare

(It reads files only: about 2 s.)
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from jaxtransport.viz import plots
from jaxtransport.config import ConfigError, world_text
from jaxtransport.io.rundir import load_config, load_stats
from jaxtransport.files import atomic_write, write_csv


def label_of(cfg) -> str:
    name = cfg.algorithm
    if cfg.disable_sensors:
        name += " without " + "+".join(cfg.disable_sensors)
    if cfg.world:  # evolved in a changed world (--world)
        name += f" ({world_text(dict(cfg.world))})"
    return name


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dirs", nargs="+")
    p.add_argument("--labels", default=None, help="comma-separated labels (default: algorithm and ablation)")
    p.add_argument("--env-steps", type=float, default=None, help="budget to cut every run to")
    p.add_argument("--out", required=True, help="directory for comparison.png, comparison.csv, comparison.md")
    a = p.parse_args(argv)
    try:
        cfgs = [load_config(d) for d in a.run_dirs]
        stats = [load_stats(d, components=True) for d in a.run_dirs]
    except (ConfigError, OSError, ValueError) as e:
        print(f"compare_runs: error: {e}", file=sys.stderr)
        return 2
    labels = a.labels.split(",") if a.labels else [f"{label_of(c)} ({os.path.basename(d.rstrip('/'))})"
                                                   for c, d in zip(cfgs, a.run_dirs)]
    if len(labels) != len(a.run_dirs):
        print("compare_runs: error: --labels needs one label per run directory", file=sys.stderr)
        return 2
    per_gen = [c.population * c.trials * c.steps for c in cfgs]  # env-steps per run and generation
    budget = a.env_steps or min(g * s.shape[1] for g, s in zip(per_gen, stats))
    cut = [s[:, : max(1, int(budget // g))] for g, s in zip(per_gen, stats)]
    os.makedirs(a.out, exist_ok=True)
    plots.run_comparison(list(zip(labels, cut, per_gen)), os.path.join(a.out, "comparison.png"),
                         title=f"equal budget: {budget:.3g} env-steps per run")
    rows = []
    for lab, s, g, c in zip(labels, cut, per_gen, cfgs):
        moved = np.nonzero((s[:, :, 4] >= 1.0).any(0))[0]
        rows.append([lab, c.runs, s.shape[1], g * s.shape[1], float(s[:, :, 0].max(1).mean()),
                     float(s[:, -1, 0].mean()), float(s[:, :, 4].max(1).mean()), float(s[:, -1, 7].mean()),
                     int(g * (moved[0] + 1)) if moved.size else ""])
    head = ["run", "runs", "generations", "env_steps_per_run", "max_best_fitness_mean_over_runs", "final_best_fitness",
            "max_best_f2_mean_over_runs", "final_population_mean_f2", "first_env_steps_with_best_f2_over_1m"]
    write_csv(os.path.join(a.out, "comparison.csv"), head, rows)
    md = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    md += ["| " + " | ".join(f"{v:.3f}" if isinstance(v, float) else f"{v}" for v in r) + " |" for r in rows]
    atomic_write(os.path.join(a.out, "comparison.md"), ("\n".join(md) + "\n").encode())
    print("\n".join(md))
    print(f"wrote {a.out}/: comparison.png comparison.csv comparison.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
