"""A run's quality over generations, from a champion selection.

`jaxtransport champion` scores every candidate (the best genotype of each
selected generation of each run) on the same first-round trials, so its
champion_ranking.csv measures every generation alike. This script splits the
selected generations into blocks and prints, per run and block, the mean and
the best first-round successes: whether a run climbs, holds or declines.
A copy of an earlier candidate (a selection with ``--distinct`` evaluates
each genotype once; elitism repeats the best for generations) counts with its
first occurrence's score, as the generation's best it is; ``--distinct``
here counts each genotype once instead.

    jaxtransport champion results/X --generations 122-365 --stride 2 --distinct
    python scripts/research/ranking_blocks.py results/X --generations 122-365 --blocks 4
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys

from jaxtransport.cli.args import gen_range  # the FIRST-LAST parser of `jaxtransport champion --generations`


class InputError(ValueError):
    pass


def read_ranking(path: str) -> list[dict]:
    """The rows of a champion_ranking.csv (``path`` or ``path``/champion_ranking.csv)."""
    if os.path.isdir(path):
        path = os.path.join(path, "champion_ranking.csv")
    if not os.path.exists(path):
        raise InputError(f"{path} does not exist (run `jaxtransport champion` first)")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    need = {"run", "generation", "successes", "trials"}
    if not rows or not need <= set(rows[0]):
        raise InputError(f"{path} is not a champion ranking (needs columns {', '.join(sorted(need))})")
    return rows


def blocks(rows: list[dict], first: int | None = None, last: int | None = None, n: int = 4,
           distinct: bool = False) -> dict:
    """Per run (``run_dir:run`` for a pooled selection) and block of
    generations: ``{"blocks": [[lo, hi], ...], "trials": T, "runs": {run:
    [{"mean", "best", "candidates"} or None, ...]}}``. The range
    ``first``-``last`` (default: the ranking's own) is cut into ``n`` blocks
    of equal width (a generation g falls in block int((g - first) // width));
    ``distinct``: without the copies (rows with a ``same_as``)."""
    if distinct:
        rows = [r for r in rows if not r.get("same_as")]
    if n < 1:
        raise InputError(f"--blocks must be at least 1, got {n}")
    gens = [int(r["generation"]) for r in rows]
    first = min(gens) if first is None else first
    last = max(gens) if last is None else last
    if last < first:
        raise InputError(f"empty generation range {first}-{last}")
    width = (last - first + 1) / n
    trials = {int(r["trials"]) for r in rows}
    if len(trials) != 1:
        raise InputError(f"the candidates were scored on different trial counts ({sorted(trials)})")
    cells: dict[str, list[list[int]]] = {}
    for r, g in zip(rows, gens):
        if not first <= g <= last:
            continue
        run = f"{r['run_dir']}:{r['run']}" if r.get("run_dir") else r["run"]
        cells.setdefault(run, [[] for _ in range(n)])[min(int((g - first) // width), n - 1)].append(
            int(r["successes"]))
    if not cells:
        raise InputError(f"no candidate in generations {first}-{last}")
    bounds = [[first + round(b * width), first + round((b + 1) * width) - 1] for b in range(n)]
    runs = {run: [{"mean": sum(v) / len(v), "best": max(v), "candidates": len(v)} if v else None for v in cs]
            for run, cs in sorted(cells.items())}
    return {"blocks": bounds, "trials": trials.pop(), "runs": runs}


def table(result: dict) -> list[str]:
    """Markdown: one row per run, one column per block, "mean / best"."""
    heads = [f"{lo}-{hi}" for lo, hi in result["blocks"]]
    out = [f"| run | {' | '.join(heads)} |", "|---" * (len(heads) + 1) + "|"]
    for run, cs in result["runs"].items():
        out.append(f"| {run} | " + " | ".join("-" if c is None else f"{c['mean']:.1f} / {c['best']}" for c in cs)
                   + " |")
    out.append("")
    out.append(f"(first-round successes of {result['trials']} trials per candidate: mean / best per block)")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("ranking", help="a champion selection directory or its champion_ranking.csv")
    p.add_argument("--generations", type=gen_range, default=None,
                   help="FIRST-LAST: the range to cut into blocks (default: the ranking's own)")
    p.add_argument("--blocks", type=int, default=4, help="blocks of equal width (default 4)")
    p.add_argument("--distinct", action="store_true",
                   help="count each distinct genotype once (leave out the rows that are copies: same_as)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON line")
    a = p.parse_args(argv)
    try:
        first, last = a.generations or (None, None)
        result = blocks(read_ranking(a.ranking), first, last, a.blocks, a.distinct)
    except InputError as e:
        print(f"ranking_blocks: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(result) if a.json else "\n".join(table(result)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
