"""Run `jaxtransport evolve` (same flags); e.g. `python scripts/evolve.py --help`."""

import sys

from jaxtransport.cli import main

if __name__ == "__main__":
    sys.exit(main(["evolve", *sys.argv[1:]]))
