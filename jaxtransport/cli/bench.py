"""``jaxtransport bench``: time a workload after compilation (a JSON line), or
regenerate docs/performance.md (``--markdown``)."""

from __future__ import annotations

import json

from jaxtransport.config import ConfigError
from jaxtransport.cli import args
from jaxtransport.cli.args import int_list


def add(sub) -> None:
    """The ``bench`` command's parser."""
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
    b.add_argument("--stage-trials", type=int, default=None,
                   help="trials on one device for the per-stage split (default: the workload's own chunk per device, "
                        "so that the split adds up to the bench figure)")
    b.add_argument("--json", action="store_true", help="print only the JSON line")
    b.add_argument("--markdown", metavar="FILE", default=None,
                   help="instead: run the standard workloads (4 robots at the paper's batch and in one run, 16 "
                        "robots at the paper's batch, 64 in one run, the Fig. 2a grid) and write FILE "
                        "(e.g. docs/performance.md), replaced, not appended")
    b.set_defaults(func=run)


def run(a) -> int:
    from jaxtransport.analysis.bench import run_bench, run_eval_bench

    if a.markdown:
        from jaxtransport.analysis.bench import performance_markdown
        from jaxtransport.files import atomic_write

        text, rows = performance_markdown(command=args.command(), log=None if a.json else print)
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
    if a.stage_trials is not None and a.stage_trials < 1:
        raise ConfigError("--stage-trials must be >= 1")
    r = run_bench(runs=a.runs, robots=a.robots, genotypes=a.genotypes, trials=trials, steps=steps)
    if not a.no_stages:
        from jaxtransport.analysis.bench import profiled

        r["stages_ns_per_env_step"] = profiled(r, a.robots, trials=a.stage_trials)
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
            from jaxtransport.analysis.bench import STAGES

            for k in STAGES:
                print(f"  {k:<14} {st[k]:>9,.0f}")
            print(f"  {'ga':<14} {st['ga_ns_per_genotype']:>9,.0f} per genotype and generation")
    print(json.dumps(r))
    return 0
