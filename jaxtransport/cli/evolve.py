"""``jaxtransport evolve``: the main job (the evolution driver is
:func:`jaxtransport.io.driver.evolve`)."""

from __future__ import annotations

import json
import os
import signal
import sys

from jaxtransport.config import ConfigError
from jaxtransport.evolution import strategy
from jaxtransport.sensors import SENSOR_SLICES
from jaxtransport.cli.args import int_list, world_args, world_line


_EVO_FLAGS = {
    # flag: (EvoConfig field, type, help)
    "--runs": ("runs", int, "independent runs (vmapped together)"),
    "--generations": ("generations", int, "generations in total (with --resume: continue up to this)"),
    "--population": ("population", int, "genotypes per run (the GA: elites and parents 8 %% and 60 %% of it unless given)"),
    "--trials": ("trials", int, "trials per genotype (E)"),
    "--steps": ("steps", int, "control steps per trial (of SimParams.dt = 0.13 s each)"),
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
    "--keep-every": ("keep_every", int, "also keep the populations every K generations (a multiple of "
                     "--checkpoint-every) as populations/gen-G.npz, for --init-from DIR@G (default 0: keep none)"),
    "--controller": ("controller", str, "the evolved controller: ctrnn (the paper's, default), mlp (feed-forward, "
                     "one tanh layer), linear (a reactive map from the 15 inputs to the wheels), or MODULE:ATTRIBUTE "
                     "(your own Policy with n_genes, importable)"),
    "--hidden": ("hidden", int, "hidden units of the controller (ctrnn: internal neurons, default 6; mlp: default 8)"),
    "--algorithm": ("algorithm", str, "ga (the paper's GA, default) or openai-es (OpenAI-ES with an optax optimiser)"),
    "--es-sigma": ("es_sigma", float, "openai-es: std of the perturbations in gene units (default 0.05)"),
    "--es-learning-rate": ("es_learning_rate", float, "openai-es: optimiser learning rate (default 0.02)"),
    "--es-weight-decay": ("es_weight_decay", float, "openai-es: L2 pull of the mean towards 0 (default 0)"),
    "--es-optimizer": ("es_optimizer", str, "openai-es: adam (default) or sgd"),
    "--trial-set": ("trial_set", str, "paper (MODEL.md section 4, default); fig2a: a named deviation, every "
                    "generation's trials drawn from the Fig. 2a grid (group sizes, objects, start sides); mixed: "
                    "--paper-trials of the paper's trials, the rest from the grid; shapes: the paper's trials "
                    "around each of --objects"),
    "--objects": ("objects", lambda t: tuple(t.split()), "--trial-set shapes: the objects, shape specs "
                  "separated by spaces (as evaluate --object takes them; box:0.3,0.06 is the paper's cuboid), e.g. "
                  "\"box:0.3,0.06 disc:0.1 l-shape:0.3,0.2,0.06\"; the trials are split evenly over them, and every "
                  "object has --mass (the same load, other outlines)"),
    "--group-sizes": ("group_sizes", int_list, "--trial-set fig2a/mixed: group sizes of the grid trials, split "
                      "evenly (default 3-6)"),
    "--paper-trials": ("paper_trials", int, "--trial-set mixed: how many of --trials are the paper's (--robots "
                       "on a circle around the --length/--mass object)"),
    "--paper-groups": ("paper_groups", int_list, "--trial-set mixed: group sizes of the paper trials, split "
                       "evenly (default: --robots); N robots get the --length object with --mass x N / --robots "
                       "and f1 scaled to --robots"),
    "--init-from": ("init_from", str, "start from the last populations of this run directory (its first --runs "
                    "runs) instead of random genes; DIR@G: those it kept at generation G (--keep-every); DIR#R: "
                    "its run R for every run; DIR1,DIR2,...: run r starts from run r of every directory pooled, "
                    "an equal share of each population (its elites first); FILE.npy or FILE.json: a genotype "
                    "file (165 genes, or K x 165; e.g. scripts/research/export_genotype.py's): every run starts from "
                    "those genotypes and mutants of them"),
    "--fitness-worst": ("fitness_worst", float, "a named deviation: fitness = mean over the worst FRACTION of "
                        "each genotype's trials (by trial fitness; e.g. 0.5: the worst 6 of 12), paying for the "
                        "trials it fails (default 1: the paper's mean over all)"),
    "--fitness-mean-share": ("fitness_mean_share", float, "a named deviation with --fitness-worst: fitness = "
                             "(1 - W) x the worst-trials mean + W x the mean over all trials, keeping a "
                             "displacement signal when the worst trials all fail (default 0)"),
    "--migrate-every": ("migrate_every", int, "a named deviation, islands: every K generations (a multiple of "
                        "--checkpoint-every) each run's --migrants best replace as many children of the next run "
                        "(a ring; default 0: independent runs, the paper)"),
    "--migrants": ("migrants", int, "--migrate-every: genotypes each run sends (at most --elite; default 1)"),
    "--table1-trials": ("table1_trials", int, "a named deviation: every generation also runs K static and K "
                        "non-static single-robot trials (Table 1's) and fitness gains --table1-weight x (share of "
                        "static trials with a repositioning event - share of non-static ones) (default 0: the "
                        "paper's fitness)"),
    "--table1-weight": ("table1_weight", float, "--table1-trials: the weight of that contrast (default 0.5)"),
    "--table1-gate": ("table1_gate", float, "--table1-trials: a gate D m on that bonus, times min(1, f2 / D) "
                      "with f2 the genotype's own object displacement in its fitness, so that moving nothing "
                      "earns none (default 0: no gate)"),
    "--table1-cap": ("table1_cap", float, "--table1-trials: a cap c in (0, 1] on that contrast, the bonus "
                     "--table1-weight x min(contrast, c): losing the contrast below c costs, more earns nothing, "
                     "so above it only transport is selected (default 0: no cap)"),
    "--substeps": ("substeps", int, "physics substeps per control step"),
    "--iterations": ("iterations", int, "solver passes per substep"),
}


def add(sub) -> None:
    """The ``evolve`` command's parser."""
    from jaxtransport.evolution.engine import PRESETS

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
        choices=list(SENSOR_SLICES),
        default=None,
        help="zero these inputs (repeatable): the ablation of the paper's claim",
    )
    p.add_argument("--init-islands", action="store_true",
                   help="with --init-from A#R,B#R,...: run r starts from the r-th source alone (one lineage per "
                        "run, for --migrate-every), not from all of them pooled")
    p.add_argument("--world", action="append", metavar="NAME=VALUE", default=None,
                   help="evolve in a changed world (a SimParams field, e.g. mu_contact=0.35, flow_noise=0.05; "
                        "repeatable; a named deviation from the calibrated model): recorded in config.json, and "
                        "champion, evaluate, behaviour and render then run the run's genotypes in that world")
    p.add_argument("--out", default=None, help="run directory (default: runs/<preset>-s<seed>, never reused)")
    p.add_argument("--resume", metavar="DIR", default=None, help="continue the run in DIR")
    p.add_argument("--overwrite", action="store_true", help="replace an existing run in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line")
    d = p.add_argument_group("several processes (jax.distributed)")
    d.add_argument("--distributed", action="store_true",
                   help="join a multi-process run: jax.distributed.initialize, the runs split over the processes, "
                        "process 0 writes the run directory (start the same command in every process)")
    d.add_argument("--coordinator", metavar="HOST:PORT", default=None,
                   help="address of process 0 (default: detected from the cluster environment, e.g. SLURM)")
    d.add_argument("--num-processes", type=int, default=None, help="number of processes (default: detected)")
    d.add_argument("--process-id", type=int, default=None, help="this process's index, 0 .. N-1 (default: detected)")
    p.set_defaults(func=run)


def _initialize_distributed(a) -> None:
    """``jax.distributed.initialize`` from the --distributed flags (before any JAX computation)."""
    import jax

    given = [a.coordinator is not None, a.num_processes is not None, a.process_id is not None]
    if not a.distributed:
        if any(given):
            raise ConfigError("--coordinator, --num-processes and --process-id need --distributed")
        return
    if any(given) and not all(given):
        raise ConfigError("give all of --coordinator, --num-processes and --process-id, or none (cluster detection)")
    if a.num_processes is not None and not 0 <= a.process_id < a.num_processes:
        raise ConfigError(f"--process-id must be in 0..{a.num_processes - 1}, got {a.process_id}")
    try:
        jax.distributed.initialize(a.coordinator, a.num_processes, a.process_id)
    except (RuntimeError, ValueError) as e:
        raise ConfigError(f"cannot join the distributed run: {str(e).splitlines()[0]}") from None


class _StopAtCheckpoint:
    """SIGTERM or Ctrl-C during an evolution: stop at the next checkpoint
    (the end of the running chunk, at most --checkpoint-every generations)
    and write the summary, instead of dying between checkpoints; a second
    signal aborts at once (the last checkpoint is kept either way). Only in
    the main thread (signal handlers can be set nowhere else)."""

    SIGNALS = ("SIGTERM", "SIGINT")

    def __init__(self, run_dir: str):
        self.run_dir, self.signal, self._old = run_dir, None, {}

    def __call__(self) -> bool:
        return self.signal is not None

    def _handle(self, signum, frame):
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signal.Signals(signum).name
        print(f"\njaxtransport: {self.signal}: stopping at the next checkpoint ({self.run_dir}); "
              "signal again to abort now", file=sys.stderr, flush=True)

    def __enter__(self):
        import threading

        if threading.current_thread() is threading.main_thread():
            for name in self.SIGNALS:
                self._old[name] = signal.signal(getattr(signal, name), self._handle)
        return self

    def __exit__(self, *exc):
        for name, old in self._old.items():
            signal.signal(getattr(signal, name), old)
        return False


def run(a) -> int:
    from jaxtransport.evolution.engine import PRESETS
    from jaxtransport.io.driver import evolve
    from jaxtransport.io.rundir import load_config
    from jaxtransport.io.sources import is_genotype_file
    from jaxtransport.files import fresh_dir

    _initialize_distributed(a)
    overrides = {field: getattr(a, flag[2:].replace("-", "_")) for flag, (field, _, _) in _EVO_FLAGS.items()}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if a.disable_sensor is not None:
        overrides["disable_sensors"] = tuple(sorted(set(a.disable_sensor)))
    if a.init_islands:
        overrides["init_islands"] = True
    if a.world is not None:
        from jaxtransport.evolution.engine import world_pairs

        overrides["world"] = world_pairs(world_args(a.world))
    # flags given for fields that only another strategy reads (the GA's --elite, ... under openai-es)
    given = {field: flag for flag, (field, _, _) in _EVO_FLAGS.items()
             if getattr(a, flag[2:].replace("-", "_")) is not None}
    if a.population is not None and a.elite is None and a.parents is None and not a.resume:
        # the paper's 8 elites and 60 parents of 100 genotypes, in proportion
        overrides["n_elite"] = max(1, round(0.08 * a.population)) if a.population > 1 else 0
        overrides["n_parents"] = max(1, round(0.60 * a.population))
    if "algorithm" in overrides:
        chosen = strategy.get(overrides["algorithm"])
        for other in strategy.STRATEGIES.values():
            foreign = [given[f] for f in other.reads if f in given and f not in chosen.reads]
            if foreign:
                raise ConfigError(f"{', '.join(foreign)} apply to {other.name} only, not to --algorithm {chosen.name}")
    if a.resume:
        if a.preset or a.out:
            raise ConfigError("--resume takes its config from the run directory; drop --preset/--out")
        cfg = load_config(a.resume).replace(**overrides)
        run_dir = a.resume
    else:
        preset = a.preset or "quick"
        cfg = PRESETS[preset].replace(**overrides)
        cfg.validate()
        if a.distributed and not a.out:
            raise ConfigError("--distributed needs --out (every process must name the same run directory)")
        run_dir = a.out or fresh_dir(os.path.join("runs", f"{preset}-s{cfg.seed}"), "config.json")
    import jax

    if jax.process_index() > 0:  # a worker of a distributed run: process 0 reports
        with _StopAtCheckpoint(run_dir) as stop:
            summary = evolve(run_dir, cfg, resume=bool(a.resume), progress=False, overwrite=a.overwrite, stop=stop)
        k, per = jax.process_index(), cfg.runs // jax.process_count()
        print(f"process {k} of {jax.process_count()}: runs {k * per}-{(k + 1) * per - 1} x "
              f"{summary['generations']} generations done; process 0 wrote {run_dir}")
        return 0
    if not a.json:
        print(f"run directory: {run_dir}")
        scene = cfg.objective.trials.describe(cfg)
        print(
            f"{cfg.runs} run(s) x {cfg.generations} generations x {cfg.population} genotypes x "
            f"{cfg.trials} trials x {cfg.steps} steps, {scene}"
            + (f", disabled: {', '.join(cfg.disable_sensors)}" if cfg.disable_sensors else "")
        )
        if cfg.policy().name != "ctrnn":
            print(f"controller: {cfg.policy().name}, {cfg.n_genes} genes (a deviation from the paper's CTRNN)")
        if cfg.world:
            print(world_line(dict(cfg.world)))
        hooks = cfg.hooks
        if hooks.init_from:
            # on --resume the populations come from the checkpoint; say where the run began
            began = "resumed; the run started" if a.resume else "starting"
            if is_genotype_file(hooks.init_from):
                print(f"{began} from the genotype(s) of {hooks.init_from} and mutants of them "
                      f"(rate {cfg.mutation_rate}, sigma {cfg.mutation_sigma})")
            else:
                print(f"{began} from the populations of {hooks.init_from}"
                      + (" (one per run: islands)" if hooks.init_islands else ""))
        if hooks.migrate_every:
            print(f"islands: every {hooks.migrate_every} generations each run's {hooks.migrants} best replace "
                  f"{hooks.migrants} children of the next run (a ring; a deviation from the paper's independent runs)")
        for line in cfg.objective.describe(cfg):
            print(line)
    with _StopAtCheckpoint(run_dir) as stop:
        summary = evolve(run_dir, cfg, resume=bool(a.resume), progress=not a.no_progress, overwrite=a.overwrite,
                         stop=stop)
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
        if stop.signal and summary.get("stopped"):
            print(f"stopped ({stop.signal}) at the checkpoint at generation {summary['generations']} of "
                  f"{summary['target_generations']}; continue with: jaxtransport evolve --resume {run_dir}")
        kept = " populations/" if cfg.hooks.keep_every else ""
        best = "best_genotypes-run00.npy" if cfg.runs == 1 else f"best_genotypes-run00..{cfg.runs - 1:02d}.npy"
        print(f"wrote {run_dir}/: config.json stats.csv {best} checkpoint.npz{kept} fitness.png summary.json")
    return 0
