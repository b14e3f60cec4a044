"""The example scripts (scripts/) on tiny settings: they run, write what they
say, keep finished results, and refuse bad input with exit code 2."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

from tests._scripts import ROOT, script, script_main


def test_sweep_mass_writes_one_row_per_condition(tmp_path, capsys):
    sweep = script_main("sweep_mass")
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

def test_evaluate_shapes_writes_a_row_per_object_and_condition(tmp_path, capsys):
    shapes = script_main("evaluate_shapes")
    out = str(tmp_path / "shapes")
    args = ["packaged:paper", "--objects", "disc,L", "--groups", "3", "--trials", "1", "--steps", "10", "--out", out]
    assert shapes(args) == 0
    d = json.load(open(os.path.join(out, "shapes.json")))
    assert [(s["object"], s["trials"]) for s in d["summary"]] == [("disc", 2), ("L", 2)]
    assert {c["object"] for c in d["conditions"]} == {"disc", "L"} and d["objects"]["L"] == "l-shape:0.3,0.2,0.06"
    assert "evaluate_shapes.py" in d["command"] and os.path.getsize(os.path.join(out, "shapes.png")) > 0
    assert len(open(os.path.join(out, "shapes.csv")).read().splitlines()) == 1 + 4
    assert shapes(args) == 2  # a finished result is kept
    # --events: detachments, stalemates (opposed contact normals) and circling per condition
    assert shapes(args[:-1] + [out + "-events", "--events"]) == 0
    header, *lines = open(os.path.join(out + "-events", "shapes.csv")).read().splitlines()
    assert header.endswith(",detachments_per_trial,stalemates,circling,cornered") and len(lines) == 4
    for c in json.load(open(os.path.join(out + "-events", "shapes.json")))["conditions"]:
        assert 0 <= c["stalemates"] <= c["trials"] - c["successes"]
        assert 0 <= c["cornered"] <= c["trials"] - c["successes"] and (c["object"] == "L" or c["cornered"] == 0)
    assert shapes(["--objects", "blob", "--out", str(tmp_path / "bad")]) == 2
    assert "unknown blob" in capsys.readouterr().err

def test_custom_controller_is_a_policy_the_grid_runs(tmp_path):
    controller = script_main("custom_controller")
    out = str(tmp_path / "custom")
    assert controller(["--groups", "3", "--trials", "2", "--steps", "30", "--out", out]) == 0
    d = json.load(open(os.path.join(out, "custom_controller.json")))
    assert len(d["scripted"]) == len(d["champion"]) == 4 and d["theta"] == [0.05, 20.0, 40.0]
    assert controller(["--theta", "1,2", "--groups", "3"]) == 2

@pytest.mark.slow
def test_custom_controller_evolves_with_the_ga(tmp_path):
    """--evolve: the user's controller (3 genes, named as module:ATTRIBUTE)
    evolves through the library API and its evolved theta is evaluated (the
    ES on a user's controller: notebooks/4_your_own_controller.ipynb)."""
    controller = script_main("custom_controller")
    for algo in ("ga",):
        out = str(tmp_path / algo)
        assert controller(["--groups", "3", "--trials", "1", "--steps", "10", "--evolve", "2", "--population", "4",
                           "--algorithm", algo, "--out", out]) == 0
        d = json.load(open(os.path.join(out, "custom_controller.json")))["evolved"]
        assert len(d["genes"]) == 3 and 0 <= d["theta"][0] <= 0.2 and 1 <= d["theta"][1] <= 60
        cfg = json.load(open(os.path.join(out, "run", "config.json")))["config"]
        assert cfg["controller"] == "custom_controller:EVOLVABLE" and cfg["algorithm"] == algo
    assert controller(["--evolve", "2", "--groups", "3"]) == 2  # a run directory needs --out


def test_custom_controller_steers_to_the_object_and_backs_off_when_stuck():
    """The scripted policy's decisions, by hand: object seen on the right ->
    left wheel faster; pushing without moving for longer than the patience ->
    reverse (the repositioning phase)."""
    mod = script("custom_controller")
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

def _profile_trace(done_at=None):
    """A hand-made trace: the object turned 90 deg (its length along world y),
    moving 1 cm per step in steps 0-2, then still. Robot 0 on the -y long face
    (object frame x +0.05, +0.07 in step 2, past its end at a corner in step
    3), robot 1 at the +x short end, robot 2 at a corner, touching only
    robot 0 (a second row) in step 2."""
    t, n = 5, 3
    obj_pos = np.array([[0.0, 0.01 * min(k, 3)] for k in range(t)])
    rel = np.repeat(np.array([[[0.067, 0.05], [0.0, 0.19], [-0.067, -0.16]]]), t, axis=0)
    rel[2, 0] = [0.067, 0.07]
    rel[3, 0] = [0.067, -0.17]
    touch = np.zeros((t, n), bool)
    touch[:, 0] = True
    touch[1:3, 1] = True
    touch_robot = np.zeros((t, n, n), bool)
    touch_robot[2, 0, 2] = touch_robot[2, 2, 0] = True
    done = np.zeros(t, bool)
    if done_at is not None:
        done[done_at:] = True
    # robot 0 heads along world -x, into the -y face (its inward normal, the
    # object's +y, is world -x); robot 1 along world +x, across the +x end
    # (whose inward normal is world -y): not head-on
    theta = np.tile(np.array([np.pi, 0.0, 0.0]), (t, 1))
    return {"obj_pos": obj_pos, "obj_theta": np.full(t, np.pi / 2), "robot_pos": obj_pos[:, None, :] + rel,
            "robot_theta": theta, "touch_object": touch, "touch_robot": touch_robot, "done": done}

def test_contact_profile_by_hand(tmp_path, capsys):
    mod = script("contact_profile")
    prof = mod["contact_profile"](_profile_trace(), 0.30, 0.06, 0.13, 0.005)
    assert prof["moving_steps"] == 3 and prof["displacement"] == 0.03
    assert prof["path"] == 0.03 and prof["turn_deg"] == 0.0
    # pushed round a quarter circle of radius 0.5 m while turning with it: path pi / 4 m, +90 deg
    arc = dict(_profile_trace())
    a = np.linspace(0.0, np.pi / 2, 5)
    arc["obj_pos"] = 0.5 * np.stack([np.sin(a), 1 - np.cos(a)], -1)
    arc["obj_theta"] = np.pi / 2 + a
    got = mod["contact_profile"](arc, 0.30, 0.06, 0.13, 0.005)
    assert abs(got["path"] - 0.5 * 4 * 2 * np.sin(np.pi / 16)) < 1e-3 and got["turn_deg"] == 90.0
    assert got["displacement"] == round(0.5 * np.sqrt(2), 3)
    # the steps after the trial ended do not count
    assert mod["contact_profile"](_profile_trace(done_at=2), 0.30, 0.06, 0.13, 0.005)["path"] == 0.02
    # a trace with its start (render from 0.8.5): the first step, 1 cm before the first pose, counts too
    started = {**_profile_trace(), "obj_start": np.array([0.0, -0.01])}
    got = mod["contact_profile"](started, 0.30, 0.06, 0.13, 0.005)
    assert (got["displacement"], got["path"]) == (0.04, 0.04)
    assert prof["touching_histogram"] == [0, 1, 2, 0]  # steps 1, 2: robots 0 and 1; step 3: robot 0
    assert prof["second_row_steps"] == 1
    r0, r1, r2 = prof["robots"]
    # the face it touches most, the median over those steps only (all three: 0.05)
    assert (r0["face"], r0["x"], r0["y"], r0["touching_steps"]) == ("-y", 0.06, -0.067, 3)
    assert r0["faces"] == {"-y": 2, "corner": 1}
    assert (r1["face"], r1["x"], r1["touching_steps"]) == ("+x", 0.19, 2)
    assert r2["face"] is None and mod["face_of"](-0.16, 0.067, 0.30, 0.06) == "corner"
    assert [r["second_row_steps"] for r in prof["robots"]] == [0, 0, 1]
    # while it moves (steps 1-3): robot 0 three times head-on (at the corner in
    # step 3 it still heads into the -y face), robot 1 twice across: 3 of 5;
    # over the trial robot 0 touches in all 5 steps: 5 of 7
    assert prof["head_on_moving"] == 0.6 and prof["head_on_all"] == round(5 / 7, 3)
    old = {k: v for k, v in _profile_trace().items() if k != "robot_theta"}  # a trace without headings
    assert mod["contact_profile"](old, 0.30, 0.06, 0.13, 0.005)["head_on_all"] is None
    # the trial ended after step 1 -> 2: later steps do not count
    assert mod["contact_profile"](_profile_trace(done_at=2), 0.30, 0.06, 0.13, 0.005)["touching_histogram"] == [0, 0, 2, 0]

    d = tmp_path / "render"
    d.mkdir()
    np.savez(d / "trial.npz", **_profile_trace())
    (d / "trial.json").write_text(json.dumps({"command": "jaxtransport render", "render": {"length": 0.3}}))
    assert mod["main"]([str(d), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["touching_histogram"] == [0, 1, 2, 0]
    assert mod["main"]([str(tmp_path / "nothing")]) == 2
    assert "trial.json not found" in capsys.readouterr().err
    np.savez(d / "trial.npz", obj_pos=np.zeros((3, 2)))
    assert mod["main"]([str(d)]) == 2
    assert "not a render trace" in capsys.readouterr().err

@pytest.mark.slow
def test_lineage_attributes_genotypes_to_the_pooled_sources(tmp_path, capsys):
    """scripts/research/lineage.py: by hand, the distance to each lineage's nearest
    start row and the 'mixed' rule; on a pooled run, the first best genotype
    is one of the start rows (distance 0 to its own lineage)."""
    from jaxtransport.cli import main as cli

    mod = script("lineage")
    init = np.array([[0, 0], [1, 0], [0, 3], [0, 4]], np.float32)  # lineage 0: rows 0-1, lineage 1: rows 2-3
    d = mod["lineage_distances"](np.array([[1, 1], [0, 1.5]], np.float32), init, [2, 2])
    np.testing.assert_allclose(d, [[1.0, np.sqrt(5)], [1.5, 1.5]], rtol=1e-6)
    assert list(mod["attribute"](d, 1.1)) == [0, -1]  # the second is as near to both: mixed
    tiny = ["--trial-set", "fig2a", "--group-sizes", "3,6", "--population", "4", "--trials", "8", "--steps", "2",
            "--generations", "2", "--no-progress"]
    a, b, pooled = (str(tmp_path / x) for x in ("a", "b", "pooled"))
    assert cli(["evolve", *tiny, "--seed", "1", "--out", a]) == 0
    assert cli(["evolve", *tiny, "--seed", "2", "--out", b]) == 0
    assert cli(["evolve", *tiny, "--seed", "3", "--init-from", f"{a},{b}", "--out", pooled]) == 0
    out = str(tmp_path / "lineage")
    assert mod["main"]([pooled, "--out", out]) == 0
    s = json.load(open(os.path.join(out, "lineage.json")))
    assert s["rows_per_source"] == [2, 2] and s["generations"] == 2
    assert sum(s["last_population"]["lineage"][0].values()) == 4
    rows = open(os.path.join(out, "lineage.csv")).read().splitlines()
    assert rows[0] == "run,generation,lineage,distance_a,distance_b" and len(rows) == 3
    first = rows[1].split(",")
    assert min(float(first[3]), float(first[4])) == 0.0 and first[2] == ("a" if float(first[3]) == 0 else "b")
    assert os.path.getsize(os.path.join(out, "lineage.png")) > 0
    capsys.readouterr()
    assert mod["main"]([a, "--out", str(tmp_path / "bad")]) == 2
    assert "did not start from pooled populations" in capsys.readouterr().err
    assert mod["main"]([pooled, "--margin", "0.5", "--out", str(tmp_path / "bad")]) == 2

def test_ranking_blocks_by_hand(tmp_path, capsys):
    """Mean and best first-round successes per run and block of generations,
    counted by hand; pooled selections keep their directories apart; bad
    input exits 2 and says why."""
    rb = script_main("ranking_blocks")
    head = "run,generation,successes,trials,same_as\n"
    rows = ["0,10,4,8,", "0,12,6,8,", "0,14,2,8,0/12", "0,16,8,8,", "1,10,1,8,", "1,16,3,8,", "0,18,7,8,"]
    (tmp_path / "champion_ranking.csv").write_text(head + "\n".join(rows) + "\n")
    assert rb([str(tmp_path), "--generations", "10-17", "--blocks", "2", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    # width 4: 10-13 and 14-17; generation 18 is outside the range
    assert r["blocks"] == [[10, 13], [14, 17]] and r["trials"] == 8
    assert r["runs"]["0"] == [{"mean": 5.0, "best": 6, "candidates": 2}, {"mean": 5.0, "best": 8, "candidates": 2}]
    assert r["runs"]["1"] == [{"mean": 1.0, "best": 1, "candidates": 1}, {"mean": 3.0, "best": 3, "candidates": 1}]
    assert rb([str(tmp_path / "champion_ranking.csv"), "--blocks", "3"]) == 0  # 10-18: 10-12, 13-15, 16-18
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "| run | 10-12 | 13-15 | 16-18 |" and out[2] == "| 0 | 5.0 / 6 | 2.0 / 2 | 7.5 / 8 |"
    assert out[3] == "| 1 | 1.0 / 1 | - | 3.0 / 3 |"
    # --distinct: generation 14 (a copy of 12) left out
    assert rb([str(tmp_path), "--generations", "10-17", "--blocks", "2", "--distinct", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"]["0"][1] == {"mean": 8.0, "best": 8, "candidates": 1}

    pooled = tmp_path / "pooled"
    pooled.mkdir()
    (pooled / "champion_ranking.csv").write_text("run_dir,run,generation,successes,trials\na,0,1,2,4\nb,0,1,3,4\n")
    assert rb([str(pooled), "--json"]) == 0
    assert set(json.loads(capsys.readouterr().out)["runs"]) == {"a:0", "b:0"}

    (tmp_path / "bad.csv").write_text("x,y\n1,2\n")
    cases = [([str(tmp_path / "nowhere")], "does not exist"), ([str(tmp_path / "bad.csv")], "not a champion"),
             ([str(tmp_path), "--generations", "30-40"], "no candidate"),
             ([str(tmp_path), "--blocks", "0"], "at least 1")]
    for argv, msg in cases:
        assert rb(argv) == 2
        assert msg in capsys.readouterr().err

@pytest.mark.slow
def test_behaviour_screen_tests_each_generations_best_in_its_world(tmp_path, capsys):
    """scripts/research/behaviour_screen.py: the flags by hand; on a committed run, the
    row of one generation equals the single-robot tests of that generation's
    best genotype in the run's world (mu_contact 0.35); a finished screen is
    kept and a range outside the run is refused."""
    from jaxtransport.analysis import behaviour
    from jaxtransport.analysis.grid import evaluate_grid
    from jaxtransport.io.sources import load_run_history, run_world

    mod = script("behaviour_screen")
    row = {"H_first_long": 1.5, "L_first_long": 1.0, "R_first_long": 0.2, "static_first_long": 1.0,
           "non-static_first_long": 0.2}
    assert mod["flags"](row, 0.5, 0.2) == (True, True)
    assert mod["flags"]({**row, "L_first_long": 1.1, "non-static_first_long": 0.3}, 0.5, 0.2) == (False, False)
    run = os.path.join(ROOT, "tests", "data", "run-mu035")
    out = str(tmp_path / "screen")
    args = [run, "--generations", "116-116", "--runs", "0", "--trials", "1", "--out", out, "--no-progress"]
    assert mod["main"](args) == 0
    assert "1 genotypes, 1 trials per test, hand: pushing" in capsys.readouterr().out
    d = json.load(open(os.path.join(out, "screen.json")))
    assert [(r["run"], r["generation"]) for r in d["rows"]] == [(0, 116)] and d["hand"] == "pushing"
    best, _ = load_run_history(run)
    assert run_world(run) == {"mu_contact": 0.35}
    want = behaviour.summarize(behaviour.single_robot_tests(best[0, 116], trials=1, world=run_world(run)))
    got = d["rows"][0]
    for w in want:
        assert got[f"{w['test']}_first_long"] == w["first_long_side_mean"]
        assert got[f"{w['test']}_contact_s"] == w["contact_s_mean"]
    lines = open(os.path.join(out, "screen.csv")).read().splitlines()
    assert lines[0].startswith("run_dir,run,generation,best_fitness,L_first_long") and len(lines) == 2
    assert os.path.getsize(os.path.join(out, "screen.png")) > 0
    before = open(os.path.join(out, "screen.json")).read()
    assert mod["main"](args) == 2 and "already holds a result" in capsys.readouterr().err
    assert open(os.path.join(out, "screen.json")).read() == before
    assert mod["main"]([run, "--generations", "100-200", "--out", str(tmp_path / "bad")]) == 2
    assert "outside" in capsys.readouterr().err and not os.path.exists(str(tmp_path / "bad"))
    assert mod["main"]([run, "--grid-trials", "1", "--grid-groups", "0", "--out", str(tmp_path / "bad")]) == 2
    assert "group sizes" in capsys.readouterr().err and not os.path.exists(str(tmp_path / "bad"))
    # with the grid: its success is the grid's of that genotype, in the run's world
    grid_out = str(tmp_path / "grid")
    assert mod["main"](args[:-3] + ["--grid-trials", "2", "--grid-groups", "3", "--out", grid_out, "--no-progress"]) == 0
    assert "of 4 conditions at >= 80 %" in capsys.readouterr().out
    row = json.load(open(os.path.join(grid_out, "screen.json")))["rows"][0]
    grid = evaluate_grid(best[0, 116], groups=(3,), trials=2, record_events=False, world={"mu_contact": 0.35})
    assert row["fig2a_success"] == sum(c.successes for c in grid) / 8
    assert row["fig2a_conditions_80"] == sum(c.rate >= 0.8 for c in grid)
    assert row["static_first_long"] == got["static_first_long"]  # the tests unchanged by the grid
    assert os.path.getsize(os.path.join(grid_out, "transport.png")) > 0

def test_behaviour_screen_resumes_an_interrupted_screen(tmp_path, capsys):
    """scripts/research/behaviour_screen.py: rows already in screen-partial.json are
    kept (not recomputed), the rest are computed as in one go, the file goes
    once screen.json is written; a partial screen with other settings is
    refused and left as it was."""
    mod = script("behaviour_screen")
    run = os.path.join(ROOT, "tests", "data", "run-mu035")
    args = [run, "--generations", "116-117", "--stride", "1", "--runs", "0", "--trials", "1", "--no-progress"]
    whole = str(tmp_path / "whole")
    assert mod["main"](args + ["--out", whole]) == 0
    want = json.load(open(os.path.join(whole, "screen.json")))
    assert not os.path.exists(os.path.join(whole, mod["PARTIAL"]))
    settings = {k: v for k, v in want.items() if k not in ("rows", "command")}
    part = tmp_path / "part"
    part.mkdir()
    first = {**want["rows"][0], "best_fitness": -1.0}  # a marker: a kept row is not recomputed
    with open(part / mod["PARTIAL"], "w") as f:
        json.dump({"settings": settings, "rows": [first]}, f)
    capsys.readouterr()
    assert mod["main"](args + ["--out", str(part)]) == 0
    got = json.load(open(part / "screen.json"))["rows"]
    assert got[0] == first and got[1] == want["rows"][1]
    assert not (part / mod["PARTIAL"]).exists()
    other = tmp_path / "other"
    other.mkdir()
    kept = json.dumps({"settings": {**settings, "trials": 2}, "rows": [first]})
    (other / mod["PARTIAL"]).write_text(kept)
    assert mod["main"](args + ["--out", str(other)]) == 2
    err = capsys.readouterr().err
    assert "interrupted screen" in err and "other settings (trials 2 there" in err
    assert (other / mod["PARTIAL"]).read_text() == kept and not (other / "screen.json").exists()
    # a partial screen with its settings but no readable rows (hand-edited): refused, kept as it was
    for bad in ({"settings": settings}, {"settings": settings, "rows": [{"run": 0}]}):
        (other / mod["PARTIAL"]).write_text(json.dumps(bad))
        assert mod["main"](args + ["--out", str(other)]) == 2
        assert "has no readable rows" in capsys.readouterr().err
        assert json.loads((other / mod["PARTIAL"]).read_text()) == bad

@pytest.mark.slow
def test_retest_genotypes_reruns_the_tests_with_and_without_the_backward_flow(tmp_path, capsys, monkeypatch):
    """scripts/research/retest_genotypes.py: each stage is the genotype's own test in
    the run's world (the table's numbers equal the library's), a second call
    reuses every stage, and other settings or an unknown run are refused."""
    from jaxtransport.analysis import behaviour
    from jaxtransport.analysis.grid import evaluate_grid, total
    from jaxtransport.io.sources import load_run_history, run_world
    from jaxtransport.sensors import sensor_mask

    mod = script("retest_genotypes")
    assert mod["parse_genotypes"]("0:480, 1:20") == [(0, 480), (1, 20)]
    for bad in ("480", "0:x", "0:1,0:1"):
        try:
            mod["parse_genotypes"](bad)
        except Exception as e:  # ConfigError
            assert "--genotypes" in str(e)
        else:
            raise AssertionError(bad)
    run = os.path.join(ROOT, "tests", "data", "run-mu035")
    out = str(tmp_path / "retest")
    args = [run, "--genotypes", "0:116", "--trials", "1", "--grid-trials", "1", "--grid-groups", "3", "--steps", "20",
            "--out", out, "--no-progress"]
    assert mod["main"](args) == 0
    assert "run 0, generation 116" in capsys.readouterr().out
    d = json.load(open(os.path.join(out, "retest.json")))
    (got,) = d["genotypes"]
    best, _ = load_run_history(run)
    world = run_world(run)
    want = {r["test"]: r for r in behaviour.summarize(behaviour.single_robot_tests(best[0, 116], trials=1, seed=1,
                                                                                  world=world))}
    for t in ("H", "L", "R", "static", "non-static"):
        assert got[t] == want[t]["first_long_side_mean"]
    noback = {r["test"]: r for r in behaviour.summarize(behaviour.single_robot_tests(
        best[0, 116], trials=1, seed=1, world=world, mask=sensor_mask(("optic_flow_backward",))))}
    assert got["non-static_no_backward_flow"] == noback["non-static"]["first_long_side_mean"]
    grid = total(evaluate_grid(best[0, 116], groups=(3,), trials=1, steps=20, world=world, record_events=False))
    assert (got["fig2a_successes"], got["fig2a_trials"], got["fig2a_conditions"]) == (grid.successes, 4, 4)
    assert os.path.exists(os.path.join(out, "genotype-r0-g116.json"))
    assert f"| {grid.successes}/4, {grid.at_target} of 4 |" in open(os.path.join(out, "retest.md")).read()
    # again: every stage reused, the same single row
    assert mod["main"](args) == 0
    assert "$ jaxtransport" not in capsys.readouterr().out
    assert json.load(open(os.path.join(out, "retest.json")))["genotypes"] == [got]
    before = open(os.path.join(out, "retest.json")).read()
    assert mod["main"]([*args[:-3], "--trials", "2", "--out", out]) == 2
    assert "other settings" in capsys.readouterr().err
    assert mod["main"]([run, "--genotypes", "9:1", "--out", str(tmp_path / "bad")]) == 2
    assert "no run 9" in capsys.readouterr().err and not os.path.exists(str(tmp_path / "bad"))
    assert open(os.path.join(out, "retest.json")).read() == before

    # the re-tested genotype shipped with its samples (scripts/research/ship_controller.py --genotype)
    from jaxtransport.config import ConfigError
    from jaxtransport.files import genotype_digest
    from jaxtransport.io.sources import load_controller

    ship = script_main("ship_controller")
    g, base = os.path.join(out, "genotype-r0-g116.json"), os.path.join(out, "r0-g116")
    shipped = str(tmp_path / "table1.json")
    assert ship(["--genotype", g, "--evaluation", base + "-evaluation", "--behaviour", base + "-seed1",
                 "--behaviour", base + "-seed1", "--note", "why", "--out", shipped]) == 0
    assert "re-tested, Fig. 2a" in capsys.readouterr().out
    d = json.load(open(shipped))
    assert np.array_equal(np.asarray(d["genotype"], np.float32), best[0, 116]) and d["note"] == "why"
    assert (d["run"], d["generation"]) == (0, 116) and d["provenance"]["evolution"]["trials"] > 0
    assert d["fig2a"]["successes"] == grid.successes and len(d["fig2a_samples"]) == 1
    pooled = d["table1"]["pooled"]
    assert pooled["non-static"]["trials"] == 2 and len(d["table1"]["samples"]) == 2
    assert pooled["non-static"]["first_long_side_mean"] == pytest.approx(want["non-static"]["first_long_side_mean"])
    genes, desc, sensors, w, _ = load_controller(shipped)
    assert np.array_equal(genes, best[0, 116]) and w == world and sensors == ()
    # the shipped file states its genes' digest and each sample's, so it can be checked without the samples
    assert d["genotype_sha256"] == genotype_digest(best[0, 116])
    assert {s["genotype_sha256"] for s in [*d["fig2a_samples"], *d["table1"]["samples"]]} == {d["genotype_sha256"]}
    edited = str(tmp_path / "edited.json")
    json.dump({**d, "genotype": [d["genotype"][0] * 0.5 + 0.25, *d["genotype"][1:]]}, open(edited, "w"))
    with pytest.raises(ConfigError, match="do not match its genotype_sha256"):
        load_controller(edited)
    with monkeypatch.context() as m:  # the same check when it is the installation's packaged file
        from jaxtransport.io import controllers

        m.setitem(controllers.PACKAGED_CHAMPIONS, "mine", edited)
        with pytest.raises(ConfigError, match="packaged controller 'mine': its genes do not match"):
            load_controller("packaged:mine")
        m.setitem(controllers.PACKAGED_CHAMPIONS, "mine", shipped)
        assert np.array_equal(load_controller("packaged:mine")[0], best[0, 116])
    # a name never changes genes: other genes over an existing controller file are refused, the file kept
    other = os.path.join(out, "genotype-r0-g116-other.json")
    json.dump({**json.load(open(g)), "genotype": [0.5] * 165}, open(other, "w"))
    before = open(shipped).read()
    assert ship(["--genotype", other, "--out", shipped]) == 2
    assert "already ships other genes" in capsys.readouterr().err and open(shipped).read() == before
    # ... but `paper`, which a larger campaign of the paper's protocol replaces: its genes are kept first
    paper = str(tmp_path / "paper.json")
    shutil.copy(shipped, paper)
    with pytest.raises(SystemExit):  # a usage error (exit 2): table1 is not paper
        ship(["--genotype", other, "--out", shipped, "--retire-as", "old"])
    assert "replaces only `paper`" in capsys.readouterr().err and open(shipped).read() == before
    assert ship(["--genotype", other, "--name", "paper", "--out", paper, "--retire-as", "old"]) == 0
    assert "kept as" in capsys.readouterr().out
    kept = json.load(open(tmp_path / "old.json"))
    assert kept["genotype"] == json.loads(before)["genotype"] and kept["name"] == "old"
    assert kept["was"]["name"] == "paper" and kept["was"]["replaced_by"].startswith("run 0, generation 116 of ")
    assert json.load(open(paper))["genotype"] == [0.5] * 165
    with monkeypatch.context() as m:  # the retired genes load under their new name, and its card says what it was
        from jaxtransport.io import controllers

        m.setitem(controllers.PACKAGED_CHAMPIONS, "old", str(tmp_path / "old.json"))
        assert np.array_equal(load_controller("packaged:old")[0], best[0, 116])
        assert "was:        packaged:paper until " in controllers.controller_card("old")
    kept_text = open(tmp_path / "old.json").read()
    assert ship(["--genotype", other, "--name", "paper", "--out", paper, "--retire-as", "old"]) == 2
    assert "nothing to retire" in capsys.readouterr().err  # paper holds these genes already
    assert ship(["--genotype", g, "--name", "paper", "--out", paper, "--retire-as", "old"]) == 2
    assert "old.json already ships other genes" in capsys.readouterr().err  # the kept genes are never overwritten
    assert open(tmp_path / "old.json").read() == kept_text and json.load(open(paper))["genotype"] == [0.5] * 165
    # refused, nothing written: an ablation's result, another file's result, a run's champion with --behaviour
    bad = str(tmp_path / "bad.json")
    assert ship(["--genotype", g, "--behaviour", base + "-seed1-no-backward-flow", "--out", bad]) == 2
    assert "an ablation" in capsys.readouterr().err  # without optic_flow_backward
    # matched by the genes' digest: a moved copy of the file ships, another genotype does not
    assert json.load(open(os.path.join(base + "-evaluation", "evaluation.json")))["genotype_sha256"] == \
        genotype_digest(best[0, 116])
    moved = str(tmp_path / "moved.json")
    shutil.copy(g, moved)
    assert ship(["--genotype", moved, "--evaluation", base + "-evaluation", "--out", str(tmp_path / "m.json")]) == 0
    capsys.readouterr()
    other = str(tmp_path / "other.json")
    d["genotype"][0] = d["genotype"][0] * 0.5 + 0.1
    json.dump({k: v for k, v in d.items() if k != "genotype_sha256"}, open(other, "w"))
    assert ship(["--genotype", other, "--evaluation", base + "-evaluation", "--out", bad]) == 2
    assert "another genotype" in capsys.readouterr().err and not os.path.exists(bad)
    legacy = str(tmp_path / "legacy-evaluation")  # a result from before 0.8.23: no digest, matched by the path
    shutil.copytree(base + "-evaluation", legacy)
    e = json.load(open(os.path.join(legacy, "evaluation.json")))
    del e["genotype_sha256"]
    json.dump(e, open(os.path.join(legacy, "evaluation.json"), "w"))
    assert ship(["--genotype", moved, "--evaluation", legacy, "--out", bad]) == 2
    assert "not of" in capsys.readouterr().err and not os.path.exists(bad)
    with pytest.raises(SystemExit):
        ship([run, "--behaviour", base + "-seed1", "--out", bad])

def test_pooled_behaviour_weights_by_trials():
    """Two Table 1 samples of 50 and 150 trials pooled per test by hand."""
    pooled_behaviour = script("ship_controller")["pooled_behaviour"]

    a = {"tests": {"static": {"trials": 50, "repositioning_mean": 2.0, "first_long_side_mean": 1.0,
                              "trials_none_on_first_long_side": 4}}}
    b = {"tests": {"static": {"trials": 150, "repositioning_mean": 1.0, "first_long_side_mean": 0.6,
                              "trials_none_on_first_long_side": 10}}}
    p = pooled_behaviour([a, b])["static"]
    assert p["trials"] == 200 and p["trials_none_on_first_long_side"] == 14
    assert p["repositioning_mean"] == pytest.approx((100 + 150) / 200)
    assert p["first_long_side_mean"] == pytest.approx((50 + 90) / 200)

def test_trade_front_flags_the_bar_by_hand(tmp_path, capsys):
    """scripts/research/trade_front.py: the two halves of the bar per genotype (by
    hand: one has both, one Table 1 only, one transport only), found under a
    directory; a finished result is kept, bad input exits 2."""
    mod = script("trade_front")

    def geno(run, gen, static, non, successes):
        return {"run": run, "generation": gen, "static": static, "non-static": non,
                "static_no_backward_flow": static, "non-static_no_backward_flow": 2 * non + 1,
                "fig2a_successes": successes, "fig2a_trials": 1600}

    a, b = tmp_path / "runA" / "screen", tmp_path / "runB"
    a.mkdir(parents=True)
    b.mkdir()
    (a / "retest.json").write_text(json.dumps({"run_dir": "runA", "genotypes": [
        geno(0, 10, 1.0, 0.2, 1000),  # both halves, each at its edge
        geno(0, 20, 3.0, 0.0, 999)]}))  # Table 1 only
    (b / "retest.json").write_text(json.dumps({"run_dir": "runB", "genotypes": [geno(1, 5, 0.9, 0.1, 1400)]}))
    out = tmp_path / "out"
    assert mod["main"]([str(tmp_path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "3 genotypes from 2 re-tests: Table 1 half 2, transport half 2, both 1" in printed
    assert "both: " + str(a) + " run 0 generation 10" in printed
    rows = {(r["run"], r["generation"]): r for r in json.load(open(out / "trade.json"))["rows"]}
    assert [(rows[k]["table1"], rows[k]["transport"]) for k in ((0, 10), (0, 20), (1, 5))] == \
        [(True, True), (True, False), (False, True)]
    md = (out / "trade.md").read_text().splitlines()
    assert "| 1 | 5 |" in md[6] and "1400/1600" in md[6]  # the best transporter first
    assert (out / "trade.png").stat().st_size > 0
    # a finished result is not overwritten; bad input: one line, exit 2
    before = (out / "trade.json").read_text()
    assert mod["main"]([str(tmp_path), "--out", str(out)]) == 2
    assert "already holds a result" in capsys.readouterr().err and (out / "trade.json").read_text() == before
    (b / "retest.json").write_text(json.dumps({"genotypes": [{"run": 1}]}))
    assert mod["main"]([str(b / "retest.json"), "--out", str(tmp_path / "o2")]) == 2
    assert "a genotype lacks generation" in capsys.readouterr().err
    assert mod["main"]([str(tmp_path / "nowhere"), "--out", str(tmp_path / "o3")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert mod["main"]([str(a), "--transport", "1.5", "--out", str(tmp_path / "o4")]) == 2
    assert "--transport is a share" in capsys.readouterr().err
    # one genotype re-tested under two generations (every number equal) is one row;
    # the same numbers in another run are another genotype
    (a / "retest.json").write_text(json.dumps({"run_dir": "runA", "genotypes": [
        geno(0, 10, 1.0, 0.2, 1000), geno(0, 20, 1.0, 0.2, 1000), geno(1, 20, 1.0, 0.2, 1000)]}))
    assert mod["main"]([str(a), "--out", str(tmp_path / "o5")]) == 0
    assert "2 genotypes (3 re-tested rows: a genotype under several generations is one) from 1 re-tests: " \
        "Table 1 half 2, transport half 2, both 2" in capsys.readouterr().out
    rows = json.load(open(tmp_path / "o5" / "trade.json"))["rows"]
    assert [(r["run"], r["generations"]) for r in rows] == [(0, [10, 20]), (1, [20])]
    assert "| 0 | 10 = 20 |" in (tmp_path / "o5" / "trade.md").read_text()


def test_paper_campaign_reports_resumes_in_order_and_refuses_another_protocol(tmp_path, capsys):
    """The campaign's plan: 20 paper runs and 6 without optic flow; where
    each directory stands (from its checkpoint); --run resumes the first
    unfinished one, stops the campaign when that one stopped at a checkpoint
    (SIGTERM), and otherwise starts the rest in order with the paper preset
    (the ablation with optic flow disabled); a directory of another protocol
    is refused."""
    from jaxtransport.evolution.engine import stats_columns
    from jaxtransport.io.rundir import RunState, prepare_run_dir, write_outputs

    ns = script("paper_campaign")
    assert sum(r for r, _ in ns["PLAN"]["paper"]) == 20 and sum(r for r, _ in ns["PLAN"]["no-optic-flow"]) == 6
    root = str(tmp_path)

    def fake_run(name, runs, seed, done, arm="paper", root=root):
        cfg = ns["expected_config"](arm, runs, seed, 4)
        d = os.path.join(root, name)
        prepare_run_dir(d, cfg)
        z = np.zeros
        write_outputs(d, cfg, RunState(z((runs, cfg.population, cfg.n_genes), np.float32), done,
                                       z((runs, done, len(stats_columns(cfg))), np.float32),
                                       z((runs, done, cfg.n_genes), np.float32)), plot=False)

    fake_run("paper-r2-s0", 2, 0, 4)
    fake_run("paper-r4-s1", 4, 1, 2)
    main = ns["main"]
    assert main(["--root", root, "--generations", "4", "--json"]) == 0
    table = json.loads(capsys.readouterr().out)
    assert [(st["done"], st["finished"], st["started"]) for st in table["paper"][:3]] == \
        [(4, True, True), (2, False, True), (0, False, False)]
    calls = []

    def runner(stopped):
        def run(argv):
            calls.append(argv)
            d = argv[argv.index("--resume") + 1] if "--resume" in argv else argv[argv.index("--out") + 1]
            os.makedirs(d, exist_ok=True)
            with open(os.path.join(d, "summary.json"), "w") as f:
                json.dump({"stopped": stopped}, f)
            return 0
        return run

    assert main(["--root", root, "--generations", "4", "--run"], runner=runner(True)) == 0
    assert calls == [["evolve", "--resume", os.path.join(root, "paper-r4-s1"), "--generations", "4"]]
    assert "campaign stopped" in capsys.readouterr().out
    calls.clear()
    assert main(["--root", root, "--generations", "4", "--run"], runner=runner(False)) == 0
    assert len(calls) == 1 + 4 + 2 and calls[1][:7] == ["evolve", "--preset", "paper", "--runs", "4", "--seed", "2"]
    assert calls[-1][-2:] == ["--disable-sensor", "optic_flow"] and calls[-1][calls[-1].index("--out") + 1] == \
        os.path.join(root, "paper-r4-s1-no-optic-flow")
    capsys.readouterr()
    # a finished arm goes on to its post-evaluation: one champion over 1000-3000 of all its runs
    ended = str(tmp_path / "ended")
    for arm in ns["PLAN"]:
        for d, r, s in ns["directories"](ended, arm):
            fake_run(os.path.basename(d), r, s, 4, arm, root=ended)
    calls.clear()
    assert main(["--root", ended, "--generations", "4", "--run"], runner=runner(False)) == 0
    want = [["reproduce", *(d for d, _, _ in ns["directories"](ended, arm)), "--generations", "1000-3000", "--out",
             os.path.join(ended, f"{arm}-champion-{n}-runs")] for arm, n in (("paper", 20), ("no-optic-flow", 6))]
    assert calls == want
    calls.clear()
    assert main(["--root", ended, "--generations", "4", "--run", "--no-reproduce"], runner=runner(False)) == 0
    assert calls == [] and "no-optic-flow finished; its champion and figures: jaxtransport reproduce" in \
        capsys.readouterr().out
    # the time left, at the best and the slowest rate the directories reached
    st = {"path": "d", "runs": 2, "seed": 0, "done": 0, "target": 10, "finished": False, "started": True}
    lines = ns["report"]({"paper": [{**st, "rate": 1.2e6}, {**st, "rate": 6e5}]})
    left = 2 * ns["env_steps"](2, 10)
    assert lines[-1] == (f"paper: 0 of 4 runs finished; {left:.3g} env-steps left, about {left / 1.2e6 / 3600:.1f} h "
                         f"at 1,200,000 env-steps/s (the best rate so far), {left / 6e5 / 3600:.1f} h at 600,000 "
                         "(the slowest)")
    fake_run("paper-r4-s3", 4, 9, 1)  # seed 9 where the plan has seed 3
    assert main(["--root", root, "--generations", "4"]) == 2
    assert "paper-r4-s3 is not this campaign's protocol: seed differ" in capsys.readouterr().err
