"""The paper's protocol in full: 20 runs x 3000 generations of ``--preset
paper`` and the optic-flow ablation (6 runs without optic flow), as run
directories of a few runs each, resumed across working days.

Prints where every directory of the plan stands (generations done, CPU time
left at the best and the slowest rate its directories reached) and, with
``--run``, evolves them one after another, resuming each from its last
checkpoint: SIGTERM stops the one running at its next checkpoint (every 50
generations) and the campaign with it, and ``--run`` again goes on from there.
A directory that exists with another protocol is refused (one line, exit 2).
When an arm is finished, ``--run`` goes on to its post-evaluation
(``jaxtransport reproduce`` over generations 1000-3000 of all its runs: the
champion, Fig. 2a, scalability 3-16, Fig. 2b and Table 1, in
``ROOT/ARM-champion-N-runs``; a stage already written is reused, so an
interrupted post-evaluation continues from its last finished stage; the
champion stage itself starts again); ``--no-reproduce`` leaves it out, and
without ``--run`` the command is printed.

    python scripts/research/paper_campaign.py                         # where each directory stands
    nohup nice -n 19 python scripts/research/paper_campaign.py --run > campaign.log 2>&1 &
    kill -TERM PID                                                    # stop at the next checkpoint
    python scripts/research/paper_campaign.py --commands              # the evolve commands, to run by hand

Commit a directory once, when it stops or finishes (``git add`` its files by
name; not while it runs).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

#: (runs, seed) of each directory per arm: 20 runs, and 6 without optic flow
#: (the first three directories' seeds, so the ablation's runs start from the
#: same random populations as theirs)
PLAN = {
    "paper": [(2, 0), (4, 1), (4, 2), (4, 3), (4, 4), (2, 5)],
    "no-optic-flow": [(2, 0), (4, 1)],
}
DISABLED = {"paper": (), "no-optic-flow": ("optic_flow",)}
CHECKPOINT_EVERY = 50
CHAMPION_RANGE = "1000-3000"


def directories(root: str, arm: str) -> list[tuple[str, int, int]]:
    """``(path, runs, seed)`` of the arm's run directories under ``root``."""
    suffix = "" if arm == "paper" else f"-{arm}"
    return [(os.path.join(root, f"paper-r{r}-s{s}{suffix}"), r, s) for r, s in PLAN[arm]]


def expected_config(arm: str, runs: int, seed: int, generations: int):
    from jaxtransport.evolution.engine import PRESETS

    return PRESETS["paper"].replace(runs=runs, seed=seed, generations=generations,
                                    disable_sensors=DISABLED[arm], checkpoint_every=CHECKPOINT_EVERY).validate()


def status(path: str, arm: str, runs: int, seed: int, generations: int) -> dict:
    """Where one directory stands: ``done`` generations (0: not started),
    ``target``, ``finished``, and its best measured ``rate`` (env-steps/s,
    None if it has no summary). Raises ConfigError for another protocol."""
    import numpy as np

    from jaxtransport.config import ConfigError
    from jaxtransport.io.rundir import config_diff, load_config

    want = expected_config(arm, runs, seed, generations)
    if not os.path.exists(os.path.join(path, "config.json")):
        return {"path": path, "runs": runs, "seed": seed, "done": 0, "target": generations, "finished": False,
                "rate": None, "started": False}
    diff = config_diff(load_config(path), want)
    if diff:
        raise ConfigError(f"{path} is not this campaign's protocol: {', '.join(diff)} differ")
    done = 0
    try:
        with np.load(os.path.join(path, "checkpoint.npz")) as z:
            done = int(z["done"])
    except FileNotFoundError:
        pass
    rate = None
    summary = os.path.join(path, "summary.json")
    if os.path.exists(summary):
        with open(summary) as f:
            rate = json.load(f).get("env_steps_per_second")
    return {"path": path, "runs": runs, "seed": seed, "done": done, "target": generations,
            "finished": done >= generations, "rate": rate, "started": True}


def evolve_argv(st: dict, arm: str) -> list[str]:
    """The ``jaxtransport`` arguments that start or continue the directory."""
    if st["started"]:
        return ["evolve", "--resume", st["path"], "--generations", str(st["target"])]
    argv = ["evolve", "--preset", "paper", "--runs", str(st["runs"]), "--seed", str(st["seed"]),
            "--generations", str(st["target"]), "--checkpoint-every", str(CHECKPOINT_EVERY), "--out", st["path"]]
    for name in DISABLED[arm]:
        argv += ["--disable-sensor", name]
    return argv


def env_steps(runs: int, generations: int) -> float:
    from jaxtransport.evolution.engine import PRESETS

    p = PRESETS["paper"]
    return float(runs) * generations * p.population * p.trials * p.steps


def report(table: dict[str, list[dict]]) -> list[str]:
    """A markdown table of every directory, and the CPU time left per arm."""
    rates = [st["rate"] for sts in table.values() for st in sts if st["rate"]]
    lines = ["| arm | directory | runs | seed | generations | state |", "|---|---|---|---|---|---|"]
    for arm, sts in table.items():
        for st in sts:
            state = "finished" if st["finished"] else ("in progress (its last checkpoint)" if st["started"]
                                                       else "not started")
            lines.append(f"| {arm} | {st['path']} | {st['runs']} | {st['seed']} | {st['done']} of {st['target']} "
                         f"| {state} |")
    lines.append("")
    fast, slow = (max(rates), min(rates)) if rates else (None, None)
    for arm, sts in table.items():
        runs_done = sum(st["runs"] for st in sts if st["finished"])
        left = sum(env_steps(st["runs"], st["target"] - st["done"]) for st in sts)
        cost = ""
        if fast and left:
            cost = f", about {left / fast / 3600:.1f} h at {fast:,.0f} env-steps/s (the best rate so far)"
            if slow < fast:
                cost += f", {left / slow / 3600:.1f} h at {slow:,.0f} (the slowest)"
        lines.append(f"{arm}: {runs_done} of {sum(st['runs'] for st in sts)} runs finished; "
                     f"{left:.3g} env-steps left{cost}")
    return lines


def reproduce_argv(arm: str, sts: list[dict]) -> list[str]:
    """The ``jaxtransport`` arguments of an arm's post-evaluation: one
    champion over generations 1000-3000 of all its runs, and its figures."""
    out = os.path.join(os.path.dirname(sts[0]["path"]) or ".", f"{arm}-champion-{sum(s['runs'] for s in sts)}-runs")
    return ["reproduce", *(st["path"] for st in sts), "--generations", CHAMPION_RANGE, "--out", out]


def champion_command(arm: str, sts: list[dict]) -> str:
    return "jaxtransport " + " ".join(reproduce_argv(arm, sts))


def main(argv=None, runner=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", default="results", help="where the run directories are (default results)")
    ap.add_argument("--arm", choices=["all", *PLAN], default="all",
                    help="which arm (default all: the paper's runs first, then the ablation)")
    ap.add_argument("--generations", type=int, default=3000, help="generations per run (default the paper's 3000)")
    ap.add_argument("--run", action="store_true", help="evolve the unfinished directories in order, to the end or "
                                                       "to a SIGTERM (stops at the next checkpoint)")
    ap.add_argument("--no-reproduce", action="store_true",
                    help="with --run: do not go on to a finished arm's post-evaluation (champion and figures)")
    ap.add_argument("--commands", action="store_true", help="print the evolve command of each unfinished directory")
    ap.add_argument("--json", action="store_true", help="print the status as JSON")
    a = ap.parse_args(argv)

    from jaxtransport.config import ConfigError

    arms = list(PLAN) if a.arm == "all" else [a.arm]
    try:
        if a.generations < 1:
            raise ConfigError(f"--generations must be >= 1, got {a.generations}")
        table = {arm: [status(p, arm, r, s, a.generations) for p, r, s in directories(a.root, arm)] for arm in arms}
    except ConfigError as e:
        print(f"paper_campaign: error: {e}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(table, indent=1))
    else:
        print("\n".join(report(table)))
    if a.commands:
        for arm in arms:
            for st in table[arm]:
                if not st["finished"]:
                    print("jaxtransport " + " ".join(evolve_argv(st, arm)))
    if not a.run:
        for arm in arms:
            if all(st["finished"] for st in table[arm]):
                print(f"{arm} finished; its champion and figures: {champion_command(arm, table[arm])}")
        return 0
    if runner is None:
        from jaxtransport.cli import main as runner
    from jaxtransport import release_compiled
    for arm in arms:
        for st in table[arm]:
            if st["finished"]:
                continue
            print(f"\n== {arm}: {st['path']} from generation {st['done']} ==", flush=True)
            rc = runner(evolve_argv(st, arm))
            release_compiled()  # one process runs every directory: keep its compiled programs few
            if rc:
                return rc
            summary = os.path.join(st["path"], "summary.json")
            with open(summary) as f:
                if json.load(f).get("stopped"):
                    print(f"campaign stopped with {st['path']} at a checkpoint; --run again to go on")
                    return 0
        done = [status(p, arm, r, s, a.generations) for p, r, s in directories(a.root, arm)]
        if not all(st["finished"] for st in done):
            continue
        if a.no_reproduce:
            print(f"{arm} finished; its champion and figures: {champion_command(arm, done)}")
            continue
        print(f"\n== {arm} finished: its post-evaluation ==\n$ {champion_command(arm, done)}", flush=True)
        rc = runner(reproduce_argv(arm, done))
        release_compiled()
        if rc:
            return rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
