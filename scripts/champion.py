"""Run `jaxtransport champion` (same flags); e.g. `python scripts/champion.py --help`."""

import sys

from jaxtransport.cli import main

if __name__ == "__main__":
    sys.exit(main(["champion", *sys.argv[1:]]))
