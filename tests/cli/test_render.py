"""cli/render.py: ``jaxtransport render`` refuses bad input in one line (exit 2).
The command end to end: tests/cli/test_evaluate.py (a tiny run)."""

import os

import pytest


@pytest.mark.parametrize("argv, message", [
    (["render", "bad.json"], "bad.json is corrupt"),
    (["render", "ok.npy", "--groups", "65"], "--groups must be in 1..64"),
    (["render", "ok.npy", "--groups", "3", "--robot", "3"], "--robot"),
    (["render", "ok.npy", "--groups", "2", "--length", "-1"], "obj_length"),
    (["render", "ok.npy", "--groups", "2", "--world", "success_distance=3"], "success_distance is set per trial"),
    (["render", "ok.npy", "--groups", "2", "--world", "mu_contact=x"], "NAME=VALUE"),
    (["render", "packaged:nope"], "unknown packaged controller 'nope'"),
    (["render", "ok.npy", "--object", "polygon:0,0;0,1;1,0"], "clockwise"),
    (["render", "ok.npy", "--object", "l-shape:0.3,0.2"], "l-shape takes 3 numbers"),
    (["render", "ok.npy", "--object", "disc:1.3", "--side", "short"], "the 2.20 m arena"),
])
def test_render_refuses_bad_input(genotype_files, refused, argv, message):
    refused(argv, message)
    assert not os.path.exists("render")
