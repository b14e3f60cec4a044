"""Where the robots push: the contact profile of one rendered trial.

Reads the trace that ``jaxtransport render`` writes (RENDER_DIR/trial.npz and
trial.json): how far the object's centre travelled and how far it turned, and,
over the control steps in which the object moves, counts how
many robots touch it, how often a robot touches only another robot (a second
row), and where each robot sits in the object's frame: on which face (the two
long faces, the two short ends, or a corner: centre beyond the end of a long
face) and how far along it; and the share of the touching robot-steps that
are head-on (``events.head_on``: pushing into the face, not driving along
it), while the object moves and over the whole trial. This is how
RESULTS.md tells a group that lines up on one face from one that pushes
robots.

    jaxtransport render results/mixed-scratch-s4/at-3000 --groups 5 --length 0.3 --side long --seed 2 \\
        --no-gif --out results/mixed-scratch-s4/at-3000/render-5x30
    python scripts/research/contact_profile.py results/mixed-scratch-s4/at-3000/render-5x30
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from jaxtransport.analysis import events
from jaxtransport.analysis.events import path_length, to_local


FACES = ("+y", "-y", "+x", "-x", "corner")


def face_of(x, y, length, width):
    """'+y' / '-y' (a long face), '+x' / '-x' (a short end) or 'corner', for a
    robot centre (x, y) in the object frame."""
    on_long = abs(x) <= length / 2
    on_short = abs(y) <= width / 2
    if on_long and not on_short:
        return "+y" if y > 0 else "-y"
    if on_short and not on_long:
        return "+x" if x > 0 else "-x"
    return "corner"


def contact_profile(trace, length: float, width: float, dt: float, moving: float) -> dict:
    """The profile of one trial's trace (the arrays of trial.npz)."""
    obj_pos = np.asarray(trace["obj_pos"], np.float64)
    obj_theta = np.asarray(trace["obj_theta"], np.float64)
    touch = np.asarray(trace["touch_object"], bool)
    touch_robot = np.asarray(trace["touch_robot"], bool)
    n = touch.shape[1]
    speed = np.linalg.norm(np.diff(obj_pos, axis=0), axis=1) / dt
    done = np.asarray(trace.get("done", np.zeros(len(obj_pos), bool)), bool)
    # step t -> t + 1 moves the object; judge the robots at t + 1, before the trial ended
    steps = np.flatnonzero((speed > moving) & ~done[:-1]) + 1
    # robot centres in the object's frame: x along its length, y across
    frame = to_local(np.asarray(trace["robot_pos"], np.float64), obj_pos[:, None], obj_theta[:, None])
    hist = np.bincount(touch[steps].sum(axis=1), minlength=n + 1)
    others = touch_robot & ~np.eye(n, dtype=bool)[None]
    behind = (others.any(axis=2) & ~touch)[steps]  # (steps, N): touching robots only
    second_row = behind.any(axis=1)
    robots = []
    for i in range(n):
        at = steps[touch[steps, i]]
        if len(at) == 0:
            robots.append({"robot": i, "touching_steps": 0, "second_row_steps": int(behind[:, i].sum()),
                           "face": None, "faces": {}, "x": None, "y": None})
            continue
        # the face it touches most often (each step's centre lies outside the
        # object), and the median centre over the steps on that face
        faces = [face_of(x, y, length, width) for x, y in frame[at, i]]
        counts = {f: faces.count(f) for f in FACES if f in faces}
        face = max(counts, key=counts.get)
        on = at[np.array([f == face for f in faces])]
        x, y = np.median(frame[on, i, 0]), np.median(frame[on, i, 1])
        robots.append({"robot": i, "touching_steps": int(len(at)), "second_row_steps": int(behind[:, i].sum()),
                       "face": face, "faces": counts,
                       "x": round(float(x), 3), "y": round(float(y), 3)})
    valid = np.concatenate([[True], ~done[:-1]])  # a step counts unless the trial had ended before it
    # head-on contact (events.head_on: heading within 45 deg of the inward
    # normal of the face touched): while it moves, and over the whole trial
    head_on_moving = head_on_all = None
    if "robot_theta" in trace:
        face_idx, _ = events.faces(trace["robot_pos"], obj_pos, obj_theta, length, width)
        ho = events.head_on(touch, face_idx, trace["robot_theta"], obj_theta)
        if touch[steps].any():
            head_on_moving = round(float(ho[steps].sum() / touch[steps].sum()), 3)
        live = touch & valid[:, None]
        if live.any():
            head_on_all = round(float(ho[live].sum() / live.sum()), 3)
    turn = np.degrees(obj_theta[np.flatnonzero(valid)[-1]] - obj_theta[0])
    # the trace holds the pose after each step; render (0.8.5) also saves the
    # start, so displacement and path include the first step (older traces:
    # from the pose after it)
    start = trace.get("obj_start")
    origin = obj_pos[0] if start is None else np.asarray(start, np.float64)
    return {"moving_steps": int(len(steps)), "displacement": round(float(np.linalg.norm(obj_pos[-1] - origin)), 3),
            # the distance its centre travelled, and its net turn from the first
            # recorded pose (the simulator's angle is not wrapped)
            "path": round(float(path_length(obj_pos, valid, start)), 3),
            "turn_deg": round(float(turn), 1),
            "touching_histogram": [int(h) for h in hist], "second_row_steps": int(second_row.sum()),
            "head_on_moving": head_on_moving, "head_on_all": head_on_all, "robots": robots}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("render_dir", help="a directory written by `jaxtransport render` (trial.npz, trial.json)")
    ap.add_argument("--moving", type=float, default=0.005,
                    help="the object counts as moving above this speed, m/s (default 0.005)")
    ap.add_argument("--json", action="store_true", help="print the profile as one JSON line")
    a = ap.parse_args(argv)

    from jaxtransport.config import ConfigError, default_params

    try:
        if a.moving < 0:
            raise ConfigError("--moving must be >= 0")
        meta_path, npz_path = (os.path.join(a.render_dir, f) for f in ("trial.json", "trial.npz"))
        for p in (meta_path, npz_path):
            if not os.path.isfile(p):
                raise ConfigError(f"{p} not found (write it with `jaxtransport render ... --out {a.render_dir}`)")
        with open(meta_path) as f:
            meta = json.load(f)
        with np.load(npz_path) as z:
            trace = {k: z[k] for k in z.files}
        missing = {"obj_pos", "obj_theta", "robot_pos", "touch_object", "touch_robot"} - set(trace)
        if missing:
            raise ConfigError(f"{npz_path} lacks {', '.join(sorted(missing))}: not a render trace")
        length = float(meta["render"]["length"])
    except (ConfigError, OSError, ValueError, KeyError) as e:
        print(f"contact_profile: error: {e}", file=sys.stderr)
        return 2
    p = default_params()
    prof = contact_profile(trace, length, float(p.obj_width), float(p.dt), a.moving)
    if a.json:
        print(json.dumps(prof))
        return 0
    print(f"{meta.get('command', a.render_dir)}")
    print(f"object moved {prof['displacement']:.3f} m (its centre travelled {prof['path']:.3f} m, net turn "
          f"{prof['turn_deg']:+.0f} deg); moving (> {a.moving} m/s) in {prof['moving_steps']} control steps")
    print("robots touching the object while it moves: "
          + ", ".join(f"{k}: {c}" for k, c in enumerate(prof["touching_histogram"]) if c) + " (count: steps)")
    print(f"steps with a robot touching only robots (a second row): {prof['second_row_steps']}")
    if prof["head_on_all"] is not None:
        moving = "-" if prof["head_on_moving"] is None else f"{100 * prof['head_on_moving']:.0f} %"
        print(f"head-on (heading within 45 deg of the face's normal): {moving} of the touching robot-steps while "
              f"it moves, {100 * prof['head_on_all']:.0f} % over the whole trial")
    print(f"where each robot touches it (the face it touches in most of those steps and its median centre "
          f"there, in the object frame; length {length:.2f} m; faces: +y/-y long, +x/-x short, corner = "
          f"beyond the end of a long face):")
    for r in prof["robots"]:
        row = f"; touching only robots in {r['second_row_steps']}" if r["second_row_steps"] else ""
        if r["face"] is None:
            print(f"  robot {r['robot']}: never touches it while it moves{row}")
        else:
            print(f"  robot {r['robot']}: {r['face']:>6}  x {r['x']:+.3f} m  y {r['y']:+.3f} m  "
                  f"(touching in {r['touching_steps']} of {prof['moving_steps']} steps: "
                  + ", ".join(f"{f} {c}" for f, c in r["faces"].items()) + f"{row})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
