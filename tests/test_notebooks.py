"""The notebooks in notebooks/ run end to end on CPU with small sizes."""

import os
import runpy

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NOTEBOOKS = sorted(f for f in os.listdir(os.path.join(ROOT, "notebooks")) if f.endswith(".py"))


#: the longer notebook (an evolution, a grid, a render) is a slow check
SLOW = {"transport_study.py"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in NOTEBOOKS])
def test_notebook_runs(name, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("NB_STEPS", "40")
    monkeypatch.setenv("NB_SMALL", "1")
    monkeypatch.setenv("NB_OUT", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    runpy.run_path(os.path.join(ROOT, "notebooks", name), run_name="__main__")
    assert "object displacement" in capsys.readouterr().out
    for png in FIGURES[name]:
        assert (tmp_path / png).stat().st_size > 1000, png


FIGURES = {
    "explore_simulator.py": ["trajectory.png"],
    "transport_study.py": ["champion.png", "render.png", "render.gif", "fig2a.png", "fig2b.png", "run/fitness.png"],
}


def test_every_notebook_is_checked():
    assert sorted(FIGURES) == NOTEBOOKS
