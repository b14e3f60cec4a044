"""cli/behaviour.py: ``jaxtransport behaviour`` refuses bad input in one line (exit 2).
The command end to end: tests/cli/test_evaluate.py (a tiny run)."""

import os

import pytest


@pytest.mark.parametrize("argv, message", [
    (["behaviour", "words.json"], "words.json: the genotypes are not an array of numbers"),
    (["behaviour", "ok.npy", "--trials", "0"], "trials"),
    (["behaviour", "ok.npy", "--grid-trials", "-1"], "--grid-trials >= 0"),
    (["behaviour", "ok.npy", "--world", "success_distance=3"], "success_distance is set per trial"),
])
def test_behaviour_refuses_bad_input(genotype_files, refused, argv, message):
    refused(argv, message)
    assert not os.path.exists("behaviour")
