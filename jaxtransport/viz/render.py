"""One recorded trial (:func:`jaxtransport.analysis.recording.record_trial`),
drawn: a top-down PNG with the chosen robot's sensor readings over time, and a
GIF animation (``jaxtransport render``); the full trace is saved as
``trial.npz`` so it can be re-plotted or analysed without re-running.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from jaxtransport.analysis.recording import RenderConfig
from jaxtransport.sensors import INPUT_NAMES
from jaxtransport.viz.plots import pyplot, robot_label, save_figure


def _valid_steps(trace) -> int:
    """Steps until (and including) the one at which the trial succeeded."""
    done = np.asarray(trace.done)
    return int(np.argmax(done)) + 1 if done.any() else len(done)


def _box(pos, theta, L, W):
    corners = np.array([[L, W], [-L, W], [-L, -W], [L, -W]]) / 2
    c, s = np.cos(theta), np.sin(theta)
    return corners @ np.array([[c, s], [-s, c]]) + pos


def outlines(pos, theta, L, W, shape=None) -> list:
    """The object's outline at a pose, one (V, 2) world array per convex
    part: the cuboid's rectangle, or a ``shape``'s parts (a disc as a polygon)."""
    if shape is None:
        return [_box(pos, theta, L, W)]
    c, s = np.cos(theta), np.sin(theta)
    return [np.asarray(p) @ np.array([[c, s], [-s, c]]) + pos for p in shape.outline]


def save_png(trace, params, rc: RenderConfig, path: str, title: str = "") -> None:
    """Top-down trajectory (object outlines over time, robot paths, headings,
    contact points) next to the chosen robot's IR and optic-flow readings."""
    plt = pyplot()
    from matplotlib.patches import Circle, Polygon, Rectangle

    T = _valid_steps(trace)
    dt = float(params.dt)
    L, W, r = float(params.obj_length), float(params.obj_width), float(params.robot_radius)
    op, ot = trace.obj_pos[:T], trace.obj_theta[:T]
    rp, rt = trace.robot_pos[:T], trace.robot_theta[:T]
    fig = plt.figure(figsize=(11, 5.2))
    ax = fig.add_axes([0.05, 0.1, 0.45, 0.8])
    a = float(params.arena_half)
    if rc.walls:
        ax.add_patch(Rectangle((-a, -a), 2 * a, 2 * a, fill=False, ec="k", lw=1.5))
    every = max(1, T // 12)
    shape = rc.shape
    for k in [*range(0, T, every), T - 1]:
        for part in outlines(op[k], ot[k], L, W, shape):
            ax.add_patch(Polygon(part, closed=True, fill=False, ec="0.3", alpha=0.2 + 0.8 * k / max(1, T - 1)))
    for i in range(rp.shape[1]):
        col = f"C{i % 10}"
        ax.plot(rp[:, i, 0], rp[:, i, 1], lw=0.8, color=col, label=robot_label(i, rp.shape[1]))
        touch = trace.touch_object[:T, i]
        ax.plot(rp[touch, i, 0], rp[touch, i, 1], ".", ms=2, color=col)
        for k, alpha in ((0, 0.4), (T - 1, 1.0)):
            ax.add_patch(Circle(rp[k, i], r, fill=False, ec=col, alpha=alpha))
            ax.plot([rp[k, i, 0], rp[k, i, 0] + r * np.cos(rt[k, i])],
                    [rp[k, i, 1], rp[k, i, 1] + r * np.sin(rt[k, i])], color=col, alpha=alpha)
    ax.plot(op[:, 0], op[:, 1], "k--", lw=1, label="object centre")
    ax.set_aspect("equal")
    lim = max(0.7, float(np.abs(np.concatenate([rp.reshape(-1, 2), op])).max()) + 0.1)
    lim = min(lim, a + 0.05) if rc.walls else lim
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    disp = float(np.linalg.norm(op[-1] - op[0]))
    what = f"{100 * L:.0f} cm" if shape is None else shape.name
    ax.set_title(title or f"{rc.n_robots} robots, {what} / {1000 * float(params.obj_mass):.0f} g, "
                 f"seed {rc.seed}: {disp:.2f} m in {T * dt:.0f} s", fontsize=9)
    ax.legend(fontsize=6, loc="upper right")
    ax.grid(alpha=0.3)
    t = np.arange(T) * dt
    x = trace.inputs[:T, rc.robot]
    b1 = fig.add_axes([0.57, 0.55, 0.4, 0.35])
    im = b1.imshow(x[:, :8].T, aspect="auto", origin="lower", extent=(0, T * dt, -0.5, 7.5), vmin=0, vmax=1,
                   cmap="viridis", interpolation="nearest")
    b1.set_yticks(range(8))
    b1.set_yticklabels(INPUT_NAMES[:8], fontsize=6)
    b1.set_title(f"robot {rc.robot}: IR readings (0 = nothing within range)", fontsize=9)
    fig.colorbar(im, ax=b1, pad=0.01)
    b2 = fig.add_axes([0.57, 0.1, 0.34, 0.33])
    for j in range(11, 15):
        b2.plot(t, x[:, j], label=INPUT_NAMES[j], lw=0.8)
    touching = trace.touch_object[:T, rc.robot]
    b2.fill_between(t, 0, 1, where=touching, color="0.85", step="mid", label="touching the object")
    b2.set_ylim(0, 1)
    b2.set_xlim(0, T * dt)
    b2.set_xlabel("time (s)")
    b2.set_ylabel("optic-flow input")
    b2.legend(fontsize=6, loc="upper right")
    b2.set_title(f"robot {rc.robot}: optic flow (forward/backward/left/right, 1 = full speed)", fontsize=9)
    save_figure(fig, path)
    plt.close(fig)


def save_gif(trace, params, rc: RenderConfig, path: str, frames: int = 90, fps: int = 12) -> None:
    """Animation of the trial: arena, object, robots (headings, red rim while
    touching the object), and the chosen robot's 15 inputs as bars."""
    plt = pyplot()
    from matplotlib import animation
    from matplotlib.patches import Circle, Polygon, Rectangle

    T = _valid_steps(trace)
    dt = float(params.dt)
    L, W, r = float(params.obj_length), float(params.obj_width), float(params.robot_radius)
    a = float(params.arena_half)
    idx = np.unique(np.linspace(0, T - 1, min(frames, T)).astype(int))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(8.4, 4.2), gridspec_kw={"width_ratios": [1.15, 1]})
    lim = a + 0.05 if rc.walls else max(0.8, float(np.abs(trace.robot_pos[:T]).max()) + 0.1)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if rc.walls:
        ax.add_patch(Rectangle((-a, -a), 2 * a, 2 * a, fill=False, ec="k", lw=1.5))
    shape = rc.shape
    parts = [Polygon(p, closed=True, fc="0.75", ec="k")
             for p in outlines(trace.obj_pos[0], trace.obj_theta[0], L, W, shape)]
    for part in parts:
        ax.add_patch(part)
    path_line, = ax.plot([], [], "k--", lw=0.8)
    discs, heads = [], []
    for i in range(rc.n_robots):
        c = Circle(trace.robot_pos[0, i], r, fc=f"C{i % 10}", ec="k", alpha=0.8)
        ax.add_patch(c)
        discs.append(c)
        heads.append(ax.plot([], [], "k-", lw=1.2)[0])
    title = ax.set_title("", fontsize=9)
    bars = bx.bar(range(15), trace.inputs[0, rc.robot], color=["C0"] * 8 + ["C2"] * 3 + ["C3"] * 4)
    bx.set_ylim(0, 1)
    bx.set_xticks(range(15))
    bx.set_xticklabels(INPUT_NAMES, rotation=90, fontsize=6)
    bx.set_ylabel("input value")
    bx.set_title(f"robot {rc.robot}: IR (blue), camera (green), optic flow (red)", fontsize=8)
    fig.tight_layout()

    def draw(k):
        for part, xy in zip(parts, outlines(trace.obj_pos[k], trace.obj_theta[k], L, W, shape)):
            part.set_xy(xy)
        path_line.set_data(trace.obj_pos[: k + 1, 0], trace.obj_pos[: k + 1, 1])
        for i in range(rc.n_robots):
            p, th = trace.robot_pos[k, i], trace.robot_theta[k, i]
            discs[i].center = p
            discs[i].set_edgecolor("red" if trace.touch_object[k, i] else "k")
            discs[i].set_linewidth(2.0 if trace.touch_object[k, i] else 0.8)
            heads[i].set_data([p[0], p[0] + r * np.cos(th)], [p[1], p[1] + r * np.sin(th)])
        for bar, v in zip(bars, trace.inputs[k, rc.robot]):
            bar.set_height(v)
        disp = float(np.linalg.norm(trace.obj_pos[k] - trace.obj_pos[0]))
        title.set_text(f"t = {(k + 1) * dt:5.1f} s, object moved {disp:.2f} m")
        return [*parts, path_line, title, *discs, *heads, *bars]

    anim = animation.FuncAnimation(fig, draw, frames=idx, blit=False)
    tmp = f"{path}.tmp-{os.getpid()}.gif"
    anim.save(tmp, writer=animation.PillowWriter(fps=fps))
    os.replace(tmp, path)
    plt.close(fig)


def save_trace(trace, path: str, **extra) -> None:
    """Write a Trace's arrays (and ``extra`` arrays, e.g. ``obj_start``: the
    trace holds the pose after each step, not the start) as one npz."""
    from jaxtransport.files import atomic_write, npz_bytes

    fields = {f.name: np.asarray(getattr(trace, f.name)) for f in dataclasses.fields(trace)
              if getattr(trace, f.name) is not None}
    atomic_write(path, npz_bytes(**fields, **{k: np.asarray(v) for k, v in extra.items()}))
