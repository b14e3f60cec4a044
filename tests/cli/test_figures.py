"""cli/figures.py: ``jaxtransport figures`` redraws the figures of saved
results and refuses a folder with none."""

import os
import shutil

from jaxtransport.cli import main
from tests._scripts import ROOT


def test_figures_redraws_fitness_from_stats(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(os.path.join(ROOT, "tests", "data", "run-mu035", "stats.csv"), run / "stats.csv")
    assert main(["figures", str(tmp_path)]) == 0
    assert f"wrote {run / 'fitness.png'}" in capsys.readouterr().out
    assert open(run / "fitness.png", "rb").read(4) == b"\x89PNG"


def test_figures_refuses_a_folder_without_results(tmp_path, refused):
    refused(["figures", str(tmp_path)], "holds no stats.csv, evaluation.json or behaviour.json")
    refused(["figures", str(tmp_path / "nowhere")], "is not a directory")
    (tmp_path / "behaviour.json").write_text("{}")
    refused(["figures", str(tmp_path)], "is not a behaviour result")
