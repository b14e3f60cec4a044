"""The notebooks in notebooks/ run end to end on CPU with small sizes."""

import os
import runpy

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NOTEBOOKS = sorted(f for f in os.listdir(os.path.join(ROOT, "notebooks")) if f.endswith(".py"))


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs(name, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("NB_STEPS", "40")
    monkeypatch.setenv("NB_OUT", str(tmp_path))
    runpy.run_path(os.path.join(ROOT, "notebooks", name), run_name="__main__")
    assert "object displacement" in capsys.readouterr().out
    assert (tmp_path / "trajectory.png").stat().st_size > 1000
