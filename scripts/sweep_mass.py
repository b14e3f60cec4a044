"""A parameter sweep: success rate of one controller against the object's
mass, for several group sizes (the paper's Fig. 2a grid, spread out).

Every mass of a group size runs in one batch with per-trial parameters (the
mass is a traced SimParams value), so the whole sweep compiles one program
per group size, whatever the number of masses. Writes sweep.csv, sweep.json
and sweep.png (success rate with 95 % Wilson intervals against the mass per
robot, one line per group size and object length).

    python scripts/sweep_mass.py                        # the packaged champion
    python scripts/sweep_mass.py results/paper-r2-s0 --groups 3,4 --trials 20 --out sweep

(`--groups 3,4 --trials 10`: about 20 s on 2 CPU cores.)
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from jaxtransport.cli.args import int_list


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("source", nargs="?", default=None,
                    help="run directory, champion.json or .npy genotype (default: the packaged champion)")
    ap.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes, e.g. 3,4 or 3-6 (default 3-6)")
    ap.add_argument("--masses", default="0.10,0.125,0.15,0.163,0.175,0.20,0.25",
                    help="object mass per robot, kg (default 0.10-0.25; the paper's are 0.15 and 0.163)")
    ap.add_argument("--lengths", default="0.30,0.40", help="object lengths, m (default 0.30,0.40)")
    ap.add_argument("--trials", type=int, default=10, help="trials per condition (default 10)")
    ap.add_argument("--steps", type=int, default=None, help="control steps per trial (default: Fig. 2a's 1384)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="sweep", help="output directory (default sweep)")
    ap.add_argument("--overwrite", action="store_true", help="replace a sweep already in --out")
    a = ap.parse_args(argv)

    import jaxtransport

    jaxtransport.configure_cpu()
    from jaxtransport.analysis.grid import FIG2A_STEPS, evaluate_grid, total
    from jaxtransport.config import ConfigError
    from jaxtransport.files import prepare_out, write_csv, write_json
    from jaxtransport.io.sources import load_controller
    from jaxtransport.sensors import sensor_mask
    from jaxtransport.viz.plots import pyplot, save_figure

    try:
        groups = a.groups
        masses = tuple(float(m) for m in a.masses.split(","))
        lengths = tuple(float(x) for x in a.lengths.split(","))
        if min(masses) <= 0 or min(lengths) <= 0:
            raise ConfigError("masses and lengths must be > 0")
        prepare_out(a.out, "sweep.json", a.overwrite)
        genotype, desc, disabled, world, policy = load_controller(a.source)
        steps = a.steps or FIG2A_STEPS
        results = evaluate_grid(genotype, groups, a.trials, a.seed, steps, record_events=False, lengths=lengths,
                                mass_per_robot=masses, mask=sensor_mask(disabled) if disabled else None, world=world,
                                policy=policy)
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    rows = [r.as_dict() for r in results]
    write_csv(os.path.join(a.out, "sweep.csv"), ["n_robots", "length", "mass", "mass_per_robot", "trials", "successes",
                                                 "success_rate", "ci_low", "ci_high", "mean_displacement"],
              [[r["n_robots"], r["length"], r["mass"], round(r["mass"] / r["n_robots"], 6), r["trials"],
                r["successes"], r["success_rate"], r["ci_low"], r["ci_high"], r["mean_displacement"]] for r in rows])
    write_json(os.path.join(a.out, "sweep.json"),
               {"source": desc, "disable_sensors": list(disabled), "world": world, "groups": list(groups),
                "masses": list(masses),
                "lengths": list(lengths), "trials": a.trials, "steps": steps, "seed": a.seed, "conditions": rows})
    plt = pyplot()
    fig, axes = plt.subplots(1, len(lengths), figsize=(4.2 * len(lengths), 3.4), squeeze=False, sharey=True)
    for ax, L in zip(axes[0], lengths):
        for n in groups:
            rs = [r for r in results if r.condition.n_robots == n and abs(r.condition.length - L) < 1e-9]
            x = [r.condition.mass / n * 1000 for r in rs]
            y = np.array([r.rate for r in rs])
            lo, hi = np.array([r.ci for r in rs]).T
            ax.plot(x, 100 * y, "o-", label=f"{n} robots")
            ax.fill_between(x, 100 * lo, 100 * hi, alpha=0.15)
        for m in (150, 163.3):
            ax.axvline(m, color="0.7", lw=0.8, ls=":")
        ax.set_title(f"{100 * L:.0f} cm object", fontsize=10)
        ax.set_xlabel("object mass per robot (g)")
        ax.set_ylim(-3, 103)
    axes[0][0].set_ylabel(f"success (%), {a.trials} trials")
    axes[0][-1].legend(fontsize=8)
    fig.suptitle(desc, fontsize=8)
    save_figure(fig, os.path.join(a.out, "sweep.png"))
    plt.close(fig)
    print(f"{'group':<6}" + "".join(f"{1000 * m:>8.0f}g" for m in masses) + "   (mass per robot; success %, "
          f"lengths {', '.join(f'{100 * L:.0f}' for L in lengths)} cm pooled)")
    for n in groups:
        line = f"{n:<6}"
        for m in masses:
            rs = [r for r in results if r.condition.n_robots == n and abs(r.condition.mass - n * m) < 1e-9]
            line += f"{100 * total(rs).rate:>8.0f}%"
        print(line)
    print(f"wrote {a.out}/sweep.csv, sweep.json, sweep.png ({desc})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
