"""Run `jaxtransport bench` (same flags); e.g. `python scripts/bench.py --help`."""

import sys

from jaxtransport.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
