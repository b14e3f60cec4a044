"""Run `jaxtransport figures` (same flags): redraw every figure of a run or
result directory from its saved files; e.g. `python scripts/figures.py runs/quick-s0`."""

import sys

from jaxtransport.cli import main

if __name__ == "__main__":
    sys.exit(main(["figures", *sys.argv[1:]]))
