"""The example scripts (scripts/) on tiny settings: they run, write what they
say, keep finished results, and refuse bad input with exit code 2."""

from __future__ import annotations

import json
import os

import numpy as np

from tests.test_cli_eval import _script


def test_sweep_mass_writes_one_row_per_condition(tmp_path, capsys):
    sweep = _script("sweep_mass")
    out = str(tmp_path / "sweep")
    args = ["--groups", "3", "--masses", "0.1,0.2", "--lengths", "0.3", "--trials", "2", "--steps", "20",
            "--out", out]
    assert sweep(args) == 0
    d = json.load(open(os.path.join(out, "sweep.json")))
    assert [(c["n_robots"], round(c["mass"], 3)) for c in d["conditions"]] == [(3, 0.3), (3, 0.6)]
    assert all(c["trials"] == 2 for c in d["conditions"]) and "packaged champion" in d["source"]
    assert os.path.getsize(os.path.join(out, "sweep.png")) > 0
    rows = open(os.path.join(out, "sweep.csv")).read().splitlines()
    assert rows[0].startswith("n_robots,length,mass,mass_per_robot") and len(rows) == 3
    before = open(os.path.join(out, "sweep.json")).read()
    assert sweep(args) == 2  # a finished sweep is kept
    assert open(os.path.join(out, "sweep.json")).read() == before
    assert sweep(["--masses", "-0.1", "--out", str(tmp_path / "bad")]) == 2
    assert "masses and lengths must be > 0" in capsys.readouterr().err


def test_custom_controller_is_a_policy_the_grid_runs(tmp_path):
    script = _script("custom_controller")
    out = str(tmp_path / "custom")
    assert script(["--groups", "3", "--trials", "2", "--steps", "30", "--out", out]) == 0
    d = json.load(open(os.path.join(out, "custom_controller.json")))
    assert len(d["scripted"]) == len(d["champion"]) == 4 and d["theta"] == [0.05, 20.0, 40.0]
    assert script(["--theta", "1,2", "--groups", "3"]) == 2


def test_custom_controller_steers_to_the_object_and_backs_off_when_stuck():
    """The scripted policy's decisions, by hand: object seen on the right ->
    left wheel faster; pushing without moving for longer than the patience ->
    reverse (the repositioning phase)."""
    import runpy

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    mod = runpy.run_path(os.path.join(root, "scripts", "custom_controller.py"))
    th = mod["_prepare"](np.array([0.05, 2.0, 4.0], np.float32), False)
    state = mod["_init"](th, 1, (1,))
    x = np.zeros((15, 1, 1), np.float32)
    x[10] = 0.9  # camera right only
    state, w = mod["_act"](th, state, x, None, 0.13)
    assert w[0, 0, 0] > w[1, 0, 0]  # turns right
    x = np.zeros((15, 1, 1), np.float32)
    x[0] = x[7] = 0.9  # front IR: touching
    x[8:11] = 1.0  # object fills the view
    wheels = []
    for _ in range(4):
        state, w = mod["_act"](th, state, x, None, 0.13)  # no forward optic flow: stuck
        wheels.append(np.asarray(w)[:, 0, 0])
    assert np.allclose(wheels[0], 1.0) and np.allclose(wheels[1], 1.0)  # pushes through the patience
    assert wheels[3][0] < 0 and wheels[3][1] < 0  # then reverses
