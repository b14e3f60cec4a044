"""Figures. matplotlib is imported only in ``jaxtransport.viz`` (here and
``render``), with the non-interactive Agg backend, and only when a figure is drawn."""

from __future__ import annotations

import io
import os

import numpy as np


def pyplot():
    """matplotlib.pyplot with the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: trajectory legends name each robot up to this group size; a larger group
#: gets one entry for all its robots
LEGEND_ROBOTS = 10


def robot_label(i: int, n: int, first: int = 0) -> str | None:
    """Legend label of robot ``i`` of ``n`` (numbered from ``first``)."""
    if n <= LEGEND_ROBOTS:
        return f"robot {i + first}"
    return f"robots {first}-{n - 1 + first}" if i == 0 else None


def save_figure(fig, path: str) -> None:
    """Write ``fig`` as a PNG to ``path`` atomically (a finished file or none)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150, bbox_inches="tight")
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(buf.getvalue())
    os.replace(tmp, path)


def fitness_curves(stats: np.ndarray, path: str, title: str = "") -> None:
    """Best and mean fitness per generation: one faint line per run, the
    across-run mean in bold. ``stats`` (runs, generations, 3) best/mean/std,
    or (runs, generations, 9) with the fitness components
    (``evolution.run.STATS_COLUMNS``): then a second panel shows f2, the
    object's displacement (m), of the best genotype and the population mean:
    whether the object starts to move."""
    plt = pyplot()
    runs, gens, cols = stats.shape
    comps = cols >= 9 and np.isfinite(stats[:, :, 4]).any()
    x = np.arange(1, gens + 1)
    fig, axes = plt.subplots(1, 2 if comps else 1, figsize=(11.0 if comps else 6.4, 4.0), squeeze=False)
    ax = axes[0, 0]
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
    if comps:
        ax = axes[0, 1]
        for r in range(runs):
            ax.plot(x, stats[r, :, 4], color="C2", alpha=0.25 if runs > 1 else 0.9, lw=0.8)
        ax.plot(x, np.nanmean(stats[:, :, 4], 0), color="C2", lw=2, label="best genotype")
        ax.plot(x, np.nanmean(stats[:, :, 7], 0), color="C3", lw=2, label="population mean")
        ax.set_xlabel("generation")
        ax.set_ylabel("$f_2$: object displacement (m, mean over trials)")
        ax.set_title("does the object move?")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left")
    save_figure(fig, path)
    plt.close(fig)


def trajectory(trace, params, path: str, trial: int = 0, title: str = "", shape=None) -> None:
    """Top-down plot of one recorded trial: object outline every few seconds,
    robot paths, start and end poses. ``trace`` from ``run_batch(record=True)``;
    ``shape``: the object's (``SimConfig.shape``; None: the cuboid)."""
    plt = pyplot()
    from matplotlib.patches import Circle, Polygon

    op = np.asarray(trace.obj_pos[trial])
    ot = np.asarray(trace.obj_theta[trial])
    rp = np.asarray(trace.robot_pos[trial])
    rt = np.asarray(trace.robot_theta[trial])
    L, W, r = float(params.obj_length), float(params.obj_width), float(params.robot_radius)
    corners = [np.array([[L, W], [-L, W], [-L, -W], [L, -W]]) / 2] if shape is None else shape.outline
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    every = max(1, len(op) // 10)
    for k in list(range(0, len(op), every)) + [len(op) - 1]:
        c, s = np.cos(ot[k]), np.sin(ot[k])
        for part in corners:
            pts = np.asarray(part) @ np.array([[c, s], [-s, c]]) + op[k]
            ax.add_patch(Polygon(pts, closed=True, fill=False, ec="0.3", alpha=0.25 + 0.75 * k / max(1, len(op) - 1)))
    for i in range(rp.shape[1]):
        ax.plot(rp[:, i, 0], rp[:, i, 1], lw=1, color=f"C{i % 10}", label=robot_label(i, rp.shape[1], first=1))
        for k, a in ((0, 0.4), (len(rp) - 1, 1.0)):
            ax.add_patch(Circle(rp[k, i], r, fill=False, ec=f"C{i % 10}", alpha=a))
            ax.plot([rp[k, i, 0], rp[k, i, 0] + r * np.cos(rt[k, i])], [rp[k, i, 1], rp[k, i, 1] + r * np.sin(rt[k, i])],
                    color=f"C{i % 10}", alpha=a)
    ax.plot(op[:, 0], op[:, 1], "k--", lw=1, label="object centre")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"trial {trial}: {len(op)} steps ({float(params.dt) * len(op):.0f} s)")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    save_figure(fig, path)
    plt.close(fig)


def fig2a(results, path: str, title: str = "") -> None:
    """Success rate per condition with 95 % Wilson intervals, grouped by group
    size as in Fig. 2a: four bars per size (length x mass per robot)."""
    plt = pyplot()
    groups = sorted({r.condition.n_robots for r in results})
    kinds = sorted({(r.condition.length, round(r.condition.mass / r.condition.n_robots, 4)) for r in results})
    fig, ax = plt.subplots(figsize=(max(6.4, 1.3 * len(groups) + 2), 4.0))
    width = 0.8 / len(kinds)
    colors = ["#4477aa", "#88bbee", "#cc6677", "#ee99aa", "#228833", "#99dd88"]
    for j, (L, mpr) in enumerate(kinds):
        xs, ys, lo, hi = [], [], [], []
        for i, n in enumerate(groups):
            rs = [r for r in results if r.condition.n_robots == n and r.condition.length == L
                  and round(r.condition.mass / n, 4) == mpr]
            if not rs:
                continue
            r = rs[0]
            a, b = r.ci
            xs.append(i + (j - (len(kinds) - 1) / 2) * width)
            ys.append(100 * r.rate)
            lo.append(100 * (r.rate - a))
            hi.append(100 * (b - r.rate))
        ax.bar(xs, ys, width * 0.95, yerr=[lo, hi], capsize=2, color=colors[j % len(colors)],
               ec="0.2", lw=0.5, label=f"{100 * L:.0f} cm, {1000 * mpr:.1f} g per robot")
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels([f"{n} robots" for n in groups])
    ax.set_ylabel("successful trials (%)")
    ax.set_ylim(0, 105)
    n_trials = results[0].trials
    ax.set_title(title or f"transport success, {n_trials} trials per condition (95 % Wilson intervals)")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=min(4, len(kinds)))
    save_figure(fig, path)
    plt.close(fig)


def scalability(results, path: str, radius: float = 0.037, title: str = "") -> None:
    """Success rate against group size, one line per object length (mean over
    masses), with the size at which the object length equals the summed robot
    diameters marked (beyond it, robots push robots)."""
    from jaxtransport.analysis.grid import total  # deferred: loading the figures module loads no jax

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    lengths = sorted({r.condition.length for r in results})
    for j, L in enumerate(lengths):
        groups = sorted({r.condition.n_robots for r in results if r.condition.length == L})
        rate, lo, hi = [], [], []
        for n in groups:
            rs = [r for r in results if r.condition.n_robots == n and r.condition.length == L]
            both = total(rs)
            a, b = both.ci
            rate.append(100 * both.rate)
            lo.append(100 * a)
            hi.append(100 * b)
        ax.plot(groups, rate, "o-", color=f"C{j}", label=f"{100 * L:.0f} cm object")
        ax.fill_between(groups, lo, hi, color=f"C{j}", alpha=0.15)
        n_eq = L / (2 * radius)
        ax.axvline(n_eq, color=f"C{j}", ls=":", lw=1)
        ax.text(n_eq, 102, f"L = N x diameter\n(N = {n_eq:.1f})", color=f"C{j}", fontsize=7, ha="center",
                va="bottom")
    ax.set_xlabel("group size N (robots)")
    ax.set_ylabel("successful trials (%), both masses")
    ax.set_ylim(0, 118)
    ax.set_title(title or "scalability: object length / summed robot diameters marked", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    save_figure(fig, path)
    plt.close(fig)


def _box_panel(ax, data, labels, ylabel: str, title: str) -> None:
    """Box plot with the individual trials as jittered dots, y from zero."""
    ax.boxplot(data, tick_labels=labels, showmeans=True)
    for i, d in enumerate(data):
        ax.plot(np.full(len(d), i + 1) + np.linspace(-0.12, 0.12, len(d)), d, ".", color="0.4", alpha=0.6)
    ax.set_ylim(-0.3, max([1.0] + [1.1 * max(d) + 0.3 for d in data if len(d)]))
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(axis="y", alpha=0.3)


def fig2b(tests: dict, path: str, title: str = "") -> None:
    """Box plot of repositioning events per trial (Fig. 2b): single-robot tests
    L, H, R, plus the static / non-static counts of Table 1 (first long side)."""
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(8.0, 3.8), gridspec_kw={"width_ratios": [3, 2]})
    names = [n for n in ("L", "H", "R") if n in tests]
    labels = [f"{n}\n{100 * tests[n]['length']:.0f} cm / {1000 * tests[n]['mass']:.0f} g" for n in names]
    _box_panel(ax, [tests[n]["repositioning"] for n in names], labels, "repositioning events per trial",
               "single robot, 60 s (Fig. 2b)")
    names = [n for n in ("static", "non-static") if n in tests]
    _box_panel(bx, [tests[n]["first_long_side"] for n in names], names, "events on the first long side",
               "30 cm / 600 g (Table 1)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def _condition_ticks(results) -> list[str]:
    """One x tick label per Fig. 2a condition: "N: L cm" over "M g"."""
    return [f"{r.condition.n_robots}: {100 * r.condition.length:.0f} cm\n{1000 * r.condition.mass:.0f} g"
            for r in results]


def has_outcomes(results) -> bool:
    """Whether an evaluation recorded the failure counts :func:`outcomes` draws."""
    return all(r.circling is not None and r.stalemates is not None for r in results)


def detachments(results, path: str, title: str = "") -> None:
    """Mean detachment events per trial in every Fig. 2a condition."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6.4, 0.45 * len(results) + 1.5), 4.0))
    x = np.arange(len(results))
    ax.bar(x, [r.detachments for r in results], color=[f"C{(i // 4) % 10}" for i in range(len(results))], ec="0.2",
           lw=0.5)
    ax.set_xticks(x)
    ax.set_xticklabels(_condition_ticks(results), fontsize=6)
    ax.set_ylabel("detachment events per trial (mean)")
    ax.set_xlabel("condition (robots: object length, mass)")
    ax.set_title(title or f"detachments, {results[0].trials} trials per condition", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    save_figure(fig, path)
    plt.close(fig)


def outcomes(results, path: str, title: str = "") -> None:
    """How the trials of every Fig. 2a condition ended (% of its trials):
    successes, and of the failed trials those that circled (the object
    travelled >= 1 m in all) and those that ended in a stalemate (robots
    on opposite faces); a failed trial can be both. Needs an evaluation
    with events recorded (``circling`` and ``stalemates`` not None)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6.4, 0.55 * len(results) + 1.5), 4.0))
    x = np.arange(len(results))
    w = 0.27
    pct = lambda k, r: 100.0 * k / r.trials  # noqa: E731
    ax.bar(x - w, [pct(r.successes, r) for r in results], w, color="C2", ec="0.2", lw=0.5, label="success")
    ax.bar(x, [pct(r.circling, r) for r in results], w, color="C1", ec="0.2", lw=0.5,
           label="failed: circling (object travelled >= 1 m)")
    ax.bar(x + w, [pct(r.stalemates, r) for r in results], w, color="C3", ec="0.2", lw=0.5,
           label="failed: stalemate (opposite faces)")
    ax.axhline(80, color="0.5", ls=":", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels(_condition_ticks(results), fontsize=6)
    ax.set_ylabel("trials (%)")
    ax.set_ylim(0, 105)
    ax.set_xlabel("condition (robots: object length, mass)")
    ax.set_title(title or f"how the trials ended, {results[0].trials} per condition", fontsize=10)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(axis="y", alpha=0.3)
    save_figure(fig, path)
    plt.close(fig)


def run_comparison(entries, path: str, title: str = "") -> None:
    """Best and mean fitness (left) and the best genotype's f2 (right) against
    env-steps, one colour per run directory; ``entries`` is a list of
    ``(label, stats (runs, generations, 9), env_steps_per_generation)``.
    Faint lines: single runs; bold: the mean over runs."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.0))
    for i, (label, stats, per_gen) in enumerate(entries):
        x = per_gen * np.arange(1, stats.shape[1] + 1)
        c = f"C{i}"
        for r in range(stats.shape[0]):
            axes[0].plot(x, stats[r, :, 0], color=c, alpha=0.2, lw=0.7)
            axes[1].plot(x, stats[r, :, 4], color=c, alpha=0.2, lw=0.7)
        axes[0].plot(x, stats[:, :, 0].mean(0), color=c, lw=2, label=f"{label}: best")
        axes[0].plot(x, stats[:, :, 1].mean(0), color=c, lw=1.5, ls="--", label=f"{label}: mean")
        axes[1].plot(x, np.nanmean(stats[:, :, 4], 0), color=c, lw=2, label=label)
    axes[0].set_ylabel("fitness  $F = f_1 + f_2 - f_3$")
    axes[1].set_ylabel("$f_2$ of the best genotype (m)")
    for ax, loc in zip(axes, ("lower right", "upper left")):
        ax.set_xlabel("env-steps (trials x control steps)")
        ax.grid(alpha=0.3)
        ax.legend(loc=loc, fontsize=8)
    axes[0].set_title(title or "equal-budget comparison")
    axes[1].set_title("does the object move?")
    save_figure(fig, path)
    plt.close(fig)
