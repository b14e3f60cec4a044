"""Run `jaxtransport render` (same flags); e.g. `python scripts/render.py --help`."""

import sys

from jaxtransport.cli import main

if __name__ == "__main__":
    sys.exit(main(["render", *sys.argv[1:]]))
