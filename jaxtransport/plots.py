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
