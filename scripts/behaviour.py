"""Run `jaxtransport behaviour` (same flags); e.g. `python scripts/behaviour.py --help`."""

import sys

from jaxtransport.cli import main

if __name__ == "__main__":
    sys.exit(main(["behaviour", *sys.argv[1:]]))
