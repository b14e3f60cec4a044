"""Run `jaxtransport evaluate` (same flags); e.g. `python scripts/evaluate.py --help`."""

import sys

from jaxtransport.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
