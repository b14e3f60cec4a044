"""Fixtures of the command-line tests: a folder of good and bad genotype
files, and the check that a command refuses its input in one line with exit
code 2."""

import json

import numpy as np
import pytest

from jaxtransport.cli import main


@pytest.fixture
def genotype_files(tmp_path, monkeypatch):
    """The working directory holds short.npy (10 genes), ok.npy (165),
    nogenes.json, two.json (an --init-from file of 2), words.json and a
    corrupt bad.json."""
    monkeypatch.chdir(tmp_path)
    np.save("short.npy", np.zeros(10))
    np.save("ok.npy", np.full(165, 0.5))
    json.dump({"score": 1}, open("nogenes.json", "w"))
    json.dump({"genotypes": [[0.5] * 165] * 2}, open("two.json", "w"))
    json.dump({"genotype": ["a"] * 165}, open("words.json", "w"))
    open("bad.json", "w").write("{")
    return tmp_path


@pytest.fixture
def refused(capsys):
    """``refused(argv, message)``: the command exits 2 with one line
    ``jaxtransport: error: ...`` that contains ``message``."""
    def check(argv, message):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and err.startswith("jaxtransport: error:"), (argv, err)
        assert len(err.strip().splitlines()) == 1, err
    return check
