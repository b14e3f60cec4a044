"""The ``jaxtransport`` command: evolve, calibrate, bench.

Errors in the input (bad flags, impossible configs, corrupt or mismatched run
directories) print one line ``jaxtransport: error: ...`` and exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from jaxtransport.config import ConfigError


def _int_list(text: str) -> tuple[int, ...]:
    """'3,4,5,6' or '3-16' or '2,4-6' -> (3, 4, 5, 6)."""
    out = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                a, b = part.split("-")
                out.extend(range(int(a), int(b) + 1))
            elif part:
                out.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a list like 3,4,5,6 or 3-16, got {text!r}") from None
    if not out:
        raise argparse.ArgumentTypeError("empty list")
    return tuple(out)


# --- evolve --------------------------------------------------------------------

_EVO_FLAGS = {
    # flag: (EvoConfig field, type, help)
    "--runs": ("runs", int, "independent runs (vmapped together)"),
    "--generations": ("generations", int, "generations in total (with --resume: continue up to this)"),
    "--population": ("population", int, "genotypes per run"),
    "--trials": ("trials", int, "trials per genotype (E)"),
    "--steps": ("steps", int, "control steps per trial (0.13 s each)"),
    "--seed": ("seed", int, "master seed"),
    "--robots": ("n_robots", int, "group size"),
    "--length": ("obj_length", float, "object length (m)"),
    "--mass": ("obj_mass", float, "object mass (kg)"),
    "--success-distance": ("success_distance", float, "trial ends when the object moved this far (m)"),
    "--elite": ("n_elite", int, "elites kept unchanged"),
    "--parents": ("n_parents", int, "roulette-wheel selection among this many best"),
    "--crossover": ("crossover", float, "probability of uniform crossover"),
    "--mutation-rate": ("mutation_rate", float, "per-gene mutation probability"),
    "--mutation-sigma": ("mutation_sigma", float, "std of the Gaussian mutation"),
    "--checkpoint-every": ("checkpoint_every", int, "write a checkpoint every K generations"),
    "--substeps": ("substeps", int, "physics substeps per control step"),
    "--iterations": ("iterations", int, "solver passes per substep"),
}


def _add_evolve(sub):
    from jaxtransport.evolution.run import PRESETS

    p = sub.add_parser(
        "evolve",
        help="evolve CTRNN controllers with the paper's GA (the main job)",
        description="Evolve CTRNN controllers with the paper's GA. With no arguments: the 'quick' preset, "
        "a few minutes on a laptop CPU. --preset paper is the full experiment (20 runs x 3000 generations).",
    )
    p.add_argument("--preset", choices=sorted(PRESETS), default=None, help="starting configuration (default quick)")
    for flag, (_, typ, hlp) in _EVO_FLAGS.items():
        p.add_argument(flag, type=typ, default=None, help=hlp)
    p.add_argument(
        "--disable-sensor",
        action="append",
        choices=["optic_flow", "camera", "ir"],
        default=None,
        help="zero these inputs (repeatable): the ablation of the paper's claim",
    )
    p.add_argument("--out", default=None, help="run directory (default: runs/<preset>-s<seed>, never reused)")
    p.add_argument("--resume", metavar="DIR", default=None, help="continue the run in DIR")
    p.add_argument("--overwrite", action="store_true", help="replace an existing run in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line")
    p.set_defaults(func=_cmd_evolve)


def _cmd_evolve(a) -> int:
    from jaxtransport.evolution.run import PRESETS, evolve, load_config
    from jaxtransport.files import fresh_dir

    overrides = {field: getattr(a, flag[2:].replace("-", "_")) for flag, (field, _, _) in _EVO_FLAGS.items()}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if a.disable_sensor is not None:
        overrides["disable_sensors"] = tuple(sorted(set(a.disable_sensor)))
    if a.resume:
        if a.preset or a.out:
            raise ConfigError("--resume takes its config from the run directory; drop --preset/--out")
        cfg = load_config(a.resume).replace(**overrides)
        run_dir = a.resume
    else:
        preset = a.preset or "quick"
        cfg = PRESETS[preset].replace(**overrides)
        cfg.validate()
        run_dir = a.out or fresh_dir(os.path.join("runs", f"{preset}-s{cfg.seed}"), "config.json")
    if not a.json:
        print(f"run directory: {run_dir}")
        print(
            f"{cfg.runs} run(s) x {cfg.generations} generations x {cfg.population} genotypes x "
            f"{cfg.trials} trials x {cfg.steps} steps, {cfg.n_robots} robots, "
            f"object {100 * cfg.obj_length:.0f} cm / {1000 * cfg.obj_mass:.0f} g"
            + (f", disabled: {', '.join(cfg.disable_sensors)}" if cfg.disable_sensors else "")
        )
    summary = evolve(run_dir, cfg, resume=bool(a.resume), progress=not a.no_progress, overwrite=a.overwrite)
    if a.json:
        print(json.dumps(summary))
    else:
        best = summary["best_fitness_per_run"]
        first = summary["first_best_per_run"]
        print(f"best fitness per run: {', '.join(f'{b:.3f}' for b in best)} (generation 1: "
              f"{', '.join(f'{f:.3f}' for f in first)})")
        rate = summary["env_steps_per_second"]
        if rate:
            print(f"{summary['env_steps']:,} env-steps in {summary['wall_seconds']:.1f} s "
                  f"({rate:,.0f} env-steps/s incl. compilation) on {summary['backend']}")
        else:
            print(f"nothing to run: {run_dir} already has {summary['generations']} generations")
        print(f"wrote {run_dir}/: config.json stats.csv best_genotypes.npy checkpoint.npz fitness.png summary.json")
    return 0


# --- calibrate -----------------------------------------------------------------


def _cmd_calibrate(a) -> int:
    from jaxtransport import calibration

    bad = [n for n in a.groups if not 2 <= n <= 16]
    if bad:
        raise ConfigError(f"--groups sizes must be in 2..16, got {bad}")
    checks = calibration.run_all(groups=a.groups)
    ok = all(c.passed for c in checks)
    if a.json:
        print(json.dumps({"checks": [c.as_dict() for c in checks], "all_pass": ok}))
    else:
        w = max(len(c.name) for c in checks)
        print(f"{'check':<{w}}  {'measured':>10}  {'required':<14} pass")
        for c in checks:
            print(f"{c.name:<{w}}  {c.measured:>10.4g}  {c.required:<14} {'yes' if c.passed else 'NO'}")
        print(f"{sum(c.passed for c in checks)}/{len(checks)} checks pass")
    return 0 if ok else 1


# --- bench ---------------------------------------------------------------------


def _cmd_bench(a) -> int:
    from jaxtransport.bench import run_bench

    for name in ("runs", "robots", "genotypes", "trials", "steps"):
        if getattr(a, name) < 1:
            raise ConfigError(f"--{name} must be >= 1")
    r = run_bench(runs=a.runs, robots=a.robots, genotypes=a.genotypes, trials=a.trials, steps=a.steps)
    if not a.json:
        print(f"workload: {a.runs} runs x {a.genotypes} genotypes x {a.trials} trials = {r['trials_per_call']:,} "
              f"trials of {a.steps} steps, {a.robots} robots")
        print(f"env-steps/s:            {r['env_steps_per_second']:,.0f}")
        print(f"seconds per generation: {r['seconds_per_generation']:.2f}")
        print(f"compile seconds:        {r['compile_seconds']:.1f}")
        print(f"backend / device:       {r['backend']} / {r['device']} (x{r['n_devices']})")
        print(f"XLA flops per env-step: {r['xla_flops_per_env_step']}")
        print(f"peak host RSS:          {r['peak_host_rss_bytes'] / 2**20:.0f} MiB")
    print(json.dumps(r))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="jaxtransport",
        description="Cooperative transport by e-puck groups with evolved CTRNNs (Alkilabi, Narayan, Tuci, ANTS 2016), "
        "as batched JAX programs.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    _add_evolve(sub)
    c = sub.add_parser("calibrate", help="run the calibration checks of MODEL.md section 6",
                       description="Scripted pushers against the paper's facts; exit 0 only when all pass.")
    c.add_argument("--groups", type=_int_list, default=(3, 4, 5, 6), help="group sizes for the force checks (2-16)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=_cmd_calibrate)
    b = sub.add_parser("bench", help="time the evolution workload after compilation (prints a JSON line)",
                       description="Default: one generation of the paper's experiment, 24,000 trials in one call.")
    b.add_argument("--runs", type=int, default=20)
    b.add_argument("--robots", type=int, default=4)
    b.add_argument("--genotypes", type=int, default=100)
    b.add_argument("--trials", type=int, default=12)
    b.add_argument("--steps", type=int, default=900)
    b.add_argument("--json", action="store_true", help="print only the JSON line")
    b.set_defaults(func=_cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        return a.func(a)
    except ConfigError as e:
        print(f"jaxtransport: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("jaxtransport: interrupted (the last checkpoint is kept)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
