"""cli/evolve.py: ``jaxtransport evolve``: bad input exits 2 and keeps files, objective flags recorded,
SIGTERM stops at a checkpoint, the distributed flags."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from jaxtransport.cli import main
from jaxtransport.io import rundir as R


def test_bad_input_exits_2_and_keeps_files(tmp_path, capsys):
    out = str(tmp_path / "run")
    assert main(["evolve", "--population", "1", "--out", out, "--no-progress"]) == 2
    assert "population" in capsys.readouterr().err
    args = ["--runs", "1", "--generations", "2", "--population", "8", "--elite", "2", "--parents", "6",
            "--trials", "2", "--steps", "10", "--robots", "2", "--checkpoint-every", "2", "--no-progress"]
    assert main(["evolve", *args, "--out", out]) == 0
    before = open(os.path.join(out, "stats.csv")).read()
    assert main(["evolve", *args, "--out", out]) == 2  # never overwrite a run
    assert "already holds a run" in capsys.readouterr().err
    summary = open(os.path.join(out, "summary.json")).read()
    assert main(["evolve", "--resume", out, "--no-progress"]) == 0  # finished: nothing to run, nothing lost
    assert "nothing to run" in capsys.readouterr().out
    assert open(os.path.join(out, "summary.json")).read() == summary
    assert main(["evolve", "--resume", out, "--population", "10"]) == 2
    assert "population" in capsys.readouterr().err
    assert open(os.path.join(out, "stats.csv")).read() == before
    with open(os.path.join(out, "checkpoint.npz"), "wb") as f:
        f.write(b"garbage")
    assert main(["evolve", "--resume", out, "--generations", "4"]) == 2
    assert "corrupt" in capsys.readouterr().err
    assert main(["evolve", "--resume", str(tmp_path / "missing")]) == 2
    assert main(["evolve", "--disable-sensor", "optic_flow", "--mutation-rate", "2", "--out", str(tmp_path / "x")]) == 2

def test_cli_sigterm_stops_at_the_checkpoint(tmp_path, capsys):
    """The CLI's handler: the first SIGTERM only sets the flag (evolve stops at
    the next checkpoint), a second one aborts; the old handlers come back."""
    import signal

    from jaxtransport.cli.evolve import _StopAtCheckpoint

    before = signal.getsignal(signal.SIGTERM)
    with _StopAtCheckpoint("runs/x") as stop:
        assert not stop()
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop() and stop.signal == "SIGTERM"
        assert "stopping at the next checkpoint" in capsys.readouterr().err
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGTERM) is before

@pytest.mark.slow
def test_cli_sigterm_mid_run_stops_cleanly(tmp_path):
    """The real thing: SIGTERM to a running `jaxtransport evolve` ends it at a
    checkpoint with exit 0, a summary of what was done and the resume command."""
    import signal
    import time

    out = str(tmp_path / "run")
    args = ["--runs", "1", "--generations", "100000", "--population", "8", "--elite", "2", "--parents", "6",
            "--trials", "2", "--steps", "10", "--robots", "2", "--checkpoint-every", "1", "--no-progress"]
    proc = subprocess.Popen([sys.executable, "-m", "jaxtransport", "evolve", *args, "--out", out],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ckpt = os.path.join(out, "checkpoint.npz")
    deadline = time.time() + 300
    while not os.path.exists(ckpt) and proc.poll() is None and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    summary = json.load(open(os.path.join(out, "summary.json")))
    assert summary["stopped"] and 1 <= summary["generations"] < 100000
    assert f"stopped (SIGTERM) at the checkpoint at generation {summary['generations']} of 100000" in stdout
    assert f"jaxtransport evolve --resume {out}" in stdout
    assert R.load_stats(out).shape == (1, summary["generations"], 3)


@pytest.mark.slow
def test_paper_groups_from_the_command_line(tmp_path, capsys):
    """``--paper-groups`` reaches the config (checked before anything is
    compiled or written): a bad combination is one line on stderr, exit
    code 2 and no run directory."""
    out = str(tmp_path / "run")
    for args, message in (
        (["--paper-groups", "4,6"], "paper_groups applies to trial_set mixed only"),
        (["--trial-set", "mixed", "--paper-trials", "3", "--paper-groups", "4,6"],
         "paper trials (3) must be a multiple of the 2 paper_groups"),
        (["--trial-set", "mixed", "--paper-trials", "4", "--paper-groups", "4,4"], "paper_groups must be distinct"),
        (["--fitness-worst", "0"], "fitness_worst must be in (0, 1], got 0.0"),
        (["--fitness-worst", "2"], "fitness_worst must be in (0, 1]"),
        (["--fitness-mean-share", "0.2"], "fitness_mean_share mixes the mean into the worst-trials fitness"),
        (["--checkpoint-every", "2", "--keep-every", "3"], "keep_every must be 0 or a multiple of checkpoint_every"),
        (["--runs", "1", "--migrate-every", "5"], "needs algorithm ga and runs >= 2"),
        (["--runs", "2", "--migrate-every", "5", "--migrants", "9"], "migrants must be in 1..8"),
    ):
        rc = main(["evolve", "--out", out, "--no-progress"] + args)
        err = capsys.readouterr().err
        assert rc == 2 and message in err and len(err.strip().splitlines()) == 1
        assert not os.path.exists(out)
    # a valid one is recorded and named in the banner (the worst 2 of 4 trials)
    rc = main(["evolve", "--out", out, "--no-progress", "--runs", "1", "--generations", "1", "--population", "4",
               "--elite", "1", "--parents", "3", "--trials", "4", "--steps", "3", "--fitness-worst", "0.5",
               "--fitness-mean-share", "0.1"])
    assert rc == 0 and "worst 2 of its 4 trials, 0.1 of it the mean over all" in capsys.readouterr().out
    with open(os.path.join(out, "config.json")) as f:
        config = json.load(f)["config"]
    assert config["objective"]["aggregate"] == {"name": "worst", "share": 0.5, "mean_share": 0.1}


def test_distributed_flags_are_checked_before_joining(capsys):
    from jaxtransport.cli import main

    assert main(["evolve", "--coordinator", "localhost:1", "--generations", "1"]) == 2
    assert "need --distributed" in capsys.readouterr().err
    assert main(["evolve", "--distributed", "--coordinator", "localhost:1", "--generations", "1"]) == 2
    assert "give all of --coordinator" in capsys.readouterr().err
    assert main(["evolve", "--distributed", "--coordinator", "localhost:1", "--num-processes", "2",
                 "--process-id", "2"]) == 2
    assert "--process-id must be in 0..1" in capsys.readouterr().err


TINY = ["--population", "4", "--elite", "1", "--parents", "3", "--trials", "1", "--steps", "5", "--robots", "2",
        "--no-progress", "--checkpoint-every", "1"]


@pytest.mark.slow
@pytest.mark.parametrize("controller, genes", [(["--controller", "mlp", "--hidden", "8"], 146),
                                               (["--controller", "ctrnn", "--hidden", "3"], 75)])
def test_another_controller_evolves_resumes_bit_exactly_and_is_evaluated(tmp_path, capsys, controller, genes):
    """``--controller``: the run records its controller, every command that
    reads the run rebuilds it, and a resumed run is the uninterrupted one."""
    os.chdir(tmp_path)
    assert main(["evolve", *TINY, *controller, "--generations", "3", "--out", "full"]) == 0
    assert f"{genes} genes" in capsys.readouterr().out
    assert main(["evolve", *TINY, *controller, "--generations", "2", "--out", "cut"]) == 0
    assert main(["evolve", "--resume", "cut", "--generations", "3", "--no-progress"]) == 0
    for name in ("best_genotypes-run00.npy", "stats.csv"):
        assert open(os.path.join("cut", name), "rb").read() == open(os.path.join("full", name), "rb").read(), name
    config = json.load(open(os.path.join("full", "config.json")))["config"]
    assert (config["controller"], config["hidden"]) == (controller[1], int(controller[3]))
    assert np.load(os.path.join("full", "best_genotypes-run00.npy")).shape == (3, genes)
    capsys.readouterr()
    assert main(["evaluate", "full", "--groups", "2", "--trials", "1", "--steps", "5", "--no-progress",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert "controller" in d["genotype"] and len(d["conditions"]) == 4
    assert main(["render", "full", "--groups", "2", "--steps", "5", "--no-gif", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["steps_used"] == 5
    if controller[1] == "mlp":
        assert main(["behaviour", "full", "--trials", "1", "--grid-trials", "0", "--no-progress", "--json"]) == 0
        assert len(json.loads(capsys.readouterr().out.strip().splitlines()[-1])["summary"]) == 5
        # the research screen runs the run's own controller (it assumed a CTRNN's 165 genes before)
        from jaxtransport import policies
        from jaxtransport.analysis import behaviour
        from tests._scripts import script

        assert script("behaviour_screen")["main"](["full", "--generations", "2-2", "--trials", "1",
                                                   "--out", "screen", "--no-progress"]) == 0
        row = json.load(open(os.path.join("screen", "screen.json")))["rows"][0]
        best = np.load(os.path.join("full", "best_genotypes-run00.npy"))[2]
        want = behaviour.summarize(behaviour.single_robot_tests(best, trials=1, policy=policies.controller("mlp", 8)))
        assert [row[f"{w['test']}_contact_s"] for w in want] == [w["contact_s_mean"] for w in want]
        # a genotype of another controller's length is refused by its gene count
        np.save("ctrnn.npy", np.full(165, 0.5))
        assert main(["evolve", *TINY, *controller, "--generations", "1", "--init-from", "ctrnn.npy",
                     "--out", "seeded"]) == 2
        assert "a genotype has 146 genes, got an array of shape (165,)" in capsys.readouterr().err
        assert not os.path.exists("seeded")


@pytest.mark.parametrize("argv, message", [
    (["--controller", "rnn"], "unknown controller 'rnn'"),
    (["--controller", "mlp", "--hidden", "0"], "--hidden must be >= 1, got 0"),
    (["--controller", "linear", "--hidden", "4"], "the linear controller has no hidden units"),
    (["--controller", "nowhere:POLICY"], "cannot load the controller nowhere:POLICY"),
    (["--controller", "json:dumps"], "json:dumps is not a Policy with n_genes"),
])
def test_bad_controllers_are_refused_before_anything_is_written(tmp_path, capsys, argv, message):
    os.chdir(tmp_path)
    assert main(["evolve", *TINY, *argv, "--generations", "1", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not os.path.exists("x")
