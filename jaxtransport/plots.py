"""Figures (matplotlib is imported only here, with the non-interactive Agg backend)."""

from __future__ import annotations

import io
import os

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150, bbox_inches="tight")
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(buf.getvalue())
    os.replace(tmp, path)


def fitness_curves(stats: np.ndarray, path: str, title: str = "") -> None:
    """Best and mean fitness per generation: one faint line per run, the
    across-run mean in bold. ``stats`` (runs, generations, 3) best/mean/std."""
    plt = _plt()
    runs, gens, _ = stats.shape
    x = np.arange(1, gens + 1)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for r in range(runs):
        ax.plot(x, stats[r, :, 0], color="C0", alpha=0.25 if runs > 1 else 0.9, lw=0.8)
        ax.plot(x, stats[r, :, 1], color="C1", alpha=0.25 if runs > 1 else 0.9, lw=0.8)
    ax.plot(x, stats[:, :, 0].mean(0), color="C0", lw=2, label="best (mean over runs)" if runs > 1 else "best")
    ax.plot(x, stats[:, :, 1].mean(0), color="C1", lw=2, label="population mean")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness  $F = f_1 + f_2 - f_3$ (mean over trials)")
    ax.set_title(title or "evolution")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    _save(fig, path)
    plt.close(fig)


def trajectory(trace, params, path: str, trial: int = 0, title: str = "") -> None:
    """Top-down plot of one recorded trial: object outline every few seconds,
    robot paths, start and end poses. ``trace`` from ``run_batch(record=True)``."""
    plt = _plt()
    from matplotlib.patches import Circle, Polygon

    op = np.asarray(trace.obj_pos[trial])
    ot = np.asarray(trace.obj_theta[trial])
    rp = np.asarray(trace.robot_pos[trial])
    rt = np.asarray(trace.robot_theta[trial])
    L, W, r = float(params.obj_length), float(params.obj_width), float(params.robot_radius)
    corners = np.array([[L, W], [-L, W], [-L, -W], [L, -W]]) / 2
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    every = max(1, len(op) // 10)
    for k in list(range(0, len(op), every)) + [len(op) - 1]:
        c, s = np.cos(ot[k]), np.sin(ot[k])
        pts = corners @ np.array([[c, s], [-s, c]]) + op[k]
        ax.add_patch(Polygon(pts, closed=True, fill=False, ec="0.3", alpha=0.25 + 0.75 * k / max(1, len(op) - 1)))
    for i in range(rp.shape[1]):
        ax.plot(rp[:, i, 0], rp[:, i, 1], lw=1, color=f"C{i % 10}", label=f"robot {i + 1}")
        for k, a in ((0, 0.4), (len(rp) - 1, 1.0)):
            ax.add_patch(Circle(rp[k, i], r, fill=False, ec=f"C{i % 10}", alpha=a))
            ax.plot([rp[k, i, 0], rp[k, i, 0] + r * np.cos(rt[k, i])], [rp[k, i, 1], rp[k, i, 1] + r * np.sin(rt[k, i])],
                    color=f"C{i % 10}", alpha=a)
    ax.plot(op[:, 0], op[:, 1], "k--", lw=1, label="object centre")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"trial {trial}: {len(op)} steps ({0.13 * len(op):.0f} s)")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    _save(fig, path)
    plt.close(fig)
