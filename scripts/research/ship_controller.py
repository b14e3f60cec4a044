"""Ship a run's champion, or one re-tested genotype, as a controller of the
package (a maintainer's tool; about a second).

Copies RUN_DIR/champion.json (genotype, run, generation, selection score and
provenance: the run directory, its evolution config, the package version) to
``jaxtransport/data/NAME.json`` (``--name``, default ``paper``), adding the
Fig. 2a success rate per condition when --evaluation names an evaluation of
it. ``jaxtransport evaluate packaged:NAME`` then runs it on a fresh install
and ``jaxtransport champion --info NAME`` prints its card.

A name never changes genes: writing other genes over an existing controller
file is refused (exit 2); a new controller gets a new name, and the old one
is kept or retired in CHANGELOG.md.

    jaxtransport champion results/paper-r2-s0 --generations 1000-3000
    jaxtransport evaluate results/paper-r2-s0 --trials 100
    python scripts/research/ship_controller.py results/paper-r2-s0 --evaluation results/paper-r2-s0/evaluation \\
        --name NEW --purpose "what it is for"

``--genotype FILE`` ships one generation's best instead (a genotype .json
that ``retest_genotypes.py`` or ``export_genotype.py`` wrote) with every
Fig. 2a sample (--evaluation, repeated) and every Table 1 / Fig. 2b sample
(--behaviour, repeated) it was re-tested on, pooled per test; each must be a
result of that genotype (matched by the digest of its genes, older results by
the path of the file), in the world it was evolved in. The shipped file
states the digest of its genes and each sample's record of it
(``genotype_sha256``); loading it checks its genes against it:

    S=results/RUN/behaviour-screen-205-500
    python scripts/research/ship_controller.py --genotype $S/genotype-r1-g315.json --name NEW \\
        --evaluation $S/r1-g315-evaluation --evaluation $S/r1-g315-evaluation-seed1 \\
        --behaviour $S/r1-g315-seed1 --behaviour $S/r1-g315-seed2
"""

from __future__ import annotations

import argparse
import os
import sys

from jaxtransport.config import ConfigError
from jaxtransport.results import PACKAGED_CHAMPION, PACKAGED_CHAMPIONS, is_selected, ship_champion, ship_genotype


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", nargs="?", default=None,
                   help="run directory with a champion.json (`jaxtransport champion RUN_DIR`)")
    p.add_argument("--genotype", default=None, metavar="FILE",
                   help="ship this genotype .json (run, generation, provenance) instead of a run's champion")
    p.add_argument("--evaluation", action="append", default=[],
                   help="evaluation directory of it (Fig. 2a rates); with --genotype repeatable, one per sample")
    p.add_argument("--behaviour", action="append", default=[],
                   help="with --genotype: a `jaxtransport behaviour` directory of it (Table 1 / Fig. 2b); repeatable")
    p.add_argument("--note", default="", help="with --genotype: why it is shipped (kept in the file)")
    p.add_argument("--name", default="paper",
                   help="the controller's name: jaxtransport/data/NAME.json, SOURCE packaged:NAME (shipped now: "
                        f"{', '.join(PACKAGED_CHAMPIONS)}; an existing name must keep its genes)")
    p.add_argument("--purpose", default="", help="what the controller is for (the first line of its card)")
    p.add_argument("--out", default=None, help="where to write (default: the package's file for --name)")
    a = p.parse_args(argv)
    if (a.run_dir is None) == (a.genotype is None):
        p.error("name either RUN_DIR or --genotype FILE")
    if a.run_dir is not None and (len(a.evaluation) > 1 or a.behaviour or a.note):
        p.error("a run's champion takes one --evaluation and no --behaviour or --note (those are for --genotype)")
    if not a.name.replace("-", "").replace("_", "").isalnum():
        p.error(f"--name must be a plain name (letters, digits, - and _), got {a.name!r}")
    a.out = a.out or PACKAGED_CHAMPIONS.get(a.name, os.path.join(os.path.dirname(PACKAGED_CHAMPION), f"{a.name}.json"))
    try:
        if a.genotype:
            d = ship_genotype(a.genotype, a.evaluation, a.behaviour, a.out, a.note, a.purpose)
        else:
            d = ship_champion(a.run_dir, a.evaluation[0] if a.evaluation else None, a.out, a.purpose)
    except ConfigError as e:
        print(f"ship_controller: error: {e}", file=sys.stderr)
        return 2
    fig = d.get("fig2a_samples") or ([d["fig2a"]] if d.get("fig2a") else [])
    extra = (", Fig. 2a " + " / ".join(f"{f['successes']}" for f in fig) + f" of {fig[0]['of']} successful trials"
             if fig else "")
    what = f"selection score {d['score']:.3f}" if is_selected(d) else "re-tested"
    if "table1" in d:
        pooled = d["table1"]["pooled"]
        if "static" in pooled and "non-static" in pooled:
            extra += (f", first long face static {pooled['static']['first_long_side_mean']:.2f} / non-static "
                      f"{pooled['non-static']['first_long_side_mean']:.2f} over {pooled['static']['trials']} trials")
    print(f"shipped run {d['run']}, generation {d['generation']} of {d['provenance']['run_dir']} "
          f"({what}{extra}) -> {os.path.relpath(a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
