"""Write one best-of-generation genotype of a run directory to a genotype file.

The file (.json: genotype, run, generation, fitness, provenance) is a SOURCE
for every command (``jaxtransport behaviour FILE``, ``evaluate``, ``render``)
and a start for ``jaxtransport evolve --init-from FILE``: every run then begins
with this genotype and mutants of it, a lineage continued where the run kept
no populations (``--keep-every``).

    python scripts/research/export_genotype.py results/paper-r2-s0 --run 0 --generation 600 \\
        --out results/paper-r2-s0/genotype-r0-g600.json
    jaxtransport evolve --init-from results/paper-r2-s0/genotype-r0-g600.json ...
"""

from __future__ import annotations

import argparse
import os
import sys

from jaxtransport.config import ConfigError
from jaxtransport.io.sources import export_genotype


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", help="run directory (its best genotypes and stats.csv)")
    p.add_argument("--run", type=int, default=0, help="which run (default 0)")
    p.add_argument("--generation", type=int, required=True, help="which generation's best genotype")
    p.add_argument("--out", default=None,
                   help="the .json to write (default: RUN_DIR/genotype-rR-gG.json); never replaced unless --overwrite")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    a = p.parse_args(argv)
    out = a.out or os.path.join(a.run_dir, f"genotype-r{a.run}-g{a.generation}.json")
    try:
        d = export_genotype(a.run_dir, a.run, a.generation, out, overwrite=a.overwrite)
    except ConfigError as e:
        print(f"export_genotype: error: {e}", file=sys.stderr)
        return 2
    print(f"run {d['run']}, generation {d['generation']} of {os.path.normpath(a.run_dir)} "
          f"(fitness {d['fitness']['best']:.3f}) -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
