"""``jaxtransport calibrate``: the calibration checks of MODEL.md section 6."""

from __future__ import annotations

import json

from jaxtransport.config import MAX_ROBOTS, ConfigError
from jaxtransport.cli.args import int_list, world_args, world_line


def add(sub) -> None:
    """The ``calibrate`` command's parser."""
    c = sub.add_parser("calibrate", help="run the calibration checks of MODEL.md section 6",
                       description="Scripted pushers against the paper's facts; exit 0 only when all pass.")
    c.add_argument("--groups", type=int_list, default=None,
                   help="group sizes for the force checks (2-64; default 3,4,5,6, with --object 2,3,4)")
    c.add_argument("--world", action="append", metavar="NAME=VALUE", default=None,
                   help="run the checks in a changed world (a SimParams field, e.g. mu_contact=0.35, as evolve "
                   "--world takes it; repeatable): which of the paper's facts still hold there")
    c.add_argument("--object", default=None, metavar="SPEC",
                   help="calibrate an object of another shape instead of the paper's cuboid (the specs of evaluate "
                   "--object; box:L,W runs these checks on that rectangle as a polygon): its least moving forces "
                   "against an independent integral of Coulomb friction over the footprint, forces adding along "
                   "columns of --groups robots (default 2,3,4), random scenes")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=run)


def run(a) -> int:
    from jaxtransport.analysis import calibration
    from jaxtransport.config import SimConfig, check_world
    from jaxtransport.world import shapes

    shape = shapes.parse(a.object, box_as_polygon=True) if a.object else None  # ConfigError (exit 2): a bad shape
    groups = a.groups or ((3, 4, 5, 6) if shape is None else (2, 3, 4))
    bad = [n for n in groups if not 2 <= n <= MAX_ROBOTS]
    if bad:
        raise ConfigError(f"--groups sizes must be in 2..{MAX_ROBOTS}, got {bad}")
    world = world_args(a.world)
    if shape is None:
        checks = calibration.run_all(groups=groups, world=world)  # checks the world (ConfigError: exit 2)
    else:
        world = check_world(world, by="by each check")
        if not a.json:
            print(f"object: {shape.describe()}")
        checks = calibration.check_shape(SimConfig(), shape, groups=groups, world=world or None)
    world = dict(sorted(world.items()))
    ok = all(c.passed for c in checks)
    if a.json:
        print(json.dumps({"checks": [c.as_dict() for c in checks], "all_pass": ok, "world": world,
                          "object": shape.spec if shape is not None else None}))
    else:
        if world:
            print(world_line(world))
        w = max(len(c.name) for c in checks)
        print(f"{'check':<{w}}  {'measured':>10}  {'required':<14} pass")
        for c in checks:
            print(f"{c.name:<{w}}  {c.measured:>10.4g}  {c.required:<14} {'yes' if c.passed else 'NO'}")
        print(f"{sum(c.passed for c in checks)}/{len(checks)} checks pass")
    return 0 if ok else 1
