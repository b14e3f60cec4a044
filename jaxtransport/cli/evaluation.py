"""``jaxtransport champion``, ``evaluate``, ``behaviour``, ``render``: commands on one
controller or one run directory (the computations are in :mod:`jaxtransport.analysis`,
the files in :mod:`jaxtransport.results`)."""

from __future__ import annotations

import argparse
import json
import os

from jaxtransport.config import COUNTER_RULES, ConfigError
from jaxtransport.cli.args import HAND_WORDS, controller_args, gen_range, int_list, out_dir, progress_bar, result_meta, world_args, world_line
from jaxtransport.cli.summary import _cmd_figures, _cmd_summary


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
    bar = progress_bar(total, "trial", not a.no_progress and not a.json)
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


def _cmd_evaluate(a) -> int:
    import time

    from jaxtransport.analysis.grid import evaluate_grid, fig2a_conditions, total
    from jaxtransport.results import load_controller, write_evaluation
    from jaxtransport.sensors import sensor_mask

    genotype, desc, disabled, world = load_controller(a.source, tuple(a.disable_sensor or ()), world_args(a.world))
    conds = fig2a_conditions(a.groups)
    if a.trials < 1 or a.steps < 1:
        raise ConfigError("--trials and --steps must be >= 1")
    out = out_dir(a, a.source, "evaluation", "evaluation.json")
    if not a.json:
        print(f"genotype: {desc}")
        print(f"{len(conds)} conditions x {a.trials} trials x {a.steps} steps -> {out}/")
        if world:
            print(world_line(world))
    bar = progress_bar(len(conds) * a.trials, "trial", not a.no_progress and not a.json)
    t0 = time.time()
    results = evaluate_grid(genotype, groups=a.groups, trials=a.trials, seed=a.seed, steps=a.steps,
                            record_events=not a.no_events, progress=bar.update if bar else None,
                            mask=sensor_mask(disabled) if disabled else None, world=world)
    wall = time.time() - t0
    if bar:
        bar.close()
    meta = result_meta(a, a.source, desc, genotype, trials=a.trials, steps=a.steps, groups=list(a.groups),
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


def _cmd_behaviour(a) -> int:
    from jaxtransport.analysis import behaviour
    from jaxtransport.results import load_controller
    from jaxtransport.viz import plots
    from jaxtransport.files import write_csv, write_json
    from jaxtransport.sensors import sensor_mask

    genotype, desc, disabled, world = load_controller(a.source, tuple(a.disable_sensor or ()), world_args(a.world))
    mask = sensor_mask(disabled) if disabled else None
    if a.trials < 1 or a.grid_trials < 0:
        raise ConfigError("--trials must be >= 1 and --grid-trials >= 0")
    out = out_dir(a, a.source, "behaviour", "behaviour.json")
    if not a.json:
        print(f"genotype: {desc}")
        if world:
            print(world_line(world))
    tests = behaviour.single_robot_tests(genotype, trials=a.trials, seed=a.seed, mask=mask, world=world, hand=a.hand)
    rows = behaviour.summarize(tests)
    grid = []
    if a.grid_trials:
        from jaxtransport.analysis.grid import fig2a_conditions

        bar = progress_bar(len(fig2a_conditions(a.groups)) * a.grid_trials, "trial", not a.no_progress and not a.json)
        grid = behaviour.detachments_per_condition(genotype, groups=a.groups, trials=a.grid_trials, seed=a.seed,
                                                   progress=bar.update if bar else None, mask=mask, world=world)
        if bar:
            bar.close()
    meta = result_meta(a, a.source, desc, genotype, trials=a.trials, grid_trials=a.grid_trials, disable_sensors=list(disabled),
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

    genotype, desc, disabled, world = load_controller(a.source, tuple(a.disable_sensor or ()), world_args(a.world))
    rc = RenderConfig(n_robots=a.groups, length=a.length, mass=a.mass, side=a.side, seed=a.seed,
                             steps=a.steps, robot=a.robot, walls=not a.no_walls).validate()
    params, final, trace = record_trial(genotype, rc, mask=sensor_mask(disabled) if disabled else None, world=world)
    out = out_dir(a, a.source, "render", "trial.json")
    render.save_trace(trace, os.path.join(out, "trial.npz"), obj_start=final.obj_start)
    render.save_png(trace, params, rc, os.path.join(out, "render.png"))
    names = ["trial.json", "trial.npz", "render.png"]
    if not a.no_gif:
        render.save_gif(trace, params, rc, os.path.join(out, "render.gif"), frames=a.frames)
        names.append("render.gif")
    import numpy as np

    disp = float(np.linalg.norm(final.bodies.obj_pos - final.obj_start))
    info = {**result_meta(a, a.source, desc, genotype), "render": {k: getattr(rc, k) for k in rc.__dataclass_fields__},
            "obj_mass": rc.obj_mass, "world": world, "success": bool(final.done), "steps_used": int(final.steps),
            "displacement": disp}
    write_json(os.path.join(out, "trial.json"), info)
    if a.json:
        print(json.dumps({**info, "out": out}))
    else:
        print(f"genotype: {desc}")
        if world:
            print(world_line(world))
        print(f"{rc.n_robots} robots, {100 * rc.length:.0f} cm / {1000 * rc.obj_mass:.0f} g, {rc.side} start, seed "
              f"{rc.seed}: object moved {disp:.3f} m in {int(final.steps) * float(params.dt):.1f} s"
              f" ({'success' if bool(final.done) else 'no success'})")
        print(f"wrote {out}/: {' '.join(names)}")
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
    controller_args(e, "evaluation", "every condition")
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
    controller_args(b, "behaviour", "the summary")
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
    controller_args(r, "render", "the outcome", progress=False)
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
