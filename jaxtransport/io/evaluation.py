"""Evaluation results (the Fig. 2a grid and other conditions) written to a
directory and read back (``evaluation.json``, ``evaluation.csv``)."""

from __future__ import annotations

import os

from jaxtransport.analysis.grid import ConditionResult
from jaxtransport.config import ConfigError, default_params
from jaxtransport.files import read_json, write_csv, write_json


def write_evaluation(out_dir: str, results: list[ConditionResult], meta: dict) -> list[str]:
    """evaluation.json, evaluation.csv, fig2a.png, (events recorded)
    outcomes.png and (more than one group size) scalability.png in
    ``out_dir``. Returns the file names."""
    from jaxtransport.viz import plots

    rows = [r.as_dict() for r in results]
    write_json(os.path.join(out_dir, "evaluation.json"), {**meta, "conditions": rows})
    header = list(rows[0].keys())
    write_csv(os.path.join(out_dir, "evaluation.csv"), header, [[("" if r[h] is None else r[h]) for h in header]
                                                                 for r in rows])
    names = ["evaluation.json", "evaluation.csv", "fig2a.png"]
    plots.fig2a(results, os.path.join(out_dir, "fig2a.png"), title=meta.get("title", ""))
    if plots.has_outcomes(results):
        plots.outcomes(results, os.path.join(out_dir, "outcomes.png"))
        names.append("outcomes.png")
    if len({r.condition.n_robots for r in results}) > 1:
        radius = float(default_params().robot_radius)
        plots.scalability(results, os.path.join(out_dir, "scalability.png"), radius=radius)
        names.append("scalability.png")
    return names


def load_evaluation(path: str) -> tuple[dict, list[ConditionResult]]:
    """Load an evaluation.json (or the directory holding it) back."""
    if os.path.isdir(path):
        path = os.path.join(path, "evaluation.json")
    d = read_json(path)
    try:
        results = [ConditionResult.from_dict(c) for c in d["conditions"]]
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{path} is not an evaluation result: {e}") from None
    return d, results

