"""The ``jaxtransport`` command: one module per command, each with ``add(sub)``
(its parser) and ``run(args)`` (the command), over the shared argument
helpers of :mod:`jaxtransport.cli.args` (which scripts import too).

Errors in the input (bad flags, impossible configs, corrupt or mismatched run
directories) print one line ``jaxtransport: error: ...`` and exit with code 2.
"""

from __future__ import annotations

import argparse
import sys

from jaxtransport.cli import (args, behaviour, bench, calibrate, champion, evaluate, evolve, figures, render,
                              reproduce, summary)
from jaxtransport.config import ConfigError

#: the commands in the order ``jaxtransport --help`` lists them
COMMANDS = (evolve, champion, evaluate, behaviour, render, summary, figures, calibrate, reproduce, bench)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="jaxtransport",
        description="Cooperative transport by e-puck groups with evolved CTRNNs (Alkilabi, Narayan, Tuci, ANTS 2016), "
        "as batched JAX programs.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    from jaxtransport import configure_cpu

    args.set_command(" ".join(["jaxtransport", *(sys.argv[1:] if argv is None else argv)]))
    configure_cpu()
    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        return a.func(a)
    except ConfigError as e:
        print(f"jaxtransport: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("jaxtransport: interrupted (the last checkpoint is kept)", file=sys.stderr)
        return 130
