"""Table 1's contrast against transport, over every re-tested genotype.

``scripts/research/retest_genotypes.py`` re-tests chosen genotypes on fresh trials
(the single-robot tests with and without the backward optic flow, the Fig.
2a grid) and writes OUT/retest.json. This script gathers those files (given
as files, or found under given directories) and asks RESULTS.md's question
of all of them at once: has any genotype both halves of the bar,

* **Table 1**: at least ``--static-min`` repositioning events per static
  trial and at most ``--non-static-max`` per non-static trial (first long
  face, the paper's measure), and
* **transport**: at least ``--transport`` of its Fig. 2a trials successful
  (default 0.625: the 1000 of 1600 of RESULTS.md's bar)?

Writes OUT/trade.png (left: Fig. 2a success against non-static
repositioning, the bar's corner shaded, genotypes with the static half
filled; right: the non-static count with against without the backward
flow: points above the diagonal read "I am pushed back" from the optic
flow, the paper's cause), OUT/trade.md (one row per genotype, the best
transporters first) and OUT/trade.json (the settings and the rows), and
prints how many meet each half and both. One genotype re-tested under two
generation numbers (an elite kept through several generations: the same
retest.json, the same run, every measured number equal bit for bit) is one
row, with both generations listed.

    python scripts/research/trade_front.py results/ --out results/trade-front
"""

from __future__ import annotations

import argparse
import os
import sys

#: the re-test file of scripts/research/retest_genotypes.py
RETEST = "retest.json"
#: what a genotype of a retest.json must hold for this script
NEEDED = ("run", "generation", "static", "non-static", "static_no_backward_flow", "non-static_no_backward_flow",
          "fig2a_successes", "fig2a_trials")


def find(paths: list[str]) -> list[str]:
    """retest.json files: each path itself, or those under it (sorted)."""
    out = []
    for p in paths:
        if os.path.isdir(p):
            out += sorted(os.path.join(d, RETEST) for d, _, files in os.walk(p) if RETEST in files)
        elif os.path.isfile(p):
            out.append(p)
        else:
            raise FileNotFoundError(f"{p} does not exist")
    return sorted(dict.fromkeys(os.path.normpath(f) for f in out))


def rows_of(path: str, data, static_min: float, non_static_max: float, transport: float) -> list[dict]:
    """The genotypes of one retest.json with the bar's halves evaluated."""
    from jaxtransport.config import ConfigError

    if not isinstance(data, dict) or not isinstance(data.get("genotypes"), list):
        raise ConfigError(f"{path} is not a retest.json of scripts/research/retest_genotypes.py (no genotypes list)")
    rows = []
    for g in data["genotypes"]:
        missing = [k for k in NEEDED if not isinstance(g, dict) or k not in g]
        if missing:
            raise ConfigError(f"{path}: a genotype lacks {', '.join(missing)}")
        success = g["fig2a_successes"] / g["fig2a_trials"]
        table1 = g["static"] >= static_min and g["non-static"] <= non_static_max
        moves = success >= transport
        rows.append({"source": os.path.dirname(path), "run_dir": data.get("run_dir"), "run": g["run"],
                     "generation": g["generation"], "static": g["static"], "non-static": g["non-static"],
                     "static_no_backward_flow": g["static_no_backward_flow"],
                     "non-static_no_backward_flow": g["non-static_no_backward_flow"],
                     "fig2a_successes": g["fig2a_successes"], "fig2a_trials": g["fig2a_trials"],
                     "fig2a_success": success, "table1": bool(table1), "transport": bool(moves),
                     "both": bool(table1 and moves)})
    return rows


def merge_repeats(rows: list[dict]) -> list[dict]:
    """One row per genotype: rows of the same re-test and run whose measured
    numbers (every key of NEEDED but the generation) are all equal are one
    genotype re-tested twice (the re-tests use the same trials, so the same
    genotype gives the same bits); the first is kept, with ``generations``
    listing them all."""
    out, seen = [], {}
    measured = [k for k in NEEDED if k not in ("run", "generation")]
    for r in rows:
        key = (r["source"], r["run"]) + tuple(r[k] for k in measured)
        if key in seen:
            seen[key]["generations"].append(r["generation"])
        else:
            seen[key] = {**r, "generations": [r["generation"]]}
            out.append(seen[key])
    return out


def table(rows: list[dict]) -> list[str]:
    out = ["| re-test | run | generation | static | non-static | non-static without the backward flow | "
           "Fig. 2a | Table 1 half | transport half |", "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (-r["fig2a_success"], r["source"], r["run"], r["generation"])):
        gens = " = ".join(str(g) for g in r["generations"])
        out.append(f"| `{r['source']}` | {r['run']} | {gens} | {r['static']:.2f} | {r['non-static']:.2f} | "
                   f"{r['non-static_no_backward_flow']:.2f} | {r['fig2a_successes']}/{r['fig2a_trials']} | "
                   f"{'yes' if r['table1'] else 'no'} | {'yes' if r['transport'] else 'no'} |")
    return out


def _plot(path: str, rows: list[dict], s: dict) -> None:
    from jaxtransport.viz.plots import pyplot, save_figure

    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
    sources = sorted({r["source"] for r in rows})
    ymax = max([1.0] + [r["non-static"] for r in rows])
    ax.fill_between([100 * s["transport"], 100], -0.05, s["non_static_max"], color="C2", alpha=0.15,
                    label=f"the bar (static >= {s['static_min']:g} too)")
    for k, src in enumerate(sources):
        rs = [r for r in rows if r["source"] == src]
        label = os.path.join(*src.split(os.sep)[-2:])  # run directory / re-test directory
        # ten colours, then a new marker: more than ten re-tests stay apart in the legend
        style = {"color": f"C{k % 10}", "marker": "osD^v"[k // 10 % 5]}
        for filled in (True, False):
            sel = [r for r in rs if (r["static"] >= s["static_min"]) == filled]
            if not sel:
                continue
            ax.scatter([100 * r["fig2a_success"] for r in sel], [r["non-static"] for r in sel], s=40, **style,
                       facecolors=None if filled else "none", label=label)
            label = None  # one legend entry per re-test, filled or not
            bx.scatter([r["non-static"] for r in sel], [r["non-static_no_backward_flow"] for r in sel], s=40,
                       **style, facecolors=None if filled else "none")
    ax.set_xlim(-2, 102)
    ax.set_ylim(-0.05, ymax * 1.1)
    ax.set_xlabel("Fig. 2a success, % of the re-test's grid trials")
    ax.set_ylabel("non-static repositioning (first long face, per trial)")
    ax.set_title(f"{len(rows)} re-tested genotypes; filled: static >= {s['static_min']:g}", fontsize=9)
    ax.grid(alpha=0.3)
    top = max([1.0] + [max(r["non-static"], r["non-static_no_backward_flow"]) for r in rows]) * 1.1
    bx.plot([0, top], [0, top], color="0.5", lw=0.8)
    bx.set_xlim(-0.05, top)
    bx.set_ylim(-0.05, top)
    bx.set_xlabel("non-static repositioning")
    bx.set_ylabel("the same, backward optic flow zeroed")
    bx.set_title("above the diagonal: the optic flow keeps it at a pushed-back object", fontsize=9)
    bx.grid(alpha=0.3)
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=2, frameon=False)
    save_figure(fig, path)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="+", help="retest.json files, or directories to search for them")
    p.add_argument("--out", required=True, help="output directory (trade.png, trade.md, trade.json)")
    p.add_argument("--static-min", type=float, default=1.0, help="Table 1 half: static events per trial (default 1)")
    p.add_argument("--non-static-max", type=float, default=0.2,
                   help="Table 1 half: at most this many non-static events per trial (default 0.2)")
    p.add_argument("--transport", type=float, default=0.625,
                   help="transport half: share of Fig. 2a trials successful (default 0.625: 1000 of 1600)")
    p.add_argument("--overwrite", action="store_true", help="replace a finished result in --out")
    a = p.parse_args(argv)

    from jaxtransport.config import ConfigError
    from jaxtransport.files import atomic_write, prepare_out, read_json, write_json

    s = {"static_min": a.static_min, "non_static_max": a.non_static_max, "transport": a.transport}
    try:
        if not 0 <= a.transport <= 1:
            raise ConfigError(f"--transport is a share of trials in [0, 1], got {a.transport}")
        if a.static_min < 0 or a.non_static_max < 0:
            raise ConfigError("--static-min and --non-static-max are event counts per trial, >= 0")
        files = find(a.paths)
        if not files:
            raise ConfigError(f"no {RETEST} under {', '.join(a.paths)} (scripts/research/retest_genotypes.py writes them)")
        rows = []
        for f in files:
            rows += rows_of(f, read_json(f), a.static_min, a.non_static_max, a.transport)
        if not rows:
            raise ConfigError(f"the {len(files)} {RETEST} files hold no genotypes")
        n_retested = len(rows)
        rows = merge_repeats(rows)
        prepare_out(a.out, "trade.json", a.overwrite)
    except (ConfigError, OSError) as e:
        print(f"trade_front: error: {e}", file=sys.stderr)
        return 2

    _plot(os.path.join(a.out, "trade.png"), rows, s)
    repeats = f" ({n_retested} re-tested rows: a genotype under several generations is one)" \
        if n_retested > len(rows) else ""
    title = (f"# Table 1 against transport: {len(rows)} re-tested genotypes{repeats} from {len(files)} re-tests\n\n"
             f"Bar: static >= {a.static_min:g} and non-static <= {a.non_static_max:g} events per trial on the "
             f"first long face (Table 1 half); Fig. 2a success >= {100 * a.transport:g} % (transport half).\n\n")
    atomic_write(os.path.join(a.out, "trade.md"), (title + "\n".join(table(rows)) + "\n").encode())
    write_json(os.path.join(a.out, "trade.json"), {**s, "files": files, "rows": rows})
    both = [r for r in rows if r["both"]]
    print(f"{len(rows)} genotypes{repeats} from {len(files)} re-tests: Table 1 half {sum(r['table1'] for r in rows)}, "
          f"transport half {sum(r['transport'] for r in rows)}, both {len(both)}")
    for r in both:
        print(f"  both: {r['source']} run {r['run']} generation {r['generation']}: static {r['static']:.2f}, "
              f"non-static {r['non-static']:.2f}, Fig. 2a {r['fig2a_successes']}/{r['fig2a_trials']}")
    print(f"wrote {a.out}/: trade.png trade.md trade.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
