"""Beyond the paper: controllers on objects of irregular shape (the paper's
future work), at the Fig. 2a masses per robot.

Each controller (default: the two shipped ones) runs the Fig. 2a protocol
(walled 2.2 m arena, half the trials at the faces across the object's
principal axis, half at its ends, 180 s, success at 1 m) on a fixed set of
objects: the paper's 30 cm cuboid for reference, a disc, a triangle, an L, a
T and an asymmetric pentagon, each about as heavy per robot as Fig. 2a's
(N x 150 g and N x 163.3 g). Writes shapes.json, shapes.csv and shapes.png
(success per object and controller with 95 % Wilson intervals, pooled over
the group sizes and masses).

    python scripts/evaluate_shapes.py --out results/shapes            # the shipped controllers, 10 trials
    python scripts/evaluate_shapes.py results/paper-r2-s0 --groups 4 --trials 4 --out shapes-test
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from jaxtransport.cli.args import int_list

#: the fixed set (C): name -> spec; every one fits between the 30 and 40 cm of
#: the paper's objects (reach 10-20 cm from the mass centre)
OBJECTS = {
    "cuboid 30 cm": "box:0.3,0.06",
    "disc": "disc:0.1",
    "triangle": "polygon:0.2,0;-0.1,0.15;-0.1,-0.12",
    "L": "l-shape:0.3,0.2,0.06",
    "T": "t-shape:0.3,0.2,0.06",
    "pentagon": "polygon:0.18,-0.05;0.1,0.12;-0.12,0.1;-0.16,-0.02;0.0,-0.1",
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sources", nargs="*", default=["packaged:paper", "packaged:best"],
                    help="controllers (as evaluate's SOURCE; default: packaged:paper packaged:best)")
    ap.add_argument("--objects", default=",".join(OBJECTS),
                    help=f"which of the set, comma-separated (default all: {', '.join(OBJECTS)})")
    ap.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes (default 3-6)")
    ap.add_argument("--trials", type=int, default=10, help="trials per condition (default 10)")
    ap.add_argument("--steps", type=int, default=None, help="control steps per trial (default: Fig. 2a's 1384)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--events", action="store_true",
                    help="count detachments, stalemates (opposed contact normals), circling and failures with a robot in "
                         "a concave corner per condition "
                         "(records traces; slower)")
    ap.add_argument("--out", default="shapes", help="output directory (default shapes)")
    ap.add_argument("--overwrite", action="store_true", help="replace a result already in --out")
    a = ap.parse_args(argv)

    import jaxtransport

    jaxtransport.configure_cpu()
    from jaxtransport.analysis.grid import FIG2A_STEPS, evaluate_grid, total
    from jaxtransport.cli.args import command, set_command
    from jaxtransport.config import ConfigError
    from jaxtransport.files import prepare_out, write_csv, write_json
    from jaxtransport.io.sources import load_controller
    from jaxtransport.sensors import sensor_mask
    from jaxtransport.viz.plots import pyplot, save_figure
    from jaxtransport.world import shapes

    set_command("python scripts/evaluate_shapes.py " + " ".join(sys.argv[1:] if argv is None else argv))
    try:
        names = [n.strip() for n in a.objects.split(",") if n.strip()]
        unknown = [n for n in names if n not in OBJECTS]
        if unknown or not names:
            raise ConfigError(f"--objects: unknown {', '.join(unknown) or 'none given'}; choose from "
                              f"{', '.join(OBJECTS)}")
        if a.trials < 1:
            raise ConfigError("--trials must be >= 1")
        controllers = [(src, *load_controller(src)) for src in a.sources]
        prepare_out(a.out, "shapes.json", a.overwrite)
    except (ConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    steps = a.steps or FIG2A_STEPS
    rows, cells = [], {}
    for src, genotype, desc, disabled, world, policy in controllers:
        for name in names:
            spec = OBJECTS[name]
            shape = shapes.parse(spec)
            lengths = (shapes.box_size(spec)[0],) if shape is None else (0.30,)
            res = evaluate_grid(genotype, a.groups, a.trials, a.seed, steps, record_events=a.events, lengths=lengths,
                                mask=sensor_mask(disabled) if disabled else None, world=world, policy=policy,
                                shape=shape)
            t = total(res)
            cells[(src, name)] = t
            print(f"{src:<16} {name:<14} {t.successes:>4}/{t.trials:<4} {100 * t.rate:5.1f}%  "
                  f"({t.at_target} of {t.conditions} conditions at >= 80 %)", flush=True)
            for r in res:
                rows.append({**r.as_dict(), "source": src, "genotype": desc, "object": name, "spec": spec})
    columns = ["source", "object", "spec", "n_robots", "mass", "trials", "successes", "success_rate", "ci_low",
               "ci_high", "mean_displacement"] + (["detachments_per_trial", "stalemates", "circling", "cornered"] if a.events else [])
    # the cuboid has no concave corner: its condition rows carry no "cornered" count
    write_csv(os.path.join(a.out, "shapes.csv"), columns, [[r.get(c, 0) for c in columns] for r in rows])
    summary = [{"source": src, "object": name, "spec": OBJECTS[name], "successes": t.successes, "trials": t.trials,
                "success_rate": t.rate, "ci_low": t.ci[0], "ci_high": t.ci[1], "conditions_at_80": t.at_target,
                "conditions": t.conditions} for (src, name), t in cells.items()]
    write_json(os.path.join(a.out, "shapes.json"),
               {"command": command(), "jaxtransport": jaxtransport.__version__, "groups": list(a.groups),
                "trials": a.trials, "steps": steps, "seed": a.seed, "objects": {n: OBJECTS[n] for n in names},
                "controllers": {src: desc for src, _, desc, *_ in controllers}, "summary": summary,
                "conditions": rows})
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(names), 3.4))
    width = 0.8 / len(controllers)
    for k, (src, *_rest) in enumerate(controllers):
        ts = [cells[(src, n)] for n in names]
        x = np.arange(len(names)) + (k - (len(controllers) - 1) / 2) * width
        y = np.array([t.rate for t in ts])
        lo, hi = np.array([t.ci for t in ts]).T
        ax.bar(x, 100 * y, width, label=src, yerr=[100 * (y - lo), 100 * (hi - y)], capsize=2)
    ax.set_xticks(np.arange(len(names)), names, fontsize=8)
    ax.set_ylabel(f"success (%), groups {','.join(map(str, a.groups))}")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, os.path.join(a.out, "shapes.png"))
    plt.close(fig)
    print(f"wrote {a.out}/shapes.json, shapes.csv, shapes.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
