"""The ``jaxtransport`` command, one module per group of commands over a
shared :mod:`jaxtransport.cli.args`: ``evolve`` (:mod:`.evolve`); ``champion``,
``evaluate``, ``behaviour``, ``render`` (:mod:`.evaluation`); ``summary``,
``figures`` (:mod:`.summary`); ``calibrate``, ``bench`` (:mod:`.tools`);
``reproduce`` (:mod:`.reproduce`).

Errors in the input (bad flags, impossible configs, corrupt or mismatched run
directories) print one line ``jaxtransport: error: ...`` and exit with code 2.
"""

from __future__ import annotations

import argparse
import sys

from jaxtransport.config import ConfigError
from jaxtransport.cli import args
from jaxtransport.cli.args import int_list
from jaxtransport.cli.evolve import _add_evolve
from jaxtransport.cli.evaluation import _add_evaluation
from jaxtransport.cli.tools import _cmd_bench, _cmd_calibrate


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="jaxtransport",
        description="Cooperative transport by e-puck groups with evolved CTRNNs (Alkilabi, Narayan, Tuci, ANTS 2016), "
        "as batched JAX programs.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    _add_evolve(sub)
    _add_evaluation(sub)
    c = sub.add_parser("calibrate", help="run the calibration checks of MODEL.md section 6",
                       description="Scripted pushers against the paper's facts; exit 0 only when all pass.")
    c.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes for the force checks (2-16)")
    c.add_argument("--world", action="append", metavar="NAME=VALUE", default=None,
                   help="run the checks in a changed world (a SimParams field, e.g. mu_contact=0.35, as evolve "
                   "--world takes it; repeatable): which of the paper's facts still hold there")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=_cmd_calibrate)
    from jaxtransport.cli import reproduce

    rp = sub.add_parser("reproduce", help="the paper's post-evaluation of a run: champion, Fig. 2a, scalability, "
                        "Fig. 2b / Table 1, paper_summary.md",
                        description="Select the champion of RUN_DIR (unless it has one), evaluate it on the Fig. 2a "
                        "grid, run the scalability study and the single-robot tests, and write paper_summary.md. "
                        "Each stage is the command of the same name; a stage whose output exists is reused.")
    reproduce.add_arguments(rp)
    rp.set_defaults(func=reproduce.run)
    b = sub.add_parser("bench", help="time a workload after compilation (prints a JSON line)",
                       description="Default: one generation of the paper's experiment, 24,000 trials in one call. "
                       "--workload evaluate: one genotype on the Fig. 2a grid.")
    b.add_argument("--workload", choices=["evolution", "evaluate"], default="evolution")
    b.add_argument("--runs", type=int, default=20)
    b.add_argument("--robots", type=int, default=4)
    b.add_argument("--genotypes", type=int, default=100)
    b.add_argument("--trials", type=int, default=None, help="trials per genotype (12) or per condition (10)")
    b.add_argument("--steps", type=int, default=None, help="steps per trial (900; evaluate: 1384)")
    b.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="evaluate: group sizes")
    b.add_argument("--no-stages", action="store_true", help="skip the per-stage split (physics, sensors, ...)")
    b.add_argument("--stage-trials", type=int, default=3000, help="trials on one device for the per-stage split")
    b.add_argument("--json", action="store_true", help="print only the JSON line")
    b.add_argument("--markdown", metavar="FILE", default=None,
                   help="instead: run the standard workloads (4, 16 and 64 robots at the paper's batch, one run, "
                        "the Fig. 2a grid) and write FILE (e.g. docs/performance.md), replaced, not appended")
    b.set_defaults(func=_cmd_bench)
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
