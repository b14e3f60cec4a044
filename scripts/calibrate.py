"""Run `jaxtransport calibrate` (same flags); e.g. `python scripts/calibrate.py --help`."""

import sys

from jaxtransport.cli import main

if __name__ == "__main__":
    sys.exit(main(["calibrate", *sys.argv[1:]]))
