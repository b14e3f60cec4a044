"""Re-test chosen best-of-generation genotypes of a run on fresh trials.

The re-test the behaviour screens' rule 3 prescribes (RESULTS.md), for each
RUN:GENERATION given: export that genotype (``scripts/research/export_genotype.py``),
run the single-robot tests (Fig. 2b, Table 1) with ``--trials`` trials per
test on ``--seed``, again with the backward optic flow zeroed (does the
static / non-static contrast come from the pushed-back signal?), and the
Fig. 2a grid with ``--grid-trials`` per condition; then write OUT/retest.md
(one table row per genotype, the columns RESULTS.md quotes) and
OUT/retest.json. Every stage is the ``jaxtransport`` command of the same name,
in the run's world and with its sensors; a stage whose output exists is
reused, so an interrupted re-test continues where it stopped.

    python scripts/research/retest_genotypes.py results/mixed46-mu05-worst75-t24-from-r2s0g600 \\
        --genotypes 0:480,0:520 --out results/mixed46-mu05-worst75-t24-from-r2s0g600/behaviour-screen-350-800

Outputs per genotype (R run, G generation, S seed): genotype-rR-gG.json,
rR-gG-seedS/, rR-gG-seedS-no-backward-flow/, rR-gG-evaluation/.
"""

from __future__ import annotations

import argparse
import os
import sys

from jaxtransport.config import ConfigError

#: the tests of the table, in the paper's order (Fig. 2b, then Table 1)
TESTS = ("H", "L", "R", "static", "non-static")


def parse_genotypes(text: str) -> list[tuple[int, int]]:
    """``"0:480,1:520"`` -> [(0, 480), (1, 520)] (run, generation)."""
    out = []
    for item in text.split(","):
        run, sep, gen = item.strip().partition(":")
        if not sep or not run.isdigit() or not gen.isdigit():
            raise ConfigError(f"--genotypes takes RUN:GENERATION,... (e.g. 0:480,1:520), got {item.strip()!r}")
        out.append((int(run), int(gen)))
    if len(set(out)) != len(out):
        raise ConfigError(f"--genotypes names a genotype twice: {text}")
    return out


def _first_long(summary: list[dict]) -> dict:
    return {r["test"]: r for r in summary}


def row(run: int, gen: int, tests: dict, no_backward: dict, grid: tuple[int, int, int]) -> dict:
    """One genotype's re-test: first-long-face repositioning per test, the
    trials without one, the same without the backward flow, the grid."""
    k, n, met, conditions = grid
    d = {"run": run, "generation": gen}
    for t in TESTS:
        d[t] = tests[t]["first_long_side_mean"]
        d[f"{t}_none"] = tests[t]["trials_none_on_first_long_side"]
        d[f"{t}_trials"] = tests[t]["trials"]
    d["static_no_backward_flow"] = no_backward["static"]["first_long_side_mean"]
    d["non-static_no_backward_flow"] = no_backward["non-static"]["first_long_side_mean"]
    d.update(fig2a_successes=k, fig2a_trials=n, fig2a_conditions_80=met, fig2a_conditions=conditions)
    return d


def table(rows: list[dict], run_dir: str) -> list[str]:
    out = ["| genotype (first long face, per trial) | H | L | R | static | non-static | "
           "without the backward flow: static / non-static | Fig. 2a |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {run_dir}, run {r['run']}, generation {r['generation']} | {r['H']:.2f} | {r['L']:.2f} | "
                   f"{r['R']:.2f} | {r['static']:.2f} ({r['static_trials'] - r['static_none']} of "
                   f"{r['static_trials']} trials with one) | {r['non-static']:.2f} ({r['non-static_none']} of "
                   f"{r['non-static_trials']} with none) | {r['static_no_backward_flow']:.2f} / "
                   f"{r['non-static_no_backward_flow']:.2f} | {r['fig2a_successes']}/{r['fig2a_trials']}, "
                   f"{r['fig2a_conditions_80']} of {r['fig2a_conditions']} |")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="run directory (its best genotypes, stats.csv and config.json)")
    p.add_argument("--genotypes", required=True, help="RUN:GENERATION,... e.g. 0:480,0:520")
    p.add_argument("--out", required=True, help="directory for every stage's output (e.g. the screen's)")
    p.add_argument("--trials", type=int, default=50, help="trials per single-robot test (default 50)")
    p.add_argument("--seed", type=int, default=1, help="seed of the single-robot tests (default 1: fresh trials)")
    p.add_argument("--grid-trials", type=int, default=100, help="Fig. 2a trials per condition (default 100)")
    p.add_argument("--grid-groups", default="3,4,5,6", help="group sizes of the grid, e.g. 3,4 or 3-6 (default 3-6)")
    p.add_argument("--steps", type=int, default=1384, help="control steps per grid trial (1384 = 180 s)")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)

    import jaxtransport

    jaxtransport.configure_cpu()
    from jaxtransport.analysis import behaviour
    from jaxtransport.analysis.grid import total
    from jaxtransport.cli.args import int_list
    from jaxtransport.cli import main as cli
    from jaxtransport.files import atomic_write, check_settings, read_json, write_json
    from jaxtransport.io.evaluation import load_evaluation
    from jaxtransport.io.sources import export_genotype

    def stage(args: list[str]) -> None:
        print("$ jaxtransport " + " ".join(args), flush=True)
        rc = cli(args)
        if rc != 0:
            raise SystemExit(rc)
        jaxtransport.release_compiled()  # as jaxtransport reproduce: each stage's programs dropped after it

    created = not os.path.exists(a.out)
    try:
        genotypes = parse_genotypes(a.genotypes)
        groups = int_list(a.grid_groups)
        if a.trials < 1 or a.grid_trials < 1 or a.steps < 1:
            raise ConfigError("--trials, --grid-trials and --steps must be >= 1")
        settings = {"run_dir": os.path.normpath(a.run_dir), "trials": a.trials, "seed": a.seed,
                    "grid_trials": a.grid_trials, "grid_groups": list(groups), "steps": a.steps}
        summary = os.path.join(a.out, "retest.json")
        earlier = read_json(summary) if os.path.exists(summary) else None
        if earlier is not None:
            check_settings(earlier, settings, f"the re-test in {a.out}", "choose another --out")
        os.makedirs(a.out, exist_ok=True)
        for r, g in genotypes:  # every export first: a bad RUN:GENERATION fails before any test runs
            path = os.path.join(a.out, f"genotype-r{r}-g{g}.json")
            if not os.path.exists(path):
                export_genotype(a.run_dir, r, g, path)
    except (ConfigError, OSError, ValueError) as e:
        if created and os.path.isdir(a.out) and not os.listdir(a.out):
            os.rmdir(a.out)  # made here for the exports, nothing written
        print(f"retest_genotypes: error: {e}", file=sys.stderr)
        return 2
    quiet = ["--no-progress"] if a.no_progress else []
    rows = []
    for r, g in genotypes:
        src = os.path.join(a.out, f"genotype-r{r}-g{g}.json")
        base = os.path.join(a.out, f"r{r}-g{g}")
        tests, noback, ev = f"{base}-seed{a.seed}", f"{base}-seed{a.seed}-no-backward-flow", f"{base}-evaluation"
        common = ["--trials", str(a.trials), "--seed", str(a.seed), "--grid-trials", "0", *quiet]
        if not os.path.exists(os.path.join(tests, "behaviour.json")):
            stage(["behaviour", src, *common, "--out", tests])
        if not os.path.exists(os.path.join(noback, "behaviour.json")):
            stage(["behaviour", src, *common, "--disable-sensor", "optic_flow_backward", "--out", noback])
        if not os.path.exists(os.path.join(ev, "evaluation.json")):
            stage(["evaluate", src, "--trials", str(a.grid_trials), "--groups", a.grid_groups, "--steps",
                   str(a.steps), "--out", ev, *quiet])
        saved = [read_json(os.path.join(d, "behaviour.json")) for d in (tests, noback)]
        meta, results = load_evaluation(ev)
        # a stage reused from an interrupted re-test with other settings would mix samples
        if any(b.get("trials") != a.trials for b in saved) or meta.get("trials") != a.grid_trials:
            print(f"retest_genotypes: error: {base}-*: saved with other --trials / --grid-trials than asked; "
                  "choose another --out", file=sys.stderr)
            return 2
        with_flow, without = (_first_long(behaviour.summarize(b["tests"])) for b in saved)
        overall = total(results)
        rows.append(row(r, g, with_flow, without,
                        (overall.successes, overall.trials, overall.at_target, overall.conditions)))
    # a re-test of more genotypes into the same directory adds to the earlier rows
    done = {(r["run"], r["generation"]) for r in rows}
    rows = [r for r in (earlier or {}).get("genotypes", []) if (r["run"], r["generation"]) not in done] + rows
    run_dir = settings["run_dir"]
    lines = [f"# Re-test of {run_dir}: {a.trials} trials per test, seed {a.seed}; Fig. 2a {a.grid_trials} per "
             "condition", "", *table(rows, run_dir), "",
             "Repositioning events on the first long face touched, per trial (the Table 1 measure); "
             "'without the backward flow': the same tests with that input zeroed.", ""]
    atomic_write(os.path.join(a.out, "retest.md"), "\n".join(lines).encode())
    write_json(summary, {**settings, "genotypes": rows})
    print("\n".join(lines))
    print(f"wrote {a.out}/retest.md, retest.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
