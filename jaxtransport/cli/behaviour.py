"""``jaxtransport behaviour``: the single-robot tests of Fig. 2b and Table 1
and the detachment counts of groups, for one controller."""

from __future__ import annotations

import json

from jaxtransport.config import COUNTER_RULES, ConfigError
from jaxtransport.cli.args import (HAND_WORDS, controller_args, int_list, out_dir, progress_bar, result_meta,
                                   world_args, world_line)


def add(sub) -> None:
    """The ``behaviour`` command's parser."""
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
    b.set_defaults(func=run)


def run(a) -> int:
    from jaxtransport.analysis import behaviour
    from jaxtransport.io.sources import load_controller
    from jaxtransport.io.behaviour import write_behaviour
    from jaxtransport.sensors import sensor_mask

    genotype, desc, disabled, world, policy = load_controller(a.source, tuple(a.disable_sensor or ()),
                                                              world_args(a.world))
    mask = sensor_mask(disabled) if disabled else None
    if a.trials < 1 or a.grid_trials < 0:
        raise ConfigError("--trials must be >= 1 and --grid-trials >= 0")
    out = out_dir(a, a.source, "behaviour", "behaviour.json")
    if not a.json:
        print(f"genotype: {desc}")
        if world:
            print(world_line(world))
    tests = behaviour.single_robot_tests(genotype, trials=a.trials, seed=a.seed, mask=mask, world=world, hand=a.hand,
                                        policy=policy)
    rows = behaviour.summarize(tests)
    grid = []
    if a.grid_trials:
        from jaxtransport.analysis.grid import fig2a_conditions

        bar = progress_bar(len(fig2a_conditions(a.groups)) * a.grid_trials, "trial", not a.no_progress and not a.json)
        grid = behaviour.detachments_per_condition(genotype, groups=a.groups, trials=a.grid_trials, seed=a.seed,
                                                   progress=bar.update if bar else None, mask=mask, world=world,
                                                   policy=policy)
        if bar:
            bar.close()
    meta = result_meta(a, a.source, desc, genotype, trials=a.trials, grid_trials=a.grid_trials, disable_sensors=list(disabled),
                 world=world, counter_factor=behaviour.COUNTER_FACTOR, hand=a.hand,
                 protocol="one robot 0.2 m from a long face, facing it, 60 s, unbounded plane; non-static: the object "
                          f"pushed against the robot's heading while it {HAND_WORDS[a.hand]}")
    result = {**meta, "summary": rows, "tests": tests, "detachments": [r.as_dict() for r in grid]}
    names = write_behaviour(out, result)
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
