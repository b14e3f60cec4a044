"""``jaxtransport figures``: redraw every figure from saved results."""

from __future__ import annotations

import os

from jaxtransport.config import ConfigError


def add(sub) -> None:
    """The ``figures`` command's parser."""
    f = sub.add_parser("figures", help="redraw every figure from saved results (stats, evaluation, behaviour)",
                       description="Walk DIR and redraw fitness.png from stats.csv, fig2a.png / scalability.png "
                       "from evaluation.json, fig2b.png / detachments.png from behaviour.json.")
    f.add_argument("dir")
    f.set_defaults(func=run)


def run(a) -> int:
    from jaxtransport.analysis.grid import ConditionResult
    from jaxtransport.io.rundir import load_stats
    from jaxtransport.io.evaluation import load_evaluation
    from jaxtransport.viz import plots
    from jaxtransport.files import read_json

    if not os.path.isdir(a.dir):
        raise ConfigError(f"{a.dir} is not a directory")
    written = []
    for root, _, files in sorted(os.walk(a.dir)):
        if "stats.csv" in files:
            try:
                stats = load_stats(root, components=True)
            except ValueError as e:
                raise ConfigError(f"{root}/stats.csv is corrupt: {e}") from None
            plots.fitness_curves(stats, os.path.join(root, "fitness.png"))
            written.append(os.path.join(root, "fitness.png"))
        if "evaluation.json" in files:
            meta, results = load_evaluation(root)
            plots.fig2a(results, os.path.join(root, "fig2a.png"))
            written.append(os.path.join(root, "fig2a.png"))
            if plots.has_outcomes(results):
                plots.outcomes(results, os.path.join(root, "outcomes.png"))
                written.append(os.path.join(root, "outcomes.png"))
            if len({r.condition.n_robots for r in results}) > 1:
                plots.scalability(results, os.path.join(root, "scalability.png"))
                written.append(os.path.join(root, "scalability.png"))
        if "behaviour.json" in files:
            d = read_json(os.path.join(root, "behaviour.json"))
            try:
                plots.fig2b(d["tests"], os.path.join(root, "fig2b.png"))
                written.append(os.path.join(root, "fig2b.png"))
                if d.get("detachments"):
                    grid = [ConditionResult.from_dict(c) for c in d["detachments"]]
                    plots.detachments(grid, os.path.join(root, "detachments.png"))
                    written.append(os.path.join(root, "detachments.png"))
            except (KeyError, TypeError, ValueError) as e:
                raise ConfigError(f"{root}/behaviour.json is not a behaviour result: {e}") from None
    if not written:
        raise ConfigError(f"{a.dir} holds no stats.csv, evaluation.json or behaviour.json")
    for w in written:
        print(f"wrote {w}")
    return 0
