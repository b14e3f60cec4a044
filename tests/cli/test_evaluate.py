"""cli/evaluate.py and the commands on one controller end to end on a tiny run: champion, evaluate,
behaviour, render; JSON outputs; refusals with exit code 2."""

import json
import os

import numpy as np
import pytest

from jaxtransport.cli import main

from tests._scripts import script_main


def _out(capsys):
    return capsys.readouterr().out.strip().splitlines()[-1]

@pytest.mark.slow
def test_evaluation_commands_on_a_tiny_run(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["--runs", "1", "--generations", "2", "--population", "8", "--elite", "2", "--parents", "6",
            "--trials", "2", "--steps", "10", "--robots", "2", "--no-progress", "--out", "run"]
    assert main(["evolve", *args]) == 0
    capsys.readouterr()

    # champion: a short run re-evaluates all of its generations
    assert main(["champion", "run", "--groups", "3", "--trials", "2", "--steps", "20", "--json"]) == 0
    champ = json.loads(_out(capsys))
    assert champ["candidates"] == 2 and "genotype" not in champ
    assert main(["champion", "run", "--groups", "3", "--trials", "2", "--steps", "20"]) == 2
    assert "already has a champion" in capsys.readouterr().err

    # evaluate: default output next to the run, never overwritten
    ev = ["evaluate", "run", "--groups", "3,4", "--trials", "2", "--steps", "20", "--no-progress"]
    assert main([*ev, "--json"]) == 0
    r = json.loads(_out(capsys))
    assert r["out"] == os.path.join("run", "evaluation") and len(r["conditions"]) == 8
    assert "champion of run" in r["genotype"] and r["seed"] == 0
    for name in ("evaluation.json", "evaluation.csv", "fig2a.png", "scalability.png"):
        assert os.path.getsize(os.path.join("run", "evaluation", name)) > 0
    assert main(ev) == 0
    assert "run/evaluation-1/" in capsys.readouterr().out.replace(os.sep, "/")
    before = open(os.path.join("run", "evaluation", "evaluation.json")).read()
    assert main([*ev, "--out", os.path.join("run", "evaluation")]) == 2
    assert "already holds a result" in capsys.readouterr().err
    assert open(os.path.join("run", "evaluation", "evaluation.json")).read() == before

    # behaviour and render from a genotype file
    np.save("g.npy", np.asarray(champ_genotype("run")))
    assert main(["behaviour", "g.npy", "--trials", "2", "--grid-trials", "1", "--groups", "3", "--no-progress",
                 "--json"]) == 0
    b = json.loads(_out(capsys))
    assert [row["test"] for row in b["summary"]] == ["L", "H", "R", "static", "non-static"]
    assert len(b["detachments"]) == 4
    for name in ("behaviour.json", "table1.csv", "fig2b.png", "detachments.png"):
        assert os.path.getsize(os.path.join("behaviours", "g", name)) > 0
    assert main(["render", "g.npy", "--groups", "3", "--steps", "15", "--frames", "4", "--robot", "2"]) == 0
    out = capsys.readouterr().out
    assert "object moved" in out
    for name in ("trial.json", "trial.npz", "render.png", "render.gif"):
        assert os.path.getsize(os.path.join("renders", "g", name)) > 0
    with np.load(os.path.join("renders", "g", "trial.npz")) as z:
        assert z["robot_pos"].shape == (15, 3, 2) and z["inputs"].shape == (15, 3, 15)
        # the start (the trace begins after the first step): trial.json's displacement is from it
        moved = float(np.linalg.norm(z["obj_pos"][-1] - z["obj_start"]))
    assert moved == pytest.approx(json.load(open(os.path.join("renders", "g", "trial.json")))["displacement"],
                                  abs=1e-6)

    # with no SOURCE: the champion shipped with the package
    assert main(["render", "--groups", "3", "--steps", "15", "--no-gif", "--json"]) == 0
    r = json.loads(_out(capsys))
    assert "packaged champion" in r["genotype"] and r["out"] == os.path.join("renders", "paper")
    assert r["world"] == {}
    # the shipped controller evolved with deviations: run in the world it was evolved in
    assert main(["render", "packaged:best", "--groups", "3", "--steps", "15", "--no-gif", "--json"]) == 0
    r = json.loads(_out(capsys))
    assert "packaged genotype 'best'" in r["genotype"] and r["out"] == os.path.join("renders", "best")
    assert r["world"] == {"mu_contact": 0.35}
    # a changed world is announced and recorded
    assert main(["render", "--groups", "3", "--steps", "15", "--no-gif", "--world", "mu_contact=0.35",
                 "--out", "w"]) == 0
    assert "mu_contact = 0.35" in capsys.readouterr().out
    with open(os.path.join("w", "trial.json")) as f:
        assert json.load(f)["world"] == {"mu_contact": 0.35}

    # a run's champion shipped (to a file here, not into the package)
    ship = script_main("ship_controller")
    assert ship(["run", "--evaluation", os.path.join("run", "evaluation"), "--out", "shipped.json"]) == 0
    d = json.load(open("shipped.json"))
    assert d["genotype"] == champ_genotype("run") and d["provenance"]["run_dir"] == "run"
    assert d["provenance"]["evolution"]["n_robots"] == 2 and d["fig2a"]["of"] == 16
    assert ship(["renders", "--out", "x.json"]) == 2 and not os.path.exists("x.json")

    # the whole post-evaluation in one command: reuses run/champion.json and run/evaluation
    pipeline = lambda args: main(["reproduce", *args])  # noqa: E731
    assert pipeline(["run", "--scalability", "3,4", "--scalability-trials", "1", "--behaviour-trials", "1",
                     "--grid-trials", "0", "--steps", "20", "--no-progress"]) == 0
    summary = open(os.path.join("run", "paper_summary.md")).read()
    assert "## Fig. 2a" in summary and "3 robots / 30 cm / 450 g" in summary and "| static |" in summary
    conds = json.load(open(os.path.join("run", "evaluation", "evaluation.json")))["conditions"]
    k, n80 = sum(c["successes"] for c in conds), sum(c["success_rate"] >= 0.8 for c in conds)
    assert f"{n80} of 8 conditions at >= 80 % success; {k}/16 trials in all." in summary
    assert os.path.exists(os.path.join("run", "scalability", "scalability.png"))
    meta = json.load(open(os.path.join("run", "scalability", "evaluation.json")))
    assert meta["command"].startswith("jaxtransport evaluate run --trials 1 --groups 3,4")  # the stage, not the script
    assert meta["cpu"] and meta["devices"] >= 1  # what the float rounding depends on
    # a second post-evaluation elsewhere keeps the first
    assert pipeline(["run", "--generations", "0-2", "--stride", "2", "--scalability", "3", "--scalability-trials", "1",
                     "--behaviour-trials", "1", "--grid-trials", "0", "--trials", "1", "--steps", "20", "--no-progress",
                     "--grid-rank", "successes", "--out", "again"]) == 0
    again = json.load(open(os.path.join("again", "champion.json")))
    assert again["candidates"] == 1 and again["config"]["stride"] == 2  # generation 0 alone of 0-1
    assert again["config"]["grid_rank"] == "successes"  # passed on to `champion`
    assert summary == open(
        os.path.join("run", "paper_summary.md")).read()
    assert json.load(open(os.path.join("again", "evaluation", "evaluation.json")))["command"].startswith(
        "jaxtransport evaluate again --trials 1")
    assert pipeline(["run", "again", "--no-progress"]) == 2  # pooling needs --out
    assert "needs --out" in capsys.readouterr().err

    # every figure redrawn from the saved results
    os.remove(os.path.join("run", "evaluation", "fig2a.png"))
    assert main(["figures", "."]) == 0
    out = capsys.readouterr().out
    for name in ("fitness.png", "fig2a.png", "scalability.png", "fig2b.png", "detachments.png"):
        assert name in out
    assert os.path.getsize(os.path.join("run", "evaluation", "fig2a.png")) > 0
    assert main(["figures", "renders"]) == 2

def champ_genotype(run):
    with open(os.path.join(run, "champion.json")) as f:
        return json.load(f)["genotype"]

@pytest.mark.parametrize("argv, message", [
    (["evaluate", "short.npy"], "165 genes"),
    (["evaluate", "nogenes.json"], "nogenes.json has no 'genotype' entry"),
    (["evaluate", "two.json"], "165 genes, got an array of shape (2, 165)"),
    (["evaluate", "missing.npy"], "does not exist"),
    (["evaluate", "ok.npy", "--groups", "0,3"], "group sizes"),
    (["evaluate", "ok.npy", "--groups", "3,65"], "group sizes must be in 1..64, got [65]"),
    (["evaluate", "ok.npy", "--trials", "0"], "trials"),
    (["evaluate", "ok.npy", "--world", "mu_contact=abc"], "NAME=VALUE"),
    (["evaluate", "ok.npy", "--world", "mu_contact"], "NAME=VALUE"),
    (["evaluate", "ok.npy", "--world", "friction=0.3"], "unknown parameter(s): friction"),
    (["evaluate", "ok.npy", "--world", "mu_contact=-0.1"], "mu_contact must be non-negative"),
    (["evaluate", "ok.npy", "--world", "obj_mass=0.1"], "obj_mass is set per trial by the protocol"),
    (["evaluate", "ok.npy", "--world", "ext_force=1"], "only scalar world parameters"),
    (["evaluate", "ok.npy", "--object", "polygon:0,0;1,0;1,1;0.9,0.2;0,1"], "not convex"),
    (["evaluate", "ok.npy", "--object", "polygon:0,0;1,0;1,0;0,1"], "repeated vertices"),
    (["evaluate", "ok.npy", "--object", "disc:0.1", "--world", "obj_width=0.1"], "obj_width is set by the object"),
])
def test_evaluate_refuses_bad_input(genotype_files, refused, argv, message):
    refused(argv, message)
    assert not os.path.exists("evaluations") or not any(
        os.path.exists(os.path.join(d, "evaluation.json")) for d in os.listdir("evaluations"))


@pytest.mark.slow
def test_an_ablated_run_is_evaluated_without_the_sensor(tmp_path, capsys, monkeypatch):
    """A run evolved with --disable-sensor optic_flow: its champion, Fig. 2a and
    renders zero the same inputs (else the controller reads inputs it never saw)."""
    from jaxtransport.analysis import champion

    monkeypatch.chdir(tmp_path)
    args = ["--runs", "1", "--generations", "1", "--population", "4", "--trials", "1", "--steps", "5",
            "--robots", "2", "--no-progress", "--disable-sensor", "optic_flow", "--out", "abl"]
    assert main(["evolve", *args]) == 0
    seen = []
    real = champion.rank_candidates

    def spy(genotypes, cc, sim=None, progress=None, mask=None, world=None, policy=None):
        seen.append(None if mask is None else np.asarray(mask).tolist())
        return real(genotypes, cc, sim, progress, mask, world, policy)

    monkeypatch.setattr(champion, "rank_candidates", spy)
    assert main(["champion", "abl", "--groups", "3", "--trials", "1", "--steps", "5", "--no-progress"]) == 0
    assert seen == [[1.0] * 11 + [0.0] * 4]
    assert json.load(open(os.path.join("abl", "champion.json")))["disable_sensors"] == ["optic_flow"]
    capsys.readouterr()
    assert main(["render", "abl", "--groups", "2", "--steps", "6", "--no-gif", "--json"]) == 0
    r = json.loads(_out(capsys))
    assert "without optic_flow" in r["genotype"]
    with np.load(os.path.join(r["out"], "trial.npz")) as z:
        assert np.all(z["inputs"][..., 11:] == 0) and np.any(z["inputs"][..., :11] > 0)
    assert main(["render", "abl", "--groups", "2", "--steps", "6", "--no-gif", "--disable-sensor", "camera",
                 "--out", "r2", "--json"]) == 0
    assert "without camera+optic_flow" in json.loads(_out(capsys))["genotype"]

@pytest.mark.slow
def test_a_run_evolved_in_a_changed_world_is_evaluated_in_it(tmp_path, capsys, monkeypatch):
    """evolve --world: recorded in config.json; champion selection, evaluate,
    behaviour and render run the run's genotypes in that world (their own
    --world changes it further); a resume cannot change it; bad worlds exit 2
    with nothing written."""
    from jaxtransport.analysis import behaviour, champion
    from jaxtransport.io.rundir import load_config

    monkeypatch.chdir(tmp_path)
    args = ["--runs", "1", "--generations", "1", "--population", "4", "--trials", "1", "--steps", "5",
            "--robots", "2", "--no-progress", "--world", "mu_contact=0.35", "--world", "motor_noise=0.05"]
    assert main(["evolve", *args, "--out", "w"]) == 0
    assert "world changed from the calibrated model: motor_noise = 0.05, mu_contact = 0.35" in capsys.readouterr().out
    evolved = {"motor_noise": 0.05, "mu_contact": 0.35}
    assert json.load(open(os.path.join("w", "config.json")))["config"]["world"] == evolved
    assert float(load_config("w").sim_params().mu_contact) == np.float32(0.35)

    seen = []
    real = champion.rank_candidates

    def spy(genotypes, cc, sim=None, progress=None, mask=None, world=None, policy=None):
        seen.append(world)
        return real(genotypes, cc, sim, progress, mask, world, policy)

    monkeypatch.setattr(champion, "rank_candidates", spy)
    assert main(["champion", "w", "--groups", "3", "--trials", "1", "--steps", "5", "--no-progress"]) == 0
    assert "evolved in a changed world: motor_noise = 0.05, mu_contact = 0.35" in capsys.readouterr().out
    assert seen == [evolved]
    assert json.load(open(os.path.join("w", "champion.json")))["world"] == evolved

    assert main(["render", "w", "--groups", "2", "--steps", "6", "--no-gif", "--json"]) == 0
    r = json.loads(_out(capsys))
    assert r["world"] == evolved and "evolved in a changed world (motor_noise = 0.05" in r["genotype"]
    # --world on top of the evolved world: that field changed, the rest kept
    assert main(["render", "w", "--groups", "2", "--steps", "6", "--no-gif", "--world", "mu_contact=0.7",
                 "--out", "r2", "--json"]) == 0
    assert json.loads(_out(capsys))["world"] == {"motor_noise": 0.05, "mu_contact": 0.7}
    assert main(["evaluate", "w", "--groups", "2", "--trials", "2", "--steps", "6", "--no-progress", "--json"]) == 0
    assert json.loads(_out(capsys))["world"] == evolved
    got = []
    real_tests = behaviour.single_robot_tests

    def spy_tests(*a, **kw):
        got.append((kw.get("world"), kw.get("hand")))
        return real_tests(*a, **kw)

    monkeypatch.setattr(behaviour, "single_robot_tests", spy_tests)
    assert main(["behaviour", "w", "--trials", "2", "--grid-trials", "0", "--json", "--out", "b"]) == 0
    r = json.loads(_out(capsys))
    assert got[-1] == (evolved, "pushing") and r["world"] == evolved and r["hand"] == "pushing"
    # the hand rule before 0.8.13, asked for by name and recorded
    assert main(["behaviour", "w", "--trials", "2", "--grid-trials", "0", "--json", "--out", "b2",
                 "--hand", "touching"]) == 0
    r = json.loads(_out(capsys))
    assert got[-1] == (evolved, "touching") and r["hand"] == "touching" and r["protocol"].endswith("touches it")

    # a resume keeps the run's world
    before = open(os.path.join("w", "config.json")).read()
    assert main(["evolve", "--resume", "w", "--generations", "2", "--world", "mu_contact=0.5", "--no-progress"]) == 2
    assert "config differs in world" in capsys.readouterr().err
    assert open(os.path.join("w", "config.json")).read() == before
    # bad worlds: one line, exit 2, no run directory
    for world, msg in [("obj_mass=1", "obj_mass is set by the evolution's own options"),
                       ("mu_contact=-1", "mu_contact must be non-negative"),
                       ("mu_contact", "NAME=VALUE")]:
        assert main(["evolve", *args[:-4], "--world", world, "--out", "bad"]) == 2
        err = capsys.readouterr().err
        assert msg in err and len(err.strip().splitlines()) == 1, err
        assert not os.path.exists("bad")
    # a champion file whose recorded world is corrupt: one line, exit 2
    genes = json.load(open(os.path.join("w", "champion.json")))["genotype"]
    for world, msg in [([0.35], "not a NAME: VALUE mapping"), ({"mu_contact": "x"}, "must be numbers")]:
        json.dump({"genotype": genes, "world": world}, open("bad.json", "w"))
        assert main(["render", "bad.json", "--groups", "2", "--steps", "6", "--no-gif", "--out", "rb"]) == 2
        assert msg in capsys.readouterr().err
        assert not os.path.exists("rb")
    # the summary names the world
    assert main(["summary", "w"]) == 0
    assert "(world: motor_noise=0.05, mu_contact=0.35)" in capsys.readouterr().out


@pytest.mark.slow
def test_evaluate_and_render_another_shape(genotype_files, capsys):
    """--object: the grid on an L (group size x mass, the shape recorded in
    the result and rebuilt from it), a disc rendered with its outline."""
    from jaxtransport.analysis.grid import ConditionResult
    from jaxtransport.world import shapes

    assert main(["evaluate", "ok.npy", "--object", "l-shape:0.3,0.2,0.06", "--groups", "3", "--trials", "2",
                 "--steps", "20", "--no-events", "--no-progress", "--out", "ev", "--json"]) == 0
    d = json.loads(_out(capsys))
    assert d["object"] == "l-shape:0.3,0.2,0.06" and len(d["conditions"]) == 2
    c = ConditionResult.from_dict(d["conditions"][0])
    assert c.condition.label == "3 robots / l-shape / 450 g"
    assert c.condition.shape == shapes.parse("l-shape:0.3,0.2,0.06")
    assert c.stalemates is None  # --no-events
    assert main(["evaluate", "ok.npy", "--object", "disc:0.1", "--groups", "3", "--trials", "2", "--steps", "20",
                 "--no-progress", "--out", "ev-disc", "--json"]) == 0
    for c in map(ConditionResult.from_dict, json.loads(_out(capsys))["conditions"]):
        # events on another shape: stalemates by opposed contact normals, within the failed trials
        assert c.stalemates is not None and 0 <= c.stalemates <= c.trials - c.successes
        assert c.detachments is not None and c.circling is not None and c.cornered == 0  # a disc has no corner
    assert main(["render", "ok.npy", "--object", "disc:0.1", "--groups", "2", "--steps", "20", "--no-gif",
                 "--out", "r", "--json"]) == 0
    info = json.loads(_out(capsys))
    assert info["render"]["object"] == "disc:0.1" and os.path.getsize("r/render.png") > 0
