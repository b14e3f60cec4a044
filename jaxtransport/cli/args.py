"""What the commands share: list and range parsers, the controller arguments
(SOURCE, seed, world, output), output folders, result metadata, progress bars.

Scripts import their parsers from here (``int_list``, ``gen_range``).
"""

from __future__ import annotations

import argparse
import json
import os

from jaxtransport.config import ConfigError, world_text
from jaxtransport.sensors import SENSOR_SLICES


def int_list(text: str) -> tuple[int, ...]:
    """'3,4,5,6' or '3-16' or '2,4-6' -> (3, 4, 5, 6)."""
    out = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                a, b = part.split("-")
                out.extend(range(int(a), int(b) + 1))
            elif part:
                out.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a list like 3,4,5,6 or 3-16, got {text!r}") from None
    if not out:
        raise argparse.ArgumentTypeError("empty list")
    return tuple(out)


def gen_range(text: str) -> tuple[int, int]:
    try:
        a, b = text.split("-")
        return int(a), int(b)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected FIRST-LAST like 1000-3000, got {text!r}") from None


def progress_bar(total: int, unit: str, enabled: bool):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit=unit, dynamic_ncols=True)


def out_dir(a, source: str, name: str, marker: str) -> str:
    """--out, else ``SOURCE/<name>`` for a run directory or ``<name>s/<stem>``
    for a genotype file, made fresh (never an existing result)."""
    from jaxtransport.files import fresh_dir, prepare_out

    if a.out:
        prepare_out(a.out, marker, a.overwrite)
        return a.out
    from jaxtransport.io.controllers import PACKAGED_CHAMPIONS, packaged_name

    packaged = packaged_name(source)
    if packaged is not None:  # a packaged champion: named after its file
        source = os.path.basename(PACKAGED_CHAMPIONS[packaged])
    if os.path.isdir(source):
        base = os.path.join(source, name)
    else:
        base = os.path.join(f"{name}s", os.path.splitext(os.path.basename(source.rstrip("/")))[0])
    path = fresh_dir(base, marker)
    prepare_out(path, marker, False)
    return path


def result_meta(a, source: str, desc: str, genes, **extra) -> dict:
    import jax

    from jaxtransport import __version__
    from jaxtransport.files import genotype_digest
    from jaxtransport.parallel import cpu_model

    return {"jaxtransport": __version__, "command": command(),
            "source": source or "packaged champion",
            "genotype": desc, "genotype_sha256": genotype_digest(genes), "seed": a.seed, "jax": jax.__version__,
            "backend": jax.default_backend(), "devices": len(jax.devices()), "cpu": cpu_model(), **extra}


def or_na(x, fmt: str = "{:.3f}") -> str:
    """``x`` formatted, "n/a" where a run lacks it (None)."""
    return "n/a" if x is None else fmt.format(x)


def json_lines(items: list[dict]) -> int:
    """``summary --json``: one JSON line per run directory."""
    for x in items:
        print(json.dumps(x))
    return 0


def world_line(world: dict) -> str:
    return "world changed from the calibrated model: " + world_text(world)


OBJECT_HELP = ("the object's shape instead of the paper's cuboid: box:L,W, disc:R, polygon:x1,y1;x2,y2;... (m, "
               "counter-clockwise, convex), l-shape:A,B,T, t-shape:A,B,T, u-shape:A,B,T, cross:A,T, stub-bar:L,W,S,T, "
               "a JSON file {\"parts\": [[[x, y], ...], ...], \"mass_centre\": [x, y]} of convex parts, or hull:SPEC "
               "(its convex hull: the concave corners filled) (docs/MODEL.md section 10)")

WORLD_HELP = ("change a world parameter (a SimParams field, e.g. mu_contact=0.3, push_force=0.9) for a sensitivity "
               "study; repeatable; recorded in the output (default: the world the genotype was evolved in, the "
               "calibrated model unless its run was evolved with --world)")


def world_args(items) -> dict:
    """``--world NAME=VALUE`` (repeatable) -> {NAME: float(VALUE)}."""
    out = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        try:
            if not sep or not name.strip():
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise ConfigError(f"--world takes NAME=VALUE with a number, e.g. mu_contact=0.3; got {item!r}") from None
    return out


def controller_args(p, name: str, printed: str, progress: bool = True) -> None:
    """The arguments every command on one controller takes: the genotype
    source, seed, ablated sensors, a changed world, output directory,
    --overwrite, --json."""
    p.add_argument("source", nargs="?", default=None,
                   help="a shipped controller (packaged:paper, the default: the paper's protocol; packaged:best: "
                   "Fig. 2a, Fig. 2b and Table 1 together, with named deviations; `jaxtransport champion --info "
                   "NAME` prints its card), a run directory (its champion, else its best), RUN_DIR#R@G (run R's "
                   "best genotype of generation G), a genotype .npy, or a .json with a 'genotype' list")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--disable-sensor", action="append", choices=list(SENSOR_SLICES), default=None,
                   help="zero these inputs too (those a run was evolved without are zeroed anyway)")
    p.add_argument("--world", action="append", metavar="NAME=VALUE", default=None, help=WORLD_HELP)
    p.add_argument("--out", default=None, help=f"output directory (default: SOURCE/{name} or {name}s/NAME)")
    p.add_argument("--overwrite", action="store_true", help="replace a result in --out")
    if progress:
        p.add_argument("--no-progress", action="store_true")
    p.add_argument("--json", action="store_true", help=f"print {printed} as one JSON line")


#: the protocol line of a behaviour result, per --hand
HAND_WORDS = {"pushing": "pushes it (touching it head-on, driving forward)", "touching": "touches it"}


#: the command line of this invocation of ``jaxtransport`` (results record it)
_COMMAND = [""]


def set_command(text: str) -> None:
    _COMMAND[0] = text


def command() -> str:
    """The command line of this invocation, as results record it."""
    return _COMMAND[0]
