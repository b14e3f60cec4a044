"""The single-robot tests (Fig. 2b, Table 1) over a run's generations.

`jaxtransport behaviour` tests one genotype; this script runs the same tests
(``jaxtransport.analysis.behaviour.single_robot_tests``) on the best genotype
of every ``--stride``-th generation of each run, in the world and with the
sensors the run was evolved with, and tabulates per generation: the
repositioning events per trial on the first long face for H, L, R (Fig. 2b)
and for the static and non-static object (Table 1), the time to the other
long face, and the head-on share of the contact time (``events.head_on``:
pushing into a face, as the paper's robots do, against touching the object
while driving along it). It answers whether the paper's persistence
(repositioning at an object that does not move, leaving one that moves
back) ever appears in a lineage, and when.

Two patterns are flagged per genotype (C: thresholds of this script, named
in screen.json): **Fig. 2b order**, H's first-long-face count above both
L's and R's by at least ``--margin`` events per trial; **Table 1 pattern**,
at least 1 event per static trial and at most ``--none`` per non-static
trial, on the first long face.

With ``--grid-trials N`` each screened genotype also runs the Fig. 2a grid
(16 conditions, or those of ``--grid-groups``, N trials each, in the run's world; ``fig2a_success`` the
share of those trials that succeed, ``fig2a_conditions_80`` the conditions
at >= 80 %), and transport.png plots the Table 1 contrast (static minus
non-static events on the first long face) against that success: whether
any genotype both transports and shows the paper's persistence.

Writes screen.csv (one row per run and generation), screen.json (the
settings and the rows) and screen.png (the counts and the head-on share over
generations), and prints a summary. A long screen is resumable: each
genotype's row goes into ``--out``/screen-partial.json as it is done, and the
same command run again skips the genotypes already there (its rows are those
of a screen run in one go: each genotype's tests depend only on it and the
settings); other settings are refused, and the file is removed once
screen.json is written.

    python scripts/research/behaviour_screen.py results/mixed46-mu035-worst75-t48-from-t24 --generations 0-149 \\
        --stride 5 --trials 10 --out results/mixed46-mu035-worst75-t48-from-t24/behaviour-screen
    python scripts/research/behaviour_screen.py results/mixed46-worst75-t24-from-r2s0g600 --generations 500-899 \\
        --trials 10 --grid-trials 5 --out results/mixed46-worst75-t24-from-r2s0g600/behaviour-screen-500-899
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from jaxtransport.cli.args import gen_range, int_list  # the parsers of `jaxtransport champion --generations`, `--groups`
from jaxtransport.config import COUNTER_RULES  # the choices of `jaxtransport behaviour --hand`

TESTS = ("L", "H", "R", "static", "non-static")
#: the rows of a screen in progress (see the module docstring)
PARTIAL = "screen-partial.json"
#: CSV columns per test: summary field -> column suffix
FIELDS = {"first_long_side_mean": "first_long", "repositioning_mean": "all_faces", "head_on_share": "head_on",
          "contact_s_mean": "contact_s", "time_to_other_side_s": "to_other_side_s"}


def flags(row: dict, margin: float, none: float) -> tuple[bool, bool]:
    """(Fig. 2b order, Table 1 pattern) of one genotype's summary ``row``
    (the columns of screen.csv: ``H_first_long`` ...)."""
    fig2b = row["H_first_long"] >= max(row["L_first_long"], row["R_first_long"]) + margin
    table1 = row["static_first_long"] >= 1.0 and row["non-static_first_long"] <= none
    return bool(fig2b), bool(table1)


def screen_row(run_dir: str, run: int, gen: int, fitness: float, summary: list[dict]) -> dict:
    """One CSV row from ``behaviour.summarize`` output."""
    row = {"run_dir": run_dir, "run": run, "generation": gen, "best_fitness": fitness}
    by_test = {r["test"]: r for r in summary}
    for t in TESTS:
        for field, suffix in FIELDS.items():
            v = by_test[t][field]
            row[f"{t}_{suffix}"] = float("nan") if v is None else float(v)
    return row


def _plot(path: str, rows: list[dict], title: str) -> None:
    from jaxtransport.viz.plots import pyplot, save_figure

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    keys = sorted({(r["run_dir"], r["run"]) for r in rows})
    styles = ["-", "--", ":", "-."]
    for k, key in enumerate(keys):
        rs = [r for r in rows if (r["run_dir"], r["run"]) == key]
        g = [r["generation"] for r in rs]
        ls = styles[k % len(styles)]
        label = f"run {key[1]}" if len({d for d, _ in keys}) == 1 else \
            f"{os.path.basename(os.path.normpath(key[0]))} run {key[1]}"
        for t, c in zip(("H", "L", "R"), ("C3", "C0", "C2")):
            axes[0].plot(g, [r[f"{t}_first_long"] for r in rs], ls, color=c, label=f"{t}, {label}")
        for t, c in zip(("static", "non-static"), ("C3", "C1")):
            axes[1].plot(g, [r[f"{t}_first_long"] for r in rs], ls, color=c, label=f"{t}, {label}")
        for t, c in zip(("H", "static", "non-static"), ("C3", "C4", "C1")):
            axes[2].plot(g, [100 * r[f"{t}_head_on"] for r in rs], ls, color=c, label=f"{t}, {label}")
    axes[0].set_title("Fig. 2b: repositioning on the first long face")
    axes[1].set_title("Table 1: static vs non-static, first long face")
    axes[2].set_title("head-on share of the contact time")
    for ax, yl in zip(axes, ("events per trial", "events per trial", "%")):
        ax.set_xlabel("generation")
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[2].set_ylim(0, 100)
    if title:
        fig.suptitle(title)
    save_figure(fig, path)
    plt.close(fig)


def _plot_transport(path: str, rows: list[dict], title: str) -> None:
    """Table 1 contrast (static - non-static, first long face) against the
    Fig. 2a success of each screened genotype; the Table 1 hits ringed."""
    from jaxtransport.viz.plots import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    keys = sorted({(r["run_dir"], r["run"]) for r in rows})
    for k, key in enumerate(keys):
        rs = [r for r in rows if (r["run_dir"], r["run"]) == key]
        label = f"run {key[1]}" if len({d for d, _ in keys}) == 1 else \
            f"{os.path.basename(os.path.normpath(key[0]))} run {key[1]}"
        x = [100 * r["fig2a_success"] for r in rs]
        y = [r["static_first_long"] - r["non-static_first_long"] for r in rs]
        ax.scatter(x, y, s=18, color=f"C{k}", alpha=0.7, label=label)
        hit = [i for i, r in enumerate(rs) if r["table1_pattern"]]
        ax.scatter([x[i] for i in hit], [y[i] for i in hit], s=90, facecolors="none", edgecolors="k",
                   label="Table 1 pattern" if k == 0 else None)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.axvline(80, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("Fig. 2a success, % of the screen's grid trials")
    ax.set_ylabel("static - non-static repositioning\n(first long face, events per trial)")
    ax.set_xlim(-2, 102)
    lo, hi = ax.get_ylim()
    ax.set_ylim(min(lo, -0.5), max(hi, 1.5))  # the pattern's contrast (>= 0.8) always on the scale
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    save_figure(fig, path)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", nargs="+", help="run directories (evolve --out)")
    p.add_argument("--generations", type=gen_range, default=None,
                   help="FIRST-LAST generations (default: all that were run)")
    p.add_argument("--stride", type=int, default=10, help="every STRIDE-th generation of the range (default 10)")
    p.add_argument("--runs", default=None, help="comma-separated run indices (default: all)")
    p.add_argument("--trials", type=int, default=10, help="trials per single-robot test (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hand", choices=COUNTER_RULES, default="pushing",
                   help="the non-static test's hand rule (as `jaxtransport behaviour --hand`)")
    p.add_argument("--margin", type=float, default=0.5,
                   help="Fig. 2b order: H above L and R by at least this many events per trial (default 0.5)")
    p.add_argument("--none", type=float, default=0.2,
                   help="Table 1 pattern: at most this many non-static events per trial (default 0.2)")
    p.add_argument("--grid-trials", type=int, default=0,
                   help="also run the Fig. 2a grid with this many trials per condition per genotype "
                        "(default 0: no grid; writes transport.png)")
    p.add_argument("--grid-groups", type=int_list, default=(3, 4, 5, 6),
                   help="the grid's group sizes (default 3,4,5,6: the 16 conditions of Fig. 2a)")
    p.add_argument("--out", required=True, help="directory for screen.csv, screen.json, screen.png")
    p.add_argument("--overwrite", action="store_true", help="replace a screen already in --out")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)

    import jaxtransport

    jaxtransport.configure_cpu()
    from jaxtransport.analysis import behaviour
    from jaxtransport.analysis.grid import evaluate_grid, total
    from jaxtransport.config import ConfigError
    from jaxtransport.files import check_settings, prepare_out, read_json, write_csv, write_json
    from jaxtransport.io.sources import load_run_history, run_disabled_sensors, run_policy, run_world
    from jaxtransport.sensors import sensor_mask

    try:
        if a.stride < 1 or a.trials < 1:
            raise ConfigError("--stride and --trials must be >= 1")
        if a.grid_trials < 0:
            raise ConfigError(f"--grid-trials must be >= 0, got {a.grid_trials}")
        if a.grid_trials:
            from jaxtransport.analysis.grid import fig2a_conditions

            n_conditions = len(fig2a_conditions(a.grid_groups))  # checks the group sizes
        runs_arg = None if a.runs is None else [int(x) for x in a.runs.split(",")]
        plan = []  # (run_dir, run, generation, genotype, fitness, mask, world, policy)
        for d in a.run_dir:
            best, stats = load_run_history(d)
            n_runs, n_gen = best.shape[:2]
            first, last = a.generations or (0, n_gen - 1)
            if not 0 <= first <= last < n_gen:
                raise ConfigError(f"--generations {first}-{last} is outside {d}'s 0-{n_gen - 1}")
            runs = range(n_runs) if runs_arg is None else runs_arg
            if any(not 0 <= r < n_runs for r in runs):
                raise ConfigError(f"--runs {a.runs}: {d} has runs 0-{n_runs - 1}")
            disabled = run_disabled_sensors(d)
            mask = sensor_mask(disabled) if disabled else None
            world = run_world(d)
            policy = run_policy(d)  # the controller the run evolved (a CTRNN, or another policy's genes)
            for r in runs:
                for g in range(first, last + 1, a.stride):
                    plan.append((d, r, g, best[r, g], float(stats[r, g, 0]), mask, world, policy))
        settings = {"run_dirs": a.run_dir, "generations": list(a.generations) if a.generations else None,
                    "stride": a.stride, "runs": runs_arg, "trials": a.trials, "grid_trials": a.grid_trials,
                    "grid_groups": list(a.grid_groups),
                    "seed": a.seed, "hand": a.hand,
                    "margin": a.margin, "none": a.none, "jaxtransport": jaxtransport.__version__}
        prepare_out(a.out, "screen.json", a.overwrite)
        partial = os.path.join(a.out, PARTIAL)
        done = {}  # (run_dir, run, generation) -> row, from an interrupted screen with these settings
        if os.path.exists(partial) and not a.overwrite:
            kept = read_json(partial)
            check_settings(kept.get("settings") if isinstance(kept, dict) else None, settings,
                           f"the interrupted screen {partial}",
                           "run it with those, pass --overwrite or another --out")
            rows_kept = kept.get("rows")
            if not isinstance(rows_kept, list) or not all(
                    isinstance(row, dict) and {"run_dir", "run", "generation"} <= row.keys() for row in rows_kept):
                raise ConfigError(f"the interrupted screen {partial} has no readable rows (run_dir, run, "
                                  "generation each); pass --overwrite or another --out")
            done = {(row["run_dir"], row["run"], row["generation"]): row for row in rows_kept}
    except (ConfigError, OSError, ValueError) as e:
        print(f"behaviour_screen: error: {e}", file=sys.stderr)
        return 2

    bar = None
    if not a.no_progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(plan), unit="genotype", dynamic_ncols=True)
    rows = []
    for d, r, g, genotype, fit, mask, world, policy in plan:
        if (d, r, g) in done:
            rows.append(done[(d, r, g)])
            if bar:
                bar.update(1)
            continue
        tests = behaviour.single_robot_tests(genotype, trials=a.trials, seed=a.seed, policy=policy, mask=mask,
                                             world=world, hand=a.hand)
        row = screen_row(d, r, g, fit, behaviour.summarize(tests))
        row["fig2b_order"], row["table1_pattern"] = flags(row, a.margin, a.none)
        if a.grid_trials:
            grid = evaluate_grid(genotype, groups=a.grid_groups, trials=a.grid_trials, seed=a.seed,
                                 record_events=False, policy=policy, mask=mask, world=world)
            overall = total(grid)
            row["fig2a_success"], row["fig2a_conditions_80"] = overall.rate, overall.at_target
        rows.append(row)
        write_json(partial, {"settings": settings, "rows": rows})  # atomic: an interruption keeps the rows so far
        if bar:
            bar.update(1)
    if bar:
        bar.close()

    header = list(rows[0])
    write_csv(os.path.join(a.out, "screen.csv"), header, [[row[k] for k in header] for row in rows])
    _plot(os.path.join(a.out, "screen.png"), rows,
          f"single-robot tests over generations ({a.trials} trials each, hand: {a.hand})")
    if a.grid_trials:
        _plot_transport(os.path.join(a.out, "transport.png"), rows,
                        f"transport and persistence ({a.trials} trials per test, {a.grid_trials} per grid condition)")
    command = " ".join(["python", "scripts/research/behaviour_screen.py"] + list(argv if argv is not None else sys.argv[1:]))
    write_json(os.path.join(a.out, "screen.json"), {**settings, "command": command, "rows": rows})
    if os.path.exists(partial):
        os.remove(partial)

    n2b = sum(row["fig2b_order"] for row in rows)
    n1 = sum(row["table1_pattern"] for row in rows)
    print(f"{len(rows)} genotypes, {a.trials} trials per test, hand: {a.hand}")
    print(f"Fig. 2b order (H >= max(L, R) + {a.margin:g} on the first long face): {n2b}")
    print(f"Table 1 pattern (static >= 1, non-static <= {a.none:g} on the first long face): {n1}")
    print("first long face, events per trial (means over the screened genotypes):")
    for t in TESTS:
        v = np.array([row[f"{t}_first_long"] for row in rows])
        h = np.array([np.nan if row[f"{t}_head_on"] is None else row[f"{t}_head_on"] for row in rows], float)
        h = h[~np.isnan(h)]  # nan or None: no contact in that test to be head-on
        head_on = f"{100 * h.mean():.0f} %" if h.size else "no events"
        print(f"  {t:<11} {v.mean():.2f} (range {v.min():.2f}-{v.max():.2f}); head-on {head_on}")
    if a.grid_trials:
        v = np.array([row["fig2a_success"] for row in rows])
        best = rows[int(np.argmax(v))]
        print(f"Fig. 2a success ({a.grid_trials} trials per condition): mean {100 * v.mean():.1f} %, best "
              f"{100 * v.max():.1f} % (run {best['run']} generation {best['generation']}, "
              f"{best['fig2a_conditions_80']} of {n_conditions} conditions at >= 80 %)")
    hits = [row for row in rows if row["table1_pattern"]]
    for row in hits[:10]:
        grid = f", Fig. 2a {100 * row['fig2a_success']:.0f} %" if a.grid_trials else ""
        print(f"  Table 1 pattern: {row['run_dir']} run {row['run']} generation {row['generation']}: static "
              f"{row['static_first_long']:.2f}, non-static {row['non-static_first_long']:.2f}{grid}")
    print(f"wrote {a.out}/: screen.csv screen.json screen.png" + (" transport.png" if a.grid_trials else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
