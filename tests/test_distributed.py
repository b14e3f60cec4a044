"""``jaxtransport evolve --distributed``: two local CPU processes joined by
``jax.distributed`` split the runs, process 0 alone writes the run directory,
and each run is the run a single process would have made."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ["--generations", "2", "--population", "4", "--elite", "1", "--parents", "3", "--trials", "1", "--steps", "6",
        "--robots", "2", "--checkpoint-every", "1", "--no-progress"]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def _env() -> dict:
    env = dict(os.environ, JAXTRANSPORT_CPU_DEVICES="1", PYTHONPATH=ROOT)
    env.pop("XLA_FLAGS", None)
    return env


def _processes(args: list[str], n: int = 2, timeout: int = 300) -> list[subprocess.CompletedProcess]:
    port = _port()
    procs = [subprocess.Popen([sys.executable, "-m", "jaxtransport", "evolve", *args, "--distributed",
                               "--coordinator", f"localhost:{port}", "--num-processes", str(n), "--process-id", str(k)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(), cwd=ROOT)
             for k in range(n)]
    out = []
    for p in procs:
        try:
            o, e = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            for q in procs:
                q.kill()
            raise
        out.append(subprocess.CompletedProcess(p.args, p.returncode, o, e))
    return out


@pytest.mark.slow
def test_two_processes_split_the_runs_and_process_0_writes(tmp_path):
    run = str(tmp_path / "dist")
    p0, p1 = _processes(["--runs", "2", "--out", run, *TINY])
    assert p0.returncode == 0 and p1.returncode == 0, p0.stderr[-2000:] + p1.stderr[-2000:]
    assert "process 1 of 2: runs 1-1 x 2 generations done" in p1.stdout
    assert "best fitness per run" in p0.stdout
    meta = json.load(open(os.path.join(run, "config.json")))
    assert meta["processes"] == 2 and meta["devices"] == 1
    with np.load(os.path.join(run, "checkpoint.npz")) as z:
        stats, pops = z["stats"], z["state_0"]
    assert stats.shape[:2] == (2, 2) and pops.shape == (2, 4, 165)
    # run 0 is the run one process with one device makes of a one-run config (the same program)
    single = str(tmp_path / "single")
    r = subprocess.run([sys.executable, "-m", "jaxtransport", "evolve", "--runs", "1", "--out", single, *TINY],
                       capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    with np.load(os.path.join(single, "checkpoint.npz")) as z:
        np.testing.assert_array_equal(stats[0], z["stats"][0])
        np.testing.assert_array_equal(pops[0], z["state_0"][0])
    assert not np.array_equal(stats[1], stats[0])  # run 1 is its own run
    # the distributed run resumes (every process reads the run directory)
    p0, p1 = _processes(["--resume", run, "--generations", "3", "--no-progress"])
    assert p0.returncode == 0 and p1.returncode == 0, p0.stderr[-2000:] + p1.stderr[-2000:]
    with np.load(os.path.join(run, "checkpoint.npz")) as z:
        assert int(z["done"]) == 3 and np.array_equal(z["stats"][:, :2], stats)


@pytest.mark.slow
def test_a_bad_distributed_config_fails_on_every_process(tmp_path):
    """Runs that do not divide over the processes: both exit 2 with a message, nothing written."""
    run = str(tmp_path / "odd")
    p0, p1 = _processes(["--runs", "3", "--out", run, *TINY])
    assert (p0.returncode, p1.returncode) == (2, 2)
    assert "3 runs cannot be split over 2 processes" in p0.stderr
    assert not os.path.exists(os.path.join(run, "config.json"))


def test_distributed_flags_are_checked_before_joining(capsys):
    from jaxtransport.cli import main

    assert main(["evolve", "--coordinator", "localhost:1", "--generations", "1"]) == 2
    assert "need --distributed" in capsys.readouterr().err
    assert main(["evolve", "--distributed", "--coordinator", "localhost:1", "--generations", "1"]) == 2
    assert "give all of --coordinator" in capsys.readouterr().err
    assert main(["evolve", "--distributed", "--coordinator", "localhost:1", "--num-processes", "2",
                 "--process-id", "2"]) == 2
    assert "--process-id must be in 0..1" in capsys.readouterr().err
