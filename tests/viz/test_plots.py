"""viz/plots.py: every figure is drawn from saved-result shapes and written
as a PNG (atomically, no temporary left), without jax."""

import os

import numpy as np

from jaxtransport.analysis.grid import ConditionResult, fig2a_conditions
from jaxtransport.viz import plots

PNG = b"\x89PNG\r\n\x1a\n"


def _results(groups=(3, 4), stalemates=None):
    return [ConditionResult(c, trials=10, successes=i % 11, successes_long=i % 6, trials_long=5, mean_time_s=30.0,
                            mean_displacement=0.5, detachments=0.25, stalemates=stalemates, circling=stalemates)
            for i, c in enumerate(fig2a_conditions(groups))]


def _is_png(path):
    return open(path, "rb").read(8) == PNG and not [f for f in os.listdir(os.path.dirname(path)) if ".tmp" in f]


def test_fitness_curves_with_and_without_the_components(tmp_path):
    stats = np.random.default_rng(0).normal(size=(2, 5, 9))
    plots.fitness_curves(stats, str(tmp_path / "f9.png"))
    plots.fitness_curves(stats[..., :3], str(tmp_path / "f3.png"))  # a run from before the components
    assert _is_png(str(tmp_path / "f9.png")) and _is_png(str(tmp_path / "f3.png"))


def test_grid_figures(tmp_path):
    res = _results()
    for name, draw in (("fig2a", plots.fig2a), ("scalability", plots.scalability), ("detach", plots.detachments)):
        draw(res, str(tmp_path / f"{name}.png"))
        assert _is_png(str(tmp_path / f"{name}.png")), name
    assert not plots.has_outcomes(res) and plots.has_outcomes(_results(stalemates=1))
    plots.outcomes(_results(stalemates=1), str(tmp_path / "outcomes.png"))
    assert _is_png(str(tmp_path / "outcomes.png"))
