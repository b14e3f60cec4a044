"""``jaxtransport evaluate``: one controller on the Fig. 2a grid (or other
group sizes: the scalability study), printed and written to a directory."""

from __future__ import annotations

import json

from jaxtransport.config import ConfigError
from jaxtransport.cli.args import (OBJECT_HELP, controller_args, int_list, out_dir, progress_bar, result_meta,
                                   world_args, world_line)


def add(sub) -> None:
    """The ``evaluate`` command's parser."""
    from jaxtransport.analysis.grid import FIG2A_STEPS

    e = sub.add_parser("evaluate", help="the Fig. 2a grid: success rates per group size, length and mass",
                       description="Evaluate a genotype (a run directory's champion or best, a .npy or a .json "
                       "file) on the Fig. 2a grid: group sizes x 30/40 cm x N*150/N*163.3 g, half the trials at the "
                       f"long sides, half at the short sides, walled 2.2 m arena, {FIG2A_STEPS} steps, success at 1 m. "
                       "--groups 3-16 is the scalability study.")
    e.add_argument("--trials", type=int, default=10, help="trials per condition")
    e.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes, e.g. 3,4,5,6 or 3-16")
    e.add_argument("--steps", type=int, default=FIG2A_STEPS, help=f"control steps per trial ({FIG2A_STEPS} = 180 s)")
    e.add_argument("--object", default=None, metavar="SPEC",
                   help=OBJECT_HELP + "; replaces the grid's 30 and 40 cm cuboids (box:L,W: that cuboid); the long "
                   "and short sides are the faces across and at the ends of its principal axis")
    e.add_argument("--no-events", action="store_true",
                   help="skip the detachment, stalemate and circling counts (no traces; faster)")
    controller_args(e, "evaluation", "every condition")
    e.set_defaults(func=run)


def run(a) -> int:
    import time

    from jaxtransport.analysis.grid import evaluate_grid, fig2a_conditions, total
    from jaxtransport.io.evaluation import write_evaluation
    from jaxtransport.io.sources import load_controller
    from jaxtransport.sensors import sensor_mask

    from jaxtransport.config import OBJECT_LENGTHS
    from jaxtransport.world import shapes

    shape = shapes.parse(a.object) if a.object else None  # ConfigError (exit 2): a bad shape
    lengths = OBJECT_LENGTHS
    if a.object and shape is None:  # box:L,W: the paper's cuboid at that length, or another width as a polygon
        length, width = shapes.box_size(a.object)
        lengths = (length,)
        if abs(width - 0.06) > 1e-9:
            shape = shapes.parse(a.object, box_as_polygon=True)
    genotype, desc, disabled, world, policy = load_controller(a.source, tuple(a.disable_sensor or ()),
                                                              world_args(a.world))
    if shape is not None and "obj_width" in world:
        raise ConfigError("obj_width is set by the object's shape, not by a world override")
    conds = fig2a_conditions(a.groups, lengths, shape=shape)
    if a.trials < 1 or a.steps < 1:
        raise ConfigError("--trials and --steps must be >= 1")
    out = out_dir(a, a.source, "evaluation", "evaluation.json")
    if not a.json:
        print(f"genotype: {desc}")
        if shape is not None:
            print(f"object: {shape.describe()}")
        print(f"{len(conds)} conditions x {a.trials} trials x {a.steps} steps -> {out}/")
        if world:
            print(world_line(world))
    bar = progress_bar(len(conds) * a.trials, "trial", not a.no_progress and not a.json)
    t0 = time.time()
    results = evaluate_grid(genotype, groups=a.groups, trials=a.trials, seed=a.seed, steps=a.steps, lengths=lengths,
                            shape=shape,
                            record_events=not a.no_events, progress=bar.update if bar else None,
                            mask=sensor_mask(disabled) if disabled else None, world=world, policy=policy)
    wall = time.time() - t0
    if bar:
        bar.close()
    meta = result_meta(a, a.source, desc, genotype, trials=a.trials, steps=a.steps, groups=list(a.groups),
                 wall_seconds=round(wall, 2), disable_sensors=list(disabled), world=world,
                 object=shape.spec if shape is not None else (a.object or None),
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


def _print_grid(results) -> None:
    corner = any(r.cornered is not None for r in results)  # another shape, with events: its concave corners
    print(f"{'condition':<28} {'success':>9} {'95% CI':>13} {'long':>6} {'short':>6} {'time s':>7} "
          f"{'disp m':>7} {'detach':>7} {'stalem':>6} {'circl':>5}" + (f" {'corner':>6}" if corner else ""))
    for r in results:
        lo, hi = r.ci
        t = f"{r.mean_time_s:.0f}" if r.mean_time_s is not None else "-"
        det = f"{r.detachments:.2f}" if r.detachments is not None else "-"
        nl, ns = r.trials_long, r.trials - r.trials_long
        print(f"{r.condition.label:<28} {r.successes:>3}/{r.trials:<3} {100 * r.rate:>3.0f}% "
              f"[{100 * lo:3.0f}, {100 * hi:3.0f}] {r.successes_long:>3}/{nl:<2} {r.successes - r.successes_long:>3}/"
              f"{ns:<2} {t:>7} {r.mean_displacement:>7.3f} {det:>7} "
              f"{'-' if r.stalemates is None else r.stalemates:>6} {'-' if r.circling is None else r.circling:>5}"
              + (f" {r.cornered:>6}" if corner else ""))
