"""``jaxtransport reproduce RUN_DIR``: the paper's post-evaluation of an
evolution, in one go.

On RUN_DIR (an evolution's run directory): select the champion (unless it has
one), evaluate it on the Fig. 2a grid, run the scalability study over group
sizes, the single-robot tests (Fig. 2b, Table 1) with detachment counts, and
write RUN_DIR/paper_summary.md: the tables RESULTS.md quotes, each with the
command that made it. Every stage is the ``jaxtransport`` command of the same
name (same outputs, same refusal to overwrite; a stage whose output exists is
reused, so an interrupted pipeline continues where it stopped).

    jaxtransport reproduce results/paper-r2-s0 --generations 202-605 --trials 100

With ``--out DIR`` every stage writes under DIR instead (champion.json there,
then DIR/evaluation, DIR/scalability, DIR/behaviour, DIR/paper_summary.md):
a second post-evaluation of a run that has evolved further keeps the first.
Several run directories (evolutions with other seeds) are pooled into one
champion selection, as the paper pools its 20 runs; ``--out`` is then
required.

The command-line layer: it runs the other commands (:func:`jaxtransport.cli.main`).
"""

from __future__ import annotations

import argparse
import os

from jaxtransport.analysis import behaviour
from jaxtransport.analysis.champion import GRID_RANKS
from jaxtransport.analysis.grid import total
from jaxtransport.config import ConfigError, world_text
from jaxtransport.files import atomic_write, read_json
from jaxtransport.io.evaluation import load_evaluation


def _run(args: list[str]) -> None:
    import jaxtransport
    from jaxtransport.cli import main as cli

    print("$ jaxtransport " + " ".join(args), flush=True)
    rc = cli(args)
    if rc != 0:
        raise SystemExit(rc)
    # each stage compiles its own programs; XLA's CPU backend maps each
    # program's code in hundreds of memory regions and a process may hold at
    # most vm.max_map_count (65,530) of them, so drop them between stages
    jaxtransport.release_compiled()


def evolved_in(champ: dict) -> list[str]:
    """What the champion was evolved without and in (champion.json's
    ``disable_sensors`` and ``world``): every stage ran it so, as the
    evaluation commands do."""
    out = []
    if champ.get("disable_sensors"):
        out.append(f"Evolved without {'+'.join(champ['disable_sensors'])}: those inputs are zeroed in every stage.")
    if champ.get("world"):
        out.append(f"Evolved in a changed world ({world_text(champ['world'])}): every stage runs in it.")
    return out + [""] if out else []


def grid_table(path: str) -> list[str]:
    meta, results = load_evaluation(path)
    out = ["| condition | success | 95 % CI | long-side starts | short-side starts | mean time (s) | "
           "detachments per trial | stalemates | circling |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lo, hi = r.ci
        t = f"{r.mean_time_s:.0f}" if r.mean_time_s is not None else "-"
        det = f"{r.detachments:.2f}" if r.detachments is not None else "-"
        stale = "-" if r.stalemates is None else f"{r.stalemates}/{r.trials - r.successes}"
        circ = "-" if r.circling is None else f"{r.circling}/{r.trials - r.successes}"
        out.append(f"| {r.condition.label} | {r.successes}/{r.trials} ({100 * r.rate:.0f} %) | "
                   f"{100 * lo:.0f}-{100 * hi:.0f} % | {r.successes_long}/{r.trials_long} | "
                   f"{r.successes - r.successes_long}/{r.trials - r.trials_long} | {t} | {det} | {stale} | {circ} |")
    overall = total(results)
    out.append("")
    out.append(f"{overall.at_target} of {overall.conditions} conditions at >= 80 % success; "
               f"{overall.successes}/{overall.trials} trials in all. "
               "Stalemates: failed trials that end with robots touching opposite faces of the object; "
               "circling: failed trials in which the object travelled >= 1 m in all but ended nearer its start. "
               f"Command: `{meta.get('command', '')}`")
    return out


def _share(x) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def behaviour_table(path: str) -> list[str]:
    d = read_json(os.path.join(path, "behaviour.json"))
    out = ["| test | object | repositioning events per trial (mean) | on the first long side (mean) | "
           "trials without one there | contact (s of 60) | head-on share of it | object moved (m) |",
           "|---|---|---|---|---|---|---|---|"]
    # recomputed from the per-trial lists, not the saved summary: the same
    # numbers, with the field names of this version for files saved by older ones
    for r in behaviour.summarize(d["tests"]):
        out.append(f"| {r['test']} | {r['object']} | {r['repositioning_mean']:.2f} | {r['first_long_side_mean']:.2f} "
                   f"| {r['trials_none_on_first_long_side']}/{r['trials']} | {r['contact_s_mean']:.1f} | "
                   f"{_share(r['head_on_share'])} | {r['displacement_mean']:.3f} |")
    out.append("")
    # the non-static test's hand (behaviour --hand; files before 0.8.13 used "touching")
    out.append(f"Non-static hand: {d.get('hand', 'touching')} (`behaviour --hand`).")
    out.append(f"Command: `{d.get('command', '')}`")
    return out


def grid_round_text(champ: dict) -> str:
    """The champion's third round, when it had one."""
    gr = champ.get("grid_round")
    if not gr:
        return ""
    return (f" on the Fig. 2a grid, {gr['trials_per_condition']} per condition, seed {gr['seed']}: "
            f"{gr['conditions_met']} of {gr['conditions']} conditions at >= {100 * gr['threshold']:.0f} %"
            + (", ranked by successes" if gr.get("ranked_by") == "successes" else ""))


def add(sub) -> None:
    """The ``reproduce`` command's parser."""
    rp = sub.add_parser("reproduce", help="the paper's post-evaluation of a run: champion, Fig. 2a, scalability, "
                        "Fig. 2b / Table 1, paper_summary.md",
                        description="Select the champion of RUN_DIR (unless it has one), evaluate it on the Fig. 2a "
                        "grid, run the scalability study and the single-robot tests, and write paper_summary.md. "
                        "Each stage is the command of the same name; a stage whose output exists is reused.")
    add_arguments(rp)
    rp.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``jaxtransport reproduce``."""
    p.add_argument("run_dir", nargs="+", help="run directory (several: pooled in the champion selection)")
    p.add_argument("--generations", default="1000-3000", help="champion range FIRST-LAST (as `champion`)")
    p.add_argument("--stride", type=int, default=1, help="champion: every K-th generation of the range")
    p.add_argument("--finalists", type=int, default=10, help="champion: second round for the best K")
    p.add_argument("--grid-finalists", type=int, default=0,
                   help="champion: a third round on the Fig. 2a grid for the best K (default 0: none)")
    p.add_argument("--grid-finalist-trials", type=int, default=40, help="champion: trials per condition there")
    p.add_argument("--grid-rank", choices=GRID_RANKS, default="conditions",
                   help="champion: what the third round ranks by first (as `champion --grid-rank`)")
    p.add_argument("--distinct", action="store_true", help="champion: evaluate each distinct genotype once")
    p.add_argument("--trials", type=int, default=100, help="Fig. 2a trials per condition")
    p.add_argument("--scalability", default="3-16", help="group sizes of the scalability study")
    p.add_argument("--scalability-trials", type=int, default=40, help="trials per condition there")
    p.add_argument("--behaviour-trials", type=int, default=20, help="trials per single-robot test")
    p.add_argument("--grid-trials", type=int, default=20, help="trials per Fig. 2a condition for detachments")
    p.add_argument("--steps", type=int, default=1384, help="control steps per group trial (1384 = 180 s)")
    p.add_argument("--out", default=None, help="write every stage under this directory (default: RUN_DIR)")
    p.add_argument("--no-progress", action="store_true")



def run(a) -> int:
    """Run the stages of ``jaxtransport reproduce`` (parsed flags ``a``)."""
    srcs = [d.rstrip("/") for d in a.run_dir]
    if len(srcs) > 1 and not a.out:
        raise ConfigError("pooling several run directories needs --out DIR")
    for d in srcs:
        if not os.path.isdir(d):
            raise ConfigError(f"{d} is not a directory")
    src = " + ".join(srcs)
    run = (a.out or srcs[0]).rstrip("/")  # where the champion and every stage go
    quiet = ["--no-progress"] if a.no_progress else []
    if not os.path.exists(os.path.join(run, "champion.json")):
        _run(["champion", *srcs, "--generations", a.generations, "--stride", str(a.stride), "--finalists",
              str(a.finalists), "--steps",
              str(a.steps), "--grid-finalists", str(a.grid_finalists), "--grid-finalist-trials",
              str(a.grid_finalist_trials), "--grid-rank", a.grid_rank, *(["--distinct"] if a.distinct else []),
              *quiet]
             + (["--out", run] if run != srcs[0] else []))
    fig2a, scal, beh = (os.path.join(run, n) for n in ("evaluation", "scalability", "behaviour"))
    if not os.path.exists(os.path.join(fig2a, "evaluation.json")):
        _run(["evaluate", run, "--trials", str(a.trials), "--steps", str(a.steps), "--out", fig2a, *quiet])
    if not os.path.exists(os.path.join(scal, "evaluation.json")):
        _run(["evaluate", run, "--trials", str(a.scalability_trials), "--groups", a.scalability, "--no-events",
              "--steps", str(a.steps), "--out", scal, *quiet])
    if not os.path.exists(os.path.join(beh, "behaviour.json")):
        _run(["behaviour", run, "--trials", str(a.behaviour_trials), "--grid-trials", str(a.grid_trials), "--out", beh,
              *quiet])
    champ = read_json(os.path.join(run, "champion.json"))
    where = f"{champ['run_dir']}, " if "run_dir" in champ else ""
    lines = [f"# Post-evaluation of {src}" + (f" (in {run})" if run != src else ""), "",
             f"Champion: {where}run {champ['run']}, generation {champ['generation']} of {champ['candidates']} "
             "candidates "
             f"(selection score {champ['score']:.3f}: {champ['successes']}/{champ['trials']} trials"
             f"{grid_round_text(champ)}).", "",
             *evolved_in(champ), "## Fig. 2a", "", *grid_table(fig2a), "", "## Scalability", "", *grid_table(scal), "",
             "## Fig. 2b and Table 1", "", *behaviour_table(beh), ""]
    atomic_write(os.path.join(run, "paper_summary.md"), "\n".join(lines).encode())
    print(f"wrote {run}/paper_summary.md")
    return 0

