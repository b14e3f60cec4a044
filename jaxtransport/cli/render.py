"""``jaxtransport render``: one trial drawn (PNG, GIF) with its full trace."""

from __future__ import annotations

import json
import os

from jaxtransport.cli.args import OBJECT_HELP, controller_args, out_dir, result_meta, world_args, world_line


def add(sub) -> None:
    """The ``render`` command's parser."""
    from jaxtransport.analysis.grid import FIG2A_STEPS

    r = sub.add_parser("render", help="draw one trial: top-down PNG with sensor readings, and a GIF",
                       description="Run one trial (Fig. 2a protocol by default) and draw it: trajectory, object "
                       "outlines, contacts, the IR and optic-flow readings of one robot (PNG), an animation (GIF), "
                       "and the full trace (trial.npz).")
    r.add_argument("--groups", type=int, default=4, help="group size N (1-64)")
    r.add_argument("--length", type=float, default=0.30, help="object length (m) of the paper's cuboid")
    r.add_argument("--object", default=None, metavar="SPEC", help=OBJECT_HELP)
    r.add_argument("--mass", type=float, default=None, help="object mass (kg; default N * 0.150)")
    r.add_argument("--side", choices=["long", "short", "evolution"], default="long", help="start placement")
    r.add_argument("--steps", type=int, default=FIG2A_STEPS, help="control steps (the trial stops at 1 m)")
    r.add_argument("--robot", type=int, default=0, help="robot whose readings are plotted")
    r.add_argument("--frames", type=int, default=90, help="GIF frames")
    r.add_argument("--no-gif", action="store_true")
    r.add_argument("--no-walls", action="store_true", help="unbounded plane instead of the 2.2 m arena")
    controller_args(r, "render", "the outcome", progress=False)
    r.set_defaults(func=run)


def run(a) -> int:
    from jaxtransport.analysis.recording import RenderConfig, record_trial
    from jaxtransport.io.sources import load_controller
    from jaxtransport.viz import render
    from jaxtransport.files import write_json
    from jaxtransport.sensors import sensor_mask

    genotype, desc, disabled, world, policy = load_controller(a.source, tuple(a.disable_sensor or ()),
                                                              world_args(a.world))
    from jaxtransport.world import shapes

    shape = shapes.parse(a.object) if a.object else None
    length = shapes.box_size(a.object)[0] if a.object and shape is None else a.length
    rc = RenderConfig(n_robots=a.groups, length=length, mass=a.mass, side=a.side, seed=a.seed, steps=a.steps,
                      robot=a.robot, walls=not a.no_walls, object=shape.spec if shape else None).validate()
    params, final, trace = record_trial(genotype, rc, mask=sensor_mask(disabled) if disabled else None, world=world,
                                        policy=policy)
    out = out_dir(a, a.source, "render", "trial.json")
    render.save_trace(trace, os.path.join(out, "trial.npz"), obj_start=final.obj_start)
    render.save_png(trace, params, rc, os.path.join(out, "render.png"))
    names = ["trial.json", "trial.npz", "render.png"]
    if not a.no_gif:
        render.save_gif(trace, params, rc, os.path.join(out, "render.gif"), frames=a.frames)
        names.append("render.gif")
    import numpy as np

    disp = float(np.linalg.norm(final.bodies.obj_pos - final.obj_start))
    info = {**result_meta(a, a.source, desc, genotype), "render": {k: getattr(rc, k) for k in rc.__dataclass_fields__},
            "obj_mass": rc.obj_mass, "world": world, "success": bool(final.done), "steps_used": int(final.steps),
            "displacement": disp}
    write_json(os.path.join(out, "trial.json"), info)
    if a.json:
        print(json.dumps({**info, "out": out}))
    else:
        print(f"genotype: {desc}")
        if world:
            print(world_line(world))
        what = f"{100 * rc.length:.0f} cm" if shape is None else shape.name
        print(f"{rc.n_robots} robots, {what} / {1000 * rc.obj_mass:.0f} g, {rc.side} start, seed "
              f"{rc.seed}: object moved {disp:.3f} m in {int(final.steps) * float(params.dt):.1f} s"
              f" ({'success' if bool(final.done) else 'no success'})")
        print(f"wrote {out}/: {' '.join(names)}")
    return 0
