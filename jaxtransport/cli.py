"""The ``jaxtransport`` command: evolve, champion, evaluate, behaviour, render, figures, calibrate, bench.

Errors in the input (bad flags, impossible configs, corrupt or mismatched run
directories) print one line ``jaxtransport: error: ...`` and exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys

from jaxtransport.config import COUNTER_RULES, ConfigError, world_text
from jaxtransport.sensors import SENSOR_SLICES


def int_list(text: str) -> tuple[int, ...]:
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
    "--algorithm": ("algorithm", str, "ga (the paper's GA, default) or openai-es (OpenAI-ES with an optax optimiser)"),
    "--es-sigma": ("es_sigma", float, "openai-es: std of the perturbations in gene units (default 0.05)"),
    "--es-learning-rate": ("es_learning_rate", float, "openai-es: optimiser learning rate (default 0.02)"),
    "--es-weight-decay": ("es_weight_decay", float, "openai-es: L2 pull of the mean towards 0 (default 0)"),
    "--es-optimizer": ("es_optimizer", str, "openai-es: adam (default) or sgd"),
    "--trial-set": ("trial_set", str, "paper (MODEL.md section 4, default); fig2a: a named deviation, every "
                    "generation's trials drawn from the Fig. 2a grid (group sizes, objects, start sides); mixed: "
                    "--paper-trials of the paper's trials, the rest from the grid"),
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


def _add_evolve(sub):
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
    p.set_defaults(func=_cmd_evolve)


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


def _cmd_evolve(a) -> int:
    from jaxtransport.evolution.engine import PRESETS
    from jaxtransport.io.rundir import evolve, is_genotype_file, load_config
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

        overrides["world"] = world_pairs(_world_args(a.world))
    ga_only = [f for f in ("--elite", "--parents", "--crossover", "--mutation-rate", "--mutation-sigma")
               if getattr(a, f[2:].replace("-", "_")) is not None]
    if a.population is not None and a.elite is None and a.parents is None and not a.resume:
        # the paper's 8 elites and 60 parents of 100 genotypes, in proportion
        overrides["n_elite"] = max(1, round(0.08 * a.population)) if a.population > 1 else 0
        overrides["n_parents"] = max(1, round(0.60 * a.population))
    if overrides.get("algorithm", "ga") != "ga" and ga_only:
        raise ConfigError(f"{', '.join(ga_only)} apply to the GA only, not to --algorithm {overrides['algorithm']}")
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
        if cfg.trial_set == "paper":
            scene = f"{cfg.n_robots} robots, object {100 * cfg.obj_length:.0f} cm / {1000 * cfg.obj_mass:.0f} g"
        else:
            sizes = cfg.trial_groups()
            scene = (f"trial set {cfg.trial_set} (a deviation from the paper): {cfg.grid_trials() // len(sizes)} "
                     f"trials per group size {', '.join(map(str, sizes))}, Fig. 2a objects and start sides")
            if cfg.paper_trials:
                groups = ", ".join(f"{n} robots / {1000 * cfg.obj_mass * n / cfg.n_robots:.0f} g"
                                   for n in cfg.paper_trial_groups())
                scene += f"; {cfg.paper_trials} paper trials (object {100 * cfg.obj_length:.0f} cm; {groups})"
        print(
            f"{cfg.runs} run(s) x {cfg.generations} generations x {cfg.population} genotypes x "
            f"{cfg.trials} trials x {cfg.steps} steps, {scene}"
            + (f", disabled: {', '.join(cfg.disable_sensors)}" if cfg.disable_sensors else "")
        )
        if cfg.world:
            print(_world_line(dict(cfg.world)))
        if cfg.init_from:
            # on --resume the populations come from the checkpoint; say where the run began
            began = "resumed; the run started" if a.resume else "starting"
            if is_genotype_file(cfg.init_from):
                print(f"{began} from the genotype(s) of {cfg.init_from} and mutants of them "
                      f"(rate {cfg.mutation_rate}, sigma {cfg.mutation_sigma})")
            else:
                print(f"{began} from the populations of {cfg.init_from}"
                      + (" (one per run: islands)" if cfg.init_islands else ""))
        if cfg.migrate_every:
            print(f"islands: every {cfg.migrate_every} generations each run's {cfg.migrants} best replace "
                  f"{cfg.migrants} children of the next run (a ring; a deviation from the paper's independent runs)")
        if cfg.fitness_worst < 1.0:
            mix = f", {cfg.fitness_mean_share:g} of it the mean over all" if cfg.fitness_mean_share else ""
            print(f"fitness: mean over each genotype's worst {cfg.worst_trials()} of its {cfg.trials} trials{mix} "
                  "(a deviation from the paper's mean over all)")
        if cfg.table1_trials:
            terms = (f", x min(1, f2 / {cfg.table1_gate:g} m)" if cfg.table1_gate else "") \
                + (f", capped at {cfg.table1_cap:g}" if cfg.table1_cap else "")
            print(f"fitness: + {cfg.table1_weight:g} x the Table 1 contrast over {cfg.table1_trials} static and "
                  f"{cfg.table1_trials} non-static single-robot trials{terms} (a deviation from the paper)")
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
        kept = " populations/" if cfg.keep_every else ""
        print(f"wrote {run_dir}/: config.json stats.csv best_genotypes.npy checkpoint.npz{kept} fitness.png "
              "summary.json")
    return 0


# --- evaluation: champion, evaluate, behaviour, render ----------------------------


def _bar(total: int, unit: str, enabled: bool):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit=unit, dynamic_ncols=True)


def _out_dir(a, source: str, name: str, marker: str) -> str:
    """--out, else ``SOURCE/<name>`` for a run directory or ``<name>s/<stem>``
    for a genotype file, made fresh (never an existing result)."""
    from jaxtransport.files import fresh_dir, prepare_out

    if a.out:
        prepare_out(a.out, marker, a.overwrite)
        return a.out
    from jaxtransport.results import PACKAGED_CHAMPIONS, packaged_name

    packaged = packaged_name(source)
    if packaged is not None:  # a packaged champion: named after its file
        source = os.path.basename(PACKAGED_CHAMPIONS[packaged])
    if os.path.isdir(source):
        base = os.path.join(source, name)
    else:
        base = os.path.join(f"{name}s", os.path.splitext(os.path.basename(source.rstrip("/")))[0])
    path = fresh_dir(base, marker)
    prepare_out(path, marker, False)
    return path


def _meta(a, source: str, desc: str, genes, **extra) -> dict:
    import jax

    from jaxtransport import __version__
    from jaxtransport.files import genotype_digest
    from jaxtransport.parallel import cpu_model

    return {"jaxtransport": __version__, "command": _COMMAND,
            "source": source or "packaged champion",
            "genotype": desc, "genotype_sha256": genotype_digest(genes), "seed": a.seed, "jax": jax.__version__,
            "backend": jax.default_backend(), "devices": len(jax.devices()), "cpu": cpu_model(), **extra}


def _cmd_champion(a) -> int:
    from jaxtransport.analysis.champion import ChampionConfig, selection_trials
    from jaxtransport.results import PACKAGED_CHAMPIONS, candidate_count, controller_card, select_champion

    if a.info is not None:
        if a.run_dir:
            raise ConfigError("--info NAME prints a shipped controller's card; it takes no RUN_DIR")
        names = list(PACKAGED_CHAMPIONS) if a.info == "all" else [a.info]
        print("\n\n".join(controller_card(n) for n in names))
        return 0
    if not a.run_dir:
        raise ConfigError("name a RUN_DIR to select its champion (or --info NAME for a shipped controller's card)")

    first, last = a.generations
    cc = ChampionConfig(first=first, last=last, stride=a.stride, groups=a.groups, trials=a.trials, steps=a.steps,
                        seed=a.seed, finalists=a.finalists, finalist_trials=a.finalist_trials,
                        grid_finalists=a.grid_finalists, grid_finalist_trials=a.grid_finalist_trials,
                        grid_threshold=a.grid_threshold, grid_rank=a.grid_rank, distinct=a.distinct).validate()
    dirs, ranges = [], []
    for arg in a.run_dir:
        d, r = arg, None
        if not os.path.isdir(arg) and ":" in arg:  # DIR:FIRST-LAST, this directory's own range
            d, text = arg.rsplit(":", 1)
            try:
                r = gen_range(text)
            except argparse.ArgumentTypeError as e:
                raise ConfigError(f"{arg}: {e}") from None
        if not os.path.isdir(d):
            raise ConfigError(f"{d} is not a directory")
        dirs.append(d)
        ranges.append(r)
    if len(dirs) > 1 and not a.out:
        raise ConfigError("pooling several run directories needs --out DIR for the champion files")
    # every round's trials (the first round's alone would leave the bar at 100 % through the later ones)
    total = selection_trials(candidate_count(dirs, cc, ranges), cc)
    bar = _bar(total, "trial", not a.no_progress and not a.json)
    log = (lambda m: None) if a.json else print
    champ = select_champion(dirs, cc, overwrite=a.overwrite, progress=bar.update if bar else None, log=log,
                            out_dir=a.out, ranges=ranges)
    if bar:
        bar.close()
    if a.json:
        print(json.dumps({k: v for k, v in champ.items() if k != "genotype"}))
    else:
        gr = champ.get("grid_round")
        rnd = (f" in the Fig. 2a round (ranked by {gr.get('ranked_by', 'conditions')})" if gr
               else " in the second round" if a.finalists else "")
        met = (f", {gr['conditions_met']} of {gr['conditions']} conditions at >= {100 * gr['threshold']:.0f} %"
               if gr else "")
        where = f"{champ['run_dir']} " if "run_dir" in champ else ""
        print(f"champion: {where}run {champ['run']}, generation {champ['generation']}: {champ['successes']}/"
              f"{champ['trials']} successful trials{rnd} ({100 * champ['score']:.0f} %{met}), mean displacement "
              f"{champ['mean_displacement']:.3f} m, of {champ['candidates']} candidates")
        print(f"wrote {a.out or dirs[0]}/: champion.json champion.npy champion_ranking.csv")
    return 0


def _or_na(x, fmt: str = "{:.3f}") -> str:
    """``x`` formatted, "n/a" where a run lacks it (None)."""
    return "n/a" if x is None else fmt.format(x)


def _json_lines(items: list[dict]) -> int:
    """``summary --json``: one JSON line per run directory."""
    for x in items:
        print(json.dumps(x))
    return 0


def _cmd_summary(a) -> int:
    from jaxtransport.results import run_summary

    if a.at is not None and a.at < 1:
        raise ConfigError(f"--at must be >= 1, got {a.at}")
    if a.sustain < 1:
        raise ConfigError(f"--sustain must be >= 1 generation, got {a.sustain}")
    if a.start is not None and a.blocks is None:
        raise ConfigError("--from needs --blocks")
    if a.blocks is not None:
        return _print_blocks(a)
    summaries = [run_summary(d, a.at, a.moved, a.sustain) for d in a.run_dir]  # every directory checked before printing
    if a.json:
        return _json_lines(summaries)
    f = _or_na
    print(f"| run directory | trial set | run | generations | best fitness (generation: f1, f2, f3) | "
          f"best genotype's largest f2 (generation) | first generation with best f2 >= {a.moved:g} m"
          f"{f' for {a.sustain} generations' if a.sustain > 1 else ''} | "
          f"population mean f2, last generation |")
    print("|---|---|---|---|---|---|---|---|")
    for sm in summaries:
        name = sm["run_dir"] + (f" (without {'+'.join(sm['disable_sensors'])})" if sm["disable_sensors"] else "") \
            + (" (world: " + ", ".join(f"{k}={v:g}" for k, v in sm["world"].items()) + ")" if sm["world"] else "")
        gens = f"{sm['generations']} of {sm['generations_planned']}"
        for r in sm["runs"]:
            print(f"| {name} | {sm['trial_set']} | {r['run']} | {gens} | {r['best']:.3f} ({r['best_generation']}: "
                  f"{f(r['best_f1'], '{:.2f}')}, {f(r['best_f2'])} m, {f(r['best_f3'])}) | {f(r['max_f2'])} m "
                  f"({f(r['max_f2_generation'], '{}')}) | {'never' if r['first_moved'] is None else r['first_moved']} | "
                  f"{f(r['last_mean_f2'])} m |")
    for sm in summaries:
        for r in sm["runs"]:
            if "best_contrast" in r:
                best = "n/a (it moved nothing)" if r["best_contrast"] is None else f"{r['best_contrast']:+.2f}"
                gated = f" (gated by min(1, f2 / {sm['table1_gate']:g} m))" if sm["table1_gate"] else ""
                if sm["table1_cap"]:
                    best += f" (capped at {sm['table1_cap']:g}: at least that)" if r["best_at_cap"] else ""
                    gated += f" (capped at {sm['table1_cap']:g})"
                print(f"{sm['run_dir']} run {r['run']}: Table 1 contrast (--table1-trials {sm['table1_trials']}) of "
                      f"the best genotype {best} (generation {r['best_generation']}), population "
                      f"mean{gated} {r['last_mean_contrast']:+.2f} in the last generation")
    return 0


def _print_blocks(a) -> int:
    from jaxtransport.results import run_blocks

    if a.blocks < 1:
        raise ConfigError(f"--blocks must be >= 1 generation, got {a.blocks}")
    if a.start is not None and a.start < 0:
        raise ConfigError(f"--from must be >= 0, got {a.start}")
    tables = [run_blocks(d, a.blocks, a.start or 0, a.at) for d in a.run_dir]  # every directory checked first
    if a.json:
        return _json_lines(tables)

    def f(x, fmt="{:.2f}"):
        return _or_na(x, fmt)

    for i, t in enumerate(tables):
        table1 = bool(t["table1_trials"])
        gate = f", gate min(1, f2 / {t['table1_gate']:g} m) undone" if t["table1_gate"] else ""
        head = ["run", "generations", "best fitness", "population mean fitness", "best genotype's f2"]
        if table1:
            head.append(f"best genotype's Table 1 contrast{gate}")
            if t["table1_cap"]:
                head.append(f"at the cap {t['table1_cap']:g}")
        head.append("population mean f2")
        print(("\n" if i else "") + f"{t['run_dir']}: means per {t['block']} generations")
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in t["runs"]:
            for b in r["blocks"]:
                cells = [str(r["run"]), f"{b['first']}-{b['last']}", f(b["best"]), f(b["mean"]), f(b["best_f2"]) + " m"]
                if table1:
                    cells.append(f(b["best_contrast"], "{:+.2f}"))
                    if t["table1_cap"]:
                        cells.append(f"{100 * b['best_at_cap']:.0f} %")
                cells.append(f(b["mean_f2"]) + " m")
                print("| " + " | ".join(cells) + " |")
    return 0


def _print_grid(results) -> None:
    print(f"{'condition':<28} {'success':>9} {'95% CI':>13} {'long':>6} {'short':>6} {'time s':>7} "
          f"{'disp m':>7} {'detach':>7} {'stalem':>6} {'circl':>5}")
    for r in results:
        lo, hi = r.ci
        t = f"{r.mean_time_s:.0f}" if r.mean_time_s is not None else "-"
        det = f"{r.detachments:.2f}" if r.detachments is not None else "-"
        nl, ns = r.trials_long, r.trials - r.trials_long
        print(f"{r.condition.label:<28} {r.successes:>3}/{r.trials:<3} {100 * r.rate:>3.0f}% "
              f"[{100 * lo:3.0f}, {100 * hi:3.0f}] {r.successes_long:>3}/{nl:<2} {r.successes - r.successes_long:>3}/"
              f"{ns:<2} {t:>7} {r.mean_displacement:>7.3f} {det:>7} "
              f"{'-' if r.stalemates is None else r.stalemates:>6} {'-' if r.circling is None else r.circling:>5}")


def _cmd_evaluate(a) -> int:
    import time

    from jaxtransport.analysis.grid import evaluate_grid, fig2a_conditions, total
    from jaxtransport.results import load_controller, write_evaluation
    from jaxtransport.sensors import sensor_mask

    genotype, desc, disabled, world = load_controller(a.source, tuple(a.disable_sensor or ()), _world_args(a.world))
    conds = fig2a_conditions(a.groups)
    if a.trials < 1 or a.steps < 1:
        raise ConfigError("--trials and --steps must be >= 1")
    out = _out_dir(a, a.source, "evaluation", "evaluation.json")
    if not a.json:
        print(f"genotype: {desc}")
        print(f"{len(conds)} conditions x {a.trials} trials x {a.steps} steps -> {out}/")
        if world:
            print(_world_line(world))
    bar = _bar(len(conds) * a.trials, "trial", not a.no_progress and not a.json)
    t0 = time.time()
    results = evaluate_grid(genotype, groups=a.groups, trials=a.trials, seed=a.seed, steps=a.steps,
                            record_events=not a.no_events, progress=bar.update if bar else None,
                            mask=sensor_mask(disabled) if disabled else None, world=world)
    wall = time.time() - t0
    if bar:
        bar.close()
    meta = _meta(a, a.source, desc, genotype, trials=a.trials, steps=a.steps, groups=list(a.groups),
                 wall_seconds=round(wall, 2), disable_sensors=list(disabled), world=world,
                 protocol="Fig. 2a: walled 2.2 m arena, half the trials at the long sides, half at the short sides, "
                          "success when the object moved 1 m")
    names = write_evaluation(out, results, meta)
    overall = total(results)
    if a.json:
        print(json.dumps({**meta, "out": out, "conditions": [r.as_dict() for r in results]}))
    else:
        _print_grid(results)
        print(f"overall: {overall.successes}/{overall.trials} successful trials; {wall:.1f} s incl. compilation")
        print(f"wrote {out}/: {' '.join(names)}")
    return 0


def _world_line(world: dict) -> str:
    return "world changed from the calibrated model: " + world_text(world)


_WORLD_HELP = ("change a world parameter (a SimParams field, e.g. mu_contact=0.3, push_force=0.9) for a sensitivity "
               "study; repeatable; recorded in the output (default: the world the genotype was evolved in, the "
               "calibrated model unless its run was evolved with --world)")


def _world_args(items) -> dict:
    """``--world NAME=VALUE`` (repeatable) -> {NAME: float(VALUE)}."""
    out = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        try:
            if not sep or not name.strip():
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"--world takes NAME=VALUE with a number, e.g. mu_contact=0.3; got {item!r}") from None
    return out


def _cmd_behaviour(a) -> int:
    from jaxtransport.analysis import behaviour
    from jaxtransport.results import load_controller
    from jaxtransport.viz import plots
    from jaxtransport.files import write_csv, write_json
    from jaxtransport.sensors import sensor_mask

    genotype, desc, disabled, world = load_controller(a.source, tuple(a.disable_sensor or ()), _world_args(a.world))
    mask = sensor_mask(disabled) if disabled else None
    if a.trials < 1 or a.grid_trials < 0:
        raise ConfigError("--trials must be >= 1 and --grid-trials >= 0")
    out = _out_dir(a, a.source, "behaviour", "behaviour.json")
    if not a.json:
        print(f"genotype: {desc}")
        if world:
            print(_world_line(world))
    tests = behaviour.single_robot_tests(genotype, trials=a.trials, seed=a.seed, mask=mask, world=world, hand=a.hand)
    rows = behaviour.summarize(tests)
    grid = []
    if a.grid_trials:
        from jaxtransport.analysis.grid import fig2a_conditions

        bar = _bar(len(fig2a_conditions(a.groups)) * a.grid_trials, "trial", not a.no_progress and not a.json)
        grid = behaviour.detachments_per_condition(genotype, groups=a.groups, trials=a.grid_trials, seed=a.seed,
                                                   progress=bar.update if bar else None, mask=mask, world=world)
        if bar:
            bar.close()
    meta = _meta(a, a.source, desc, genotype, trials=a.trials, grid_trials=a.grid_trials, disable_sensors=list(disabled),
                 world=world, counter_factor=behaviour.COUNTER_FACTOR, hand=a.hand,
                 protocol="one robot 0.2 m from a long face, facing it, 60 s, unbounded plane; non-static: the object "
                          f"pushed against the robot's heading while it {HAND_WORDS[a.hand]}")
    result = {**meta, "summary": rows, "tests": tests, "detachments": [r.as_dict() for r in grid]}
    write_json(os.path.join(out, "behaviour.json"), result)
    write_csv(os.path.join(out, "table1.csv"), list(rows[0]), [[("" if v is None else v) for v in r.values()]
                                                               for r in rows])
    plots.fig2b(tests, os.path.join(out, "fig2b.png"))
    names = ["behaviour.json", "table1.csv", "fig2b.png"]
    if grid:
        plots.detachments(grid, os.path.join(out, "detachments.png"))
        names.append("detachments.png")
    elif os.path.exists(os.path.join(out, "detachments.png")):  # --overwrite without a grid: drop the stale plot
        os.remove(os.path.join(out, "detachments.png"))
    if a.json:
        print(json.dumps({**meta, "out": out, "summary": rows, "detachments": result["detachments"]}))
        return 0
    print(f"{'test':<11} {'object':<14} {'contact s':>9} {'head-on':>7} {'repositioning':>13} {'first long side':>16} "
          f"{'none':>5} {'other side':>10} {'after s':>7} {'disp m':>7}")
    for r in rows:
        t = f"{r['time_to_other_side_s']:.1f}" if r["time_to_other_side_s"] is not None else "-"
        h = f"{100 * r['head_on_share']:.0f}%" if r["head_on_share"] is not None else "-"
        print(f"{r['test']:<11} {r['object']:<14} {r['contact_s_mean']:>9.1f} {h:>7} {r['repositioning_mean']:>13.2f} "
              f"{r['first_long_side_mean']:>16.2f} {r['trials_none_on_first_long_side']:>2}/{r['trials']:<2} "
              f"{r['reached_other_side']:>7}/{r['trials']:<2} {t:>7} {r['displacement_mean']:>7.3f}")
    print("(means per trial; 'head-on': the share of the contact time the robot pushes into the face, heading within "
          "45 deg of its normal; 'none': trials without a repositioning on the first long side; 'other side': trials "
          "in which the robot reached the opposite long face, 'after s' seconds in)")
    if grid:
        print("detachment events per trial:")
        for r in grid:
            print(f"  {r.condition.label:<28} {r.detachments:.2f}  (success {r.successes}/{r.trials})")
    print(f"wrote {out}/: {' '.join(names)}")
    return 0


def _cmd_render(a) -> int:
    from jaxtransport.analysis.recording import RenderConfig, record_trial
    from jaxtransport.results import load_controller
    from jaxtransport.viz import render
    from jaxtransport.files import write_json
    from jaxtransport.sensors import sensor_mask

    genotype, desc, disabled, world = load_controller(a.source, tuple(a.disable_sensor or ()), _world_args(a.world))
    rc = RenderConfig(n_robots=a.groups, length=a.length, mass=a.mass, side=a.side, seed=a.seed,
                             steps=a.steps, robot=a.robot, walls=not a.no_walls).validate()
    params, final, trace = record_trial(genotype, rc, mask=sensor_mask(disabled) if disabled else None, world=world)
    out = _out_dir(a, a.source, "render", "trial.json")
    render.save_trace(trace, os.path.join(out, "trial.npz"), obj_start=final.obj_start)
    render.save_png(trace, params, rc, os.path.join(out, "render.png"))
    names = ["trial.json", "trial.npz", "render.png"]
    if not a.no_gif:
        render.save_gif(trace, params, rc, os.path.join(out, "render.gif"), frames=a.frames)
        names.append("render.gif")
    import numpy as np

    disp = float(np.linalg.norm(final.bodies.obj_pos - final.obj_start))
    info = {**_meta(a, a.source, desc, genotype), "render": {k: getattr(rc, k) for k in rc.__dataclass_fields__},
            "obj_mass": rc.obj_mass, "world": world, "success": bool(final.done), "steps_used": int(final.steps),
            "displacement": disp}
    write_json(os.path.join(out, "trial.json"), info)
    if a.json:
        print(json.dumps({**info, "out": out}))
    else:
        print(f"genotype: {desc}")
        if world:
            print(_world_line(world))
        print(f"{rc.n_robots} robots, {100 * rc.length:.0f} cm / {1000 * rc.obj_mass:.0f} g, {rc.side} start, seed "
              f"{rc.seed}: object moved {disp:.3f} m in {int(final.steps) * float(params.dt):.1f} s"
              f" ({'success' if bool(final.done) else 'no success'})")
        print(f"wrote {out}/: {' '.join(names)}")
    return 0


def _cmd_figures(a) -> int:
    from jaxtransport.analysis.grid import ConditionResult
    from jaxtransport.io.rundir import load_stats
    from jaxtransport.results import load_evaluation
    from jaxtransport.viz import plots
    from jaxtransport.files import read_json

    if not os.path.isdir(a.dir):
        raise ConfigError(f"{a.dir} is not a directory")
    written = []
    for root, _, files in sorted(os.walk(a.dir)):
        if "stats.csv" in files:
            try:
                stats = load_stats(root, components=True)
            except ValueError as e:
                raise ConfigError(f"{root}/stats.csv is corrupt: {e}") from None
            plots.fitness_curves(stats, os.path.join(root, "fitness.png"))
            written.append(os.path.join(root, "fitness.png"))
        if "evaluation.json" in files:
            meta, results = load_evaluation(root)
            plots.fig2a(results, os.path.join(root, "fig2a.png"))
            written.append(os.path.join(root, "fig2a.png"))
            if plots.has_outcomes(results):
                plots.outcomes(results, os.path.join(root, "outcomes.png"))
                written.append(os.path.join(root, "outcomes.png"))
            if len({r.condition.n_robots for r in results}) > 1:
                plots.scalability(results, os.path.join(root, "scalability.png"))
                written.append(os.path.join(root, "scalability.png"))
        if "behaviour.json" in files:
            d = read_json(os.path.join(root, "behaviour.json"))
            try:
                plots.fig2b(d["tests"], os.path.join(root, "fig2b.png"))
                written.append(os.path.join(root, "fig2b.png"))
                if d.get("detachments"):
                    grid = [ConditionResult.from_dict(c) for c in d["detachments"]]
                    plots.detachments(grid, os.path.join(root, "detachments.png"))
                    written.append(os.path.join(root, "detachments.png"))
            except (KeyError, TypeError, ValueError) as e:
                raise ConfigError(f"{root}/behaviour.json is not a behaviour result: {e}") from None
    if not written:
        raise ConfigError(f"{a.dir} holds no stats.csv, evaluation.json or behaviour.json")
    for w in written:
        print(f"wrote {w}")
    return 0


def gen_range(text: str) -> tuple[int, int]:
    try:
        a, b = text.split("-")
        return int(a), int(b)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected FIRST-LAST like 1000-3000, got {text!r}") from None


def _controller_args(p, name: str, printed: str, progress: bool = True) -> None:
    """The arguments every command on one controller takes: the genotype
    source, seed, ablated sensors, a changed world, output directory,
    --overwrite, --json."""
    p.add_argument("source", nargs="?", default=None,
                   help="a shipped controller (packaged:paper, the default: the paper's protocol; packaged:best: "
                   "Fig. 2a, Fig. 2b and Table 1 together, with named deviations; `jaxtransport champion --info "
                   "NAME` prints its card), a run directory (its champion, else its best), RUN_DIR#R@G (run R's "
                   "best genotype of generation G), a genotype .npy, or a .json with a 'genotype' list")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--disable-sensor", action="append", choices=list(SENSOR_SLICES), default=None,
                   help="zero these inputs too (those a run was evolved without are zeroed anyway)")
    p.add_argument("--world", action="append", metavar="NAME=VALUE", default=None, help=_WORLD_HELP)
    p.add_argument("--out", default=None, help=f"output directory (default: SOURCE/{name} or {name}s/NAME)")
    p.add_argument("--overwrite", action="store_true", help="replace a result in --out")
    if progress:
        p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true", help=f"print {printed} as one JSON line")


def _add_evaluation(sub) -> None:
    from jaxtransport.analysis.champion import GRID_RANKS
    from jaxtransport.analysis.grid import FIG2A_STEPS

    c = sub.add_parser("champion", help="select the champion: re-evaluate each generation's best genotype",
                       description="Re-evaluate the best genotype of every generation in a range, of every run, on "
                       "varied group sizes, object lengths, masses and start sides (Fig. 2a protocol); write "
                       "champion.json, champion.npy and champion_ranking.csv into the run directory. Several run "
                       "directories (e.g. other seeds) are pooled into one selection, as the paper pools its runs; "
                       "--out is then required.")
    c.add_argument("run_dir", nargs="*", help="run directory (several: pooled); DIR:FIRST-LAST gives that "
                   "directory its own generation range instead of --generations")
    c.add_argument("--info", metavar="NAME", default=None,
                   help="print the card of a shipped controller (paper, best; 'all' for every one) and exit: "
                        "world, deviations, selection, Fig. 2a and Table 1, run directory and generation")
    c.add_argument("--generations", type=gen_range, default=(1000, 3000),
                   help="FIRST-LAST generations (0-based, LAST excluded; default 1000-3000; a shorter run: all)")
    c.add_argument("--stride", type=int, default=1, help="every K-th generation")
    c.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes (1-16)")
    c.add_argument("--trials", type=int, default=8, help="trials per group size per genotype")
    c.add_argument("--steps", type=int, default=FIG2A_STEPS, help=f"control steps per trial ({FIG2A_STEPS} = 180 s)")
    c.add_argument("--seed", type=int, default=1)
    c.add_argument("--finalists", type=int, default=0,
                   help="re-evaluate the best K of the ranking on new trials and pick the best of those "
                        "(against the winner's curse; default 0: the paper's single round)")
    c.add_argument("--finalist-trials", type=int, default=40, help="trials per group size in the second round")
    c.add_argument("--grid-finalists", type=int, default=0,
                   help="a third round: evaluate the best K so far on the Fig. 2a grid (seed + 2) and rank them by "
                        "conditions at >= --grid-threshold, then successes (--grid-rank: the other way round; "
                        "default 0: none)")
    c.add_argument("--grid-finalist-trials", type=int, default=40, help="trials per condition in the third round")
    c.add_argument("--grid-threshold", type=float, default=0.8, help="success rate a condition must reach there")
    c.add_argument("--grid-rank", choices=GRID_RANKS, default="conditions",
                   help="what the third round ranks by first: conditions met (default) or successes (the steadier "
                        "score at a few dozen trials per condition)")
    c.add_argument("--distinct", action="store_true",
                   help="evaluate each distinct genotype once (elitism repeats the best for generations; copies "
                        "follow their first occurrence in the ranking and take no finalist's place)")
    c.add_argument("--out", default=None, help="write the champion files here instead of into RUN_DIR")
    c.add_argument("--overwrite", action="store_true", help="replace an existing champion.json")
    c.add_argument("--no-progress", action="store_true")
    c.add_argument("--json", action="store_true", help="print the champion as one JSON line")
    c.set_defaults(func=_cmd_champion)

    e = sub.add_parser("evaluate", help="the Fig. 2a grid: success rates per group size, length and mass",
                       description="Evaluate a genotype (a run directory's champion or best, a .npy or a .json "
                       "file) on the Fig. 2a grid: group sizes x 30/40 cm x N*150/N*163.3 g, half the trials at the "
                       f"long sides, half at the short sides, walled 2.2 m arena, {FIG2A_STEPS} steps, success at 1 m. "
                       "--groups 3-16 is the scalability study.")
    e.add_argument("--trials", type=int, default=10, help="trials per condition")
    e.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes, e.g. 3,4,5,6 or 3-16")
    e.add_argument("--steps", type=int, default=FIG2A_STEPS, help=f"control steps per trial ({FIG2A_STEPS} = 180 s)")
    e.add_argument("--no-events", action="store_true",
                   help="skip the detachment, stalemate and circling counts (no traces; faster)")
    _controller_args(e, "evaluation", "every condition")
    e.set_defaults(func=_cmd_evaluate)

    b = sub.add_parser("behaviour", help="single-robot tests L/H/R (Fig. 2b), static vs non-static (Table 1), "
                       "detachments", description="Repositioning events of one robot pushing the L, H, R objects "
                       "(Fig. 2b) and the static / non-static 30 cm / 600 g object (Table 1), and detachment events "
                       "of groups in every Fig. 2a condition.")
    b.add_argument("--trials", type=int, default=10, help="trials per single-robot test")
    b.add_argument("--grid-trials", type=int, default=10, help="trials per Fig. 2a condition for detachments (0: skip)")
    b.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes for the detachment counts")
    b.add_argument("--hand", choices=COUNTER_RULES, default="pushing",
                   help="when the non-static test's hand pushes the object back: while the robot pushes it (heading "
                        "into it, driving forward; default) or while it touches it in any way (the rule before 0.8.13)")
    _controller_args(b, "behaviour", "the summary")
    b.set_defaults(func=_cmd_behaviour)

    r = sub.add_parser("render", help="draw one trial: top-down PNG with sensor readings, and a GIF",
                       description="Run one trial (Fig. 2a protocol by default) and draw it: trajectory, object "
                       "outlines, contacts, the IR and optic-flow readings of one robot (PNG), an animation (GIF), "
                       "and the full trace (trial.npz).")
    r.add_argument("--groups", type=int, default=4, help="group size N (1-16)")
    r.add_argument("--length", type=float, default=0.30, help="object length (m)")
    r.add_argument("--mass", type=float, default=None, help="object mass (kg; default N * 0.150)")
    r.add_argument("--side", choices=["long", "short", "evolution"], default="long", help="start placement")
    r.add_argument("--steps", type=int, default=FIG2A_STEPS, help="control steps (the trial stops at 1 m)")
    r.add_argument("--robot", type=int, default=0, help="robot whose readings are plotted")
    r.add_argument("--frames", type=int, default=90, help="GIF frames")
    r.add_argument("--no-gif", action="store_true")
    r.add_argument("--no-walls", action="store_true", help="unbounded plane instead of the 2.2 m arena")
    _controller_args(r, "render", "the outcome", progress=False)
    r.set_defaults(func=_cmd_render)

    m = sub.add_parser("summary", help="tabulate run directories: best fitness, f2, when transport emerged",
                       description="Read each run directory's config.json and stats.csv and print, per run, the "
                       "best fitness with its f1, f2, f3, the best genotype's largest f2, the first generation whose "
                       "best genotype moved the object --moved m on average (with --sustain W: in W consecutive "
                       "generations), and the population's mean f2 in the "
                       "last generation: a markdown table (the one RESULTS.md quotes), or JSON lines.")
    m.add_argument("run_dir", nargs="+")
    m.add_argument("--at", type=int, default=None, help="summarise the first G generations only (default: all)")
    m.add_argument("--moved", type=float, default=1.0, help="the distance (m) that counts as transport (default 1)")
    m.add_argument("--sustain", type=int, default=1, metavar="W",
                   help="count transport from the first of W consecutive generations at --moved (default 1: the "
                   "first generation; a noisy run's best genotype can clear the bar once by luck)")
    m.add_argument("--blocks", type=int, default=None, metavar="B",
                   help="instead: per run, the means over each B generations of the best and the mean fitness, "
                   "the best genotype's f2 (and Table 1 contrast, gate undone, with the share at the cap, for a "
                   "run evolved with --table1-trials) and the population's mean f2")
    m.add_argument("--from", dest="start", type=int, default=None, metavar="G",
                   help="with --blocks: start the first block at generation G (default 0)")
    m.add_argument("--json", action="store_true", help="one JSON line per run directory")
    m.set_defaults(func=_cmd_summary)

    f = sub.add_parser("figures", help="redraw every figure from saved results (stats, evaluation, behaviour)",
                       description="Walk DIR and redraw fitness.png from stats.csv, fig2a.png / scalability.png "
                       "from evaluation.json, fig2b.png / detachments.png from behaviour.json.")
    f.add_argument("dir")
    f.set_defaults(func=_cmd_figures)


# --- calibrate -----------------------------------------------------------------


def _cmd_calibrate(a) -> int:
    from jaxtransport.analysis import calibration

    bad = [n for n in a.groups if not 2 <= n <= 16]
    if bad:
        raise ConfigError(f"--groups sizes must be in 2..16, got {bad}")
    world = _world_args(a.world)
    checks = calibration.run_all(groups=a.groups, world=world)  # checks the world (ConfigError: exit 2)
    world = dict(sorted(world.items()))
    ok = all(c.passed for c in checks)
    if a.json:
        print(json.dumps({"checks": [c.as_dict() for c in checks], "all_pass": ok, "world": world}))
    else:
        if world:
            print(_world_line(world))
        w = max(len(c.name) for c in checks)
        print(f"{'check':<{w}}  {'measured':>10}  {'required':<14} pass")
        for c in checks:
            print(f"{c.name:<{w}}  {c.measured:>10.4g}  {c.required:<14} {'yes' if c.passed else 'NO'}")
        print(f"{sum(c.passed for c in checks)}/{len(checks)} checks pass")
    return 0 if ok else 1


# --- bench ---------------------------------------------------------------------


def _cmd_bench(a) -> int:
    from jaxtransport.analysis.bench import run_bench, run_eval_bench

    if a.markdown:
        from jaxtransport.analysis.bench import performance_markdown
        from jaxtransport.files import atomic_write

        text, rows = performance_markdown(command=_COMMAND, log=None if a.json else print)
        atomic_write(a.markdown, text.encode())
        print(json.dumps({"markdown": a.markdown, "workloads": rows}))
        return 0

    for name in ("runs", "robots", "genotypes", "trials", "steps"):
        if getattr(a, name) is not None and getattr(a, name) < 1:
            raise ConfigError(f"--{name} must be >= 1")
    if a.workload == "evaluate":
        trials = a.trials or 10
        from jaxtransport.analysis.grid import FIG2A_STEPS

        r = run_eval_bench(trials=trials, groups=a.groups, steps=a.steps or FIG2A_STEPS)
        if not a.json:
            print(f"workload: one genotype on the Fig. 2a grid, {r['conditions']} conditions x {trials} trials of "
                  f"{r['steps']} steps (detachment events recorded)")
            print(f"seconds after compilation: {r['seconds']:.2f}")
            print(f"env-steps/s:               {r['env_steps_per_second']:,.0f}")
            print(f"compile seconds:           {r['compile_seconds']:.1f}")
            print(f"backend / device:          {r['backend']} / {r['device']} (x{r['n_devices']})")
        print(json.dumps(r))
        return 0
    trials, steps = a.trials or 12, a.steps or 900
    if a.stage_trials < 1:
        raise ConfigError("--stage-trials must be >= 1")
    r = run_bench(runs=a.runs, robots=a.robots, genotypes=a.genotypes, trials=trials, steps=steps)
    if not a.no_stages:
        from jaxtransport.analysis.bench import stage_profile

        r["stages_ns_per_env_step"] = stage_profile(robots=a.robots, trials=a.stage_trials)
    if not a.json:
        print(f"workload: {a.runs} runs x {a.genotypes} genotypes x {trials} trials = {r['trials_per_call']:,} "
              f"trials of {steps} steps, {a.robots} robots")
        print(f"env-steps/s:            {r['env_steps_per_second']:,.0f}")
        print(f"seconds per generation: {r['seconds_per_generation']:.2f}")
        print(f"compile seconds:        {r['compile_seconds']:.1f}")
        print(f"backend / device:       {r['backend']} / {r['device']} (x{r['n_devices']}, "
              f"{r['trials_per_device']:,} trials each in {r['chunks']} chunk(s), "
              f"solver loop {'unrolled' if r['unrolled'] else 'rolled'})")
        print(f"XLA flops per env-step: {r['xla_flops_per_env_step']}")
        print(f"peak host RSS:          {r['peak_host_rss_bytes'] / 2**20:.0f} MiB")
        st = r.get("stages_ns_per_env_step")
        if st:
            print(f"per stage, one device, {st['stage_trials']:,} trials (ns per env-step):")
            for k in ("physics", "sensors", "random", "ctrnn", "rollout_total"):
                print(f"  {k:<14} {st[k]:>9,.0f}")
            print(f"  {'ga':<14} {st['ga_ns_per_genotype']:>9,.0f} per genotype and generation")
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
    _add_evaluation(sub)
    c = sub.add_parser("calibrate", help="run the calibration checks of MODEL.md section 6",
                       description="Scripted pushers against the paper's facts; exit 0 only when all pass.")
    c.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes for the force checks (2-16)")
    c.add_argument("--world", action="append", metavar="NAME=VALUE", default=None,
                   help="run the checks in a changed world (a SimParams field, e.g. mu_contact=0.35, as evolve "
                   "--world takes it; repeatable): which of the paper's facts still hold there")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=_cmd_calibrate)
    from jaxtransport import reproduce

    rp = sub.add_parser("reproduce", help="the paper's post-evaluation of a run: champion, Fig. 2a, scalability, "
                        "Fig. 2b / Table 1, paper_summary.md",
                        description="Select the champion of RUN_DIR (unless it has one), evaluate it on the Fig. 2a "
                        "grid, run the scalability study and the single-robot tests, and write paper_summary.md. "
                        "Each stage is the command of the same name; a stage whose output exists is reused.")
    reproduce.add_arguments(rp)
    rp.set_defaults(func=reproduce.run)
    b = sub.add_parser("bench", help="time a workload after compilation (prints a JSON line)",
                       description="Default: one generation of the paper's experiment, 24,000 trials in one call. "
                       "--workload evaluate: one genotype on the Fig. 2a grid.")
    b.add_argument("--workload", choices=["evolution", "evaluate"], default="evolution")
    b.add_argument("--runs", type=int, default=20)
    b.add_argument("--robots", type=int, default=4)
    b.add_argument("--genotypes", type=int, default=100)
    b.add_argument("--trials", type=int, default=None, help="trials per genotype (12) or per condition (10)")
    b.add_argument("--steps", type=int, default=None, help="steps per trial (900; evaluate: 1384)")
    b.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="evaluate: group sizes")
    b.add_argument("--no-stages", action="store_true", help="skip the per-stage split (physics, sensors, ...)")
    b.add_argument("--stage-trials", type=int, default=3000, help="trials on one device for the per-stage split")
    b.add_argument("--json", action="store_true", help="print only the JSON line")
    b.add_argument("--markdown", metavar="FILE", default=None,
                   help="instead: run the standard workloads (4, 16 and 64 robots at the paper's batch, one run, "
                        "the Fig. 2a grid) and write FILE (e.g. docs/performance.md), replaced, not appended")
    b.set_defaults(func=_cmd_bench)
    return p


#: the protocol line of a behaviour result, per --hand
HAND_WORDS = {"pushing": "pushes it (touching it head-on, driving forward)", "touching": "touches it"}
_COMMAND = ""  # the command line of this invocation of main(), as results record it


def main(argv: list[str] | None = None) -> int:
    from jaxtransport import configure_cpu

    global _COMMAND
    _COMMAND = " ".join(["jaxtransport", *(sys.argv[1:] if argv is None else argv)])
    configure_cpu()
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
