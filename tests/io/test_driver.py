"""io/driver.py: the evolution driver: same seed same bits, resume, devices, stop at a checkpoint,
several processes."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest

from jaxtransport import parallel
from jaxtransport.io import driver, rundir as R

from tests._scripts import ROOT as ROOT_DIR
from tests.helpers import SMALL


def test_same_seed_same_bits_and_resume_equals_uninterrupted(tmp_path):
    a, b, c = (str(tmp_path / x) for x in "abc")
    driver.evolve(a, SMALL, progress=False)
    driver.evolve(b, SMALL, progress=False)
    sa, sb = R.load_stats(a), R.load_stats(b)
    np.testing.assert_array_equal(sa, sb)
    assert sa.shape == (2, 4, 3)
    # interrupted after 2 generations, then resumed to 4
    driver.evolve(c, SMALL.replace(generations=2), progress=False)
    first = json.load(open(os.path.join(c, "summary.json")))
    resumed = driver.evolve(c, SMALL, resume=True, progress=False)
    assert resumed["total_env_steps"] == 2 * first["total_env_steps"] == 2 * first["env_steps"]
    assert resumed["total_wall_seconds"] > first["wall_seconds"]
    np.testing.assert_array_equal(R.load_stats(c), sa)
    # an invocation killed after its last checkpoint leaves a stale summary:
    # a resume with nothing to run rewrites it from the files
    stale = {**resumed, "generations": 2, "best_fitness_per_run": [0.0, 0.0]}
    with open(os.path.join(c, "summary.json"), "w") as f:
        json.dump(stale, f)
    again = driver.evolve(c, SMALL, resume=True, progress=False)
    assert again["generations"] == 4 and again["env_steps"] == 0
    assert again["best_fitness_per_run"] == resumed["best_fitness_per_run"]
    assert json.load(open(os.path.join(c, "summary.json")))["generations"] == 4
    np.testing.assert_array_equal(R.read_best(c), R.read_best(a))
    summary = json.load(open(os.path.join(a, "summary.json")))
    assert summary["generations"] == 4 and len(summary["best_fitness_per_run"]) == 2
    assert summary["cpu"] == parallel.cpu_model()  # the machine this invocation ran on
    cfg = json.load(open(os.path.join(a, "config.json")))
    assert cfg["config"]["seed"] == 0 and cfg["config"]["population"] == 8
    assert os.path.getsize(os.path.join(a, "fitness.png")) > 1000

@pytest.mark.slow
def test_two_devices_match_one(tmp_path):
    code = (
        "import sys, jax; from jaxtransport.io import driver; from tests.helpers import SMALL; "
        "assert len(jax.devices()) == int(sys.argv[2]); driver.evolve(sys.argv[1], SMALL.replace(generations=2), progress=False)"
    )
    env = dict(os.environ)
    root = ROOT_DIR
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    for n in (1, 2):
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={n}"
        subprocess.run([sys.executable, "-c", code, str(tmp_path / f"d{n}"), str(n)], check=True, env=env, cwd=root)
    s1, s2 = R.load_stats(str(tmp_path / "d1")), R.load_stats(str(tmp_path / "d2"))
    np.testing.assert_allclose(s1, s2, rtol=1e-5, atol=1e-5)

def test_stop_at_checkpoint_writes_summary_and_resume_continues(tmp_path):
    full, cut = str(tmp_path / "full"), str(tmp_path / "cut")
    cfg = SMALL.replace(generations=6)
    driver.evolve(full, cfg, progress=False)
    asked = []

    def stop():  # asked after every chunk; says stop after the first (generation 2)
        asked.append(1)
        return True

    s = driver.evolve(cut, cfg, progress=False, stop=stop)
    assert asked == [1] and s["stopped"] and s["generations"] == 2 and s["target_generations"] == 6
    assert json.load(open(os.path.join(cut, "summary.json")))["generations"] == 2
    assert json.load(open(os.path.join(cut, "config.json")))["config"]["generations"] == 6  # the target kept
    assert R.load_stats(cut).shape == (2, 2, 3)
    # a plain resume continues to the target, with the uninterrupted run's bits
    resumed = driver.evolve(cut, R.load_config(cut), resume=True, progress=False, stop=lambda: False)
    assert not resumed["stopped"] and resumed["generations"] == 6
    np.testing.assert_array_equal(R.load_stats(cut), R.load_stats(full))
    # a resume to the generations a stopped run has: nothing to run, the summary finished
    cut2 = str(tmp_path / "cut2")
    driver.evolve(cut2, cfg, progress=False, stop=lambda: True)
    fin = driver.evolve(cut2, cfg.replace(generations=2), resume=True, progress=False)
    assert fin["env_steps"] == 0 and not fin["stopped"] and fin["target_generations"] == 2
    assert not json.load(open(os.path.join(cut2, "summary.json")))["stopped"]
    # the last chunk is never "stopped" (nothing left to stop before)
    done = driver.evolve(str(tmp_path / "last"), cfg.replace(generations=2), progress=False, stop=lambda: True)
    assert done["generations"] == 2 and not done["stopped"]


ROOT = ROOT_DIR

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
