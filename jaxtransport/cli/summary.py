"""``jaxtransport summary``: tabulate run directories (best fitness, f2, when
transport emerged), per run or per block of generations."""

from __future__ import annotations


from jaxtransport.config import ConfigError
from jaxtransport.cli.args import json_lines, or_na


def add(sub) -> None:
    """The ``summary`` command's parser."""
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
    m.set_defaults(func=run)


def run(a) -> int:
    from jaxtransport.io.summaries import run_summary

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
        return json_lines(summaries)
    f = or_na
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
    from jaxtransport.io.summaries import run_blocks

    if a.blocks < 1:
        raise ConfigError(f"--blocks must be >= 1 generation, got {a.blocks}")
    if a.start is not None and a.start < 0:
        raise ConfigError(f"--from must be >= 0, got {a.start}")
    tables = [run_blocks(d, a.blocks, a.start or 0, a.at) for d in a.run_dir]  # every directory checked first
    if a.json:
        return json_lines(tables)

    def f(x, fmt="{:.2f}"):
        return or_na(x, fmt)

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
