"""scripts/: every script says what it shows and is run by a test; the
jitted evolution script (the library API) resumes to the same bits."""

from __future__ import annotations

import ast
import glob
import os
import re

import numpy as np

from tests._scripts import ROOT, script_main


def _scripts() -> list[str]:
    return sorted(glob.glob(os.path.join(ROOT, "scripts", "*.py")) +
                  glob.glob(os.path.join(ROOT, "scripts", "research", "*.py")))


def test_every_script_has_a_docstring_and_a_test():
    tests = "".join(open(p).read() for p in glob.glob(os.path.join(ROOT, "tests", "**", "*.py"), recursive=True))
    run_by_tests = set(re.findall(r'script(?:_main)?\("([a-z_]+)"\)', tests))
    missing_doc, untested = [], []
    for path in _scripts():
        name = os.path.basename(path)[:-3]
        doc = ast.get_docstring(ast.parse(open(path).read()))
        if not doc or len(doc.split()) < 12:
            missing_doc.append(name)
        if name not in run_by_tests:
            untested.append(name)
    assert len(_scripts()) >= 10
    assert not missing_doc, f"scripts without a docstring that says what they show: {missing_doc}"
    assert not untested, f"scripts no test runs: {untested}"


def test_example_scripts_say_how_long_they_take():
    for path in glob.glob(os.path.join(ROOT, "scripts", "*.py")):
        doc = ast.get_docstring(ast.parse(open(path).read()))
        assert re.search(r"\d\s*(s|min|minutes?|seconds?|hours?)\b", doc), f"{path}: say how long it takes"


def test_evolve_script_resumes_to_the_same_bits(tmp_path, capsys):
    """Two generations in one call, and one then a resumed second: the same
    stats.csv and populations; another config in the same directory is
    refused (exit 2) and the run is kept."""
    main = script_main("evolve")
    small = ["--population", "10", "--trials", "2", "--steps", "15", "--chunk", "1"]
    whole, parts = str(tmp_path / "whole"), str(tmp_path / "parts")
    assert main(small + ["--generations", "2", "--out", whole]) == 0
    assert main(small + ["--generations", "1", "--out", parts]) == 0
    assert main(small + ["--generations", "2", "--out", parts]) == 0
    assert "resuming" in capsys.readouterr().out
    assert open(os.path.join(whole, "stats.csv")).read() == open(os.path.join(parts, "stats.csv")).read()
    a, b = np.load(os.path.join(whole, "checkpoint.npz")), np.load(os.path.join(parts, "checkpoint.npz"))
    assert np.array_equal(a["populations"], b["populations"]) and int(b["next_generation"]) == 2
    lines = open(os.path.join(whole, "stats.csv")).read().splitlines()
    assert lines[0].startswith("run,generation,best,mean,std") and len(lines) == 3
    assert os.path.getsize(os.path.join(whole, "fitness.png")) > 0
    before = open(os.path.join(parts, "stats.csv")).read()
    assert main(["--population", "12", "--trials", "2", "--steps", "15", "--generations", "3", "--out", parts]) == 2
    assert "another config" in capsys.readouterr().err
    assert open(os.path.join(parts, "stats.csv")).read() == before
    assert main(["--generations", "0"]) == 2
