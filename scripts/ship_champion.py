"""Ship a run's champion with the package.

Copies RUN_DIR/champion.json (genotype, run, generation, selection score and
provenance: the run directory, its evolution config, the package version) to
``jaxtransport/data/champion.json`` (``--name best``: ``champion-best.json``),
adding the Fig. 2a success rate per condition when --evaluation names an
evaluation of it. On a fresh install, ``jaxtransport render``, ``evaluate``
and ``behaviour`` with no SOURCE then run on this champion (``--name best``:
with SOURCE ``packaged:best``).

    jaxtransport champion results/paper-r2-s0 --generations 200-1000
    jaxtransport evaluate results/paper-r2-s0 --trials 100
    python scripts/ship_champion.py results/paper-r2-s0 --evaluation results/paper-r2-s0/evaluation
"""

from __future__ import annotations

import argparse
import os
import sys

from jaxtransport.config import ConfigError
from jaxtransport.results import PACKAGED_CHAMPIONS, ship_champion


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", help="run directory with a champion.json (`jaxtransport champion RUN_DIR`)")
    p.add_argument("--evaluation", default=None, help="evaluation directory of that champion (Fig. 2a rates)")
    p.add_argument("--name", choices=sorted(PACKAGED_CHAMPIONS), default="paper",
                   help="which packaged champion to replace: paper (the default SOURCE) or best (packaged:best)")
    p.add_argument("--out", default=None, help="where to write (default: the package's champion --name)")
    a = p.parse_args(argv)
    a.out = a.out or PACKAGED_CHAMPIONS[a.name]
    try:
        d = ship_champion(a.run_dir, a.evaluation, a.out)
    except ConfigError as e:
        print(f"ship_champion: error: {e}", file=sys.stderr)
        return 2
    fig = d.get("fig2a")
    extra = f", Fig. 2a {fig['successes']}/{fig['of']} successful trials" if fig else ""
    print(f"shipped run {d['run']}, generation {d['generation']} of {d['provenance']['run_dir']} "
          f"(selection score {d['score']:.3f}{extra}) -> {os.path.relpath(a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
