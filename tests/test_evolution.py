"""Evolution runs: scan vs loop, determinism, resume, devices, bad input."""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import parallel
from jaxtransport.cli import main
from jaxtransport.config import ConfigError
from jaxtransport.evolution import engine as E
from jaxtransport.evolution import ga as ga_ops
from jaxtransport.io import driver
from jaxtransport.io import rundir as R

SMALL = E.EvoConfig(
    runs=2, generations=4, population=8, n_elite=2, n_parents=6, trials=2, steps=20, n_robots=2, checkpoint_every=2
)


@pytest.mark.slow
def test_scan_equals_python_loop():
    cfg = SMALL
    params = E.program_inputs(cfg)
    pops = E.initial_population(cfg)
    rkeys = jnp.stack([E.run_key(cfg.seed, r) for r in range(cfg.runs)])
    p_scan, s_scan = E.evolve_chunk(pops, jnp.int32(0), rkeys, params, cfg, 2)
    p = pops
    bests = []
    for g in range(2):
        p, s = E.evolve_chunk(p, jnp.int32(g), rkeys, params, cfg, 1)
        bests.append(np.asarray(s[0])[:, 0])
    np.testing.assert_array_equal(np.asarray(p_scan), np.asarray(p))
    np.testing.assert_array_equal(np.asarray(s_scan[0]), np.stack(bests, 1))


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
    np.testing.assert_array_equal(np.load(os.path.join(c, "best_genotypes.npy")), np.load(os.path.join(a, "best_genotypes.npy")))
    summary = json.load(open(os.path.join(a, "summary.json")))
    assert summary["generations"] == 4 and len(summary["best_fitness_per_run"]) == 2
    assert summary["cpu"] == parallel.cpu_model()  # the machine this invocation ran on
    cfg = json.load(open(os.path.join(a, "config.json")))
    assert cfg["config"]["seed"] == 0 and cfg["config"]["population"] == 8
    assert os.path.getsize(os.path.join(a, "fitness.png")) > 1000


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


@pytest.mark.slow
def test_short_evolution_raises_fitness(tmp_path):
    cfg = E.EvoConfig(runs=1, generations=8, population=24, n_elite=4, n_parents=12, trials=3, steps=120,
                      n_robots=4, checkpoint_every=8, seed=1)
    driver.evolve(str(tmp_path / "r"), cfg, progress=False)
    s = R.load_stats(str(tmp_path / "r"))[0]
    assert s[-2:, 0].mean() > s[:2, 0].mean() + 0.2, s[:, 0]
    assert s[-2:, 1].mean() > s[:2, 1].mean(), s[:, 1]


@pytest.mark.slow
def test_two_devices_match_one(tmp_path):
    code = (
        "import sys, jax; from jaxtransport.io import driver; from tests.test_evolution import SMALL; "
        "assert len(jax.devices()) == int(sys.argv[2]); driver.evolve(sys.argv[1], SMALL.replace(generations=2), progress=False)"
    )
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    for n in (1, 2):
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={n}"
        subprocess.run([sys.executable, "-c", code, str(tmp_path / f"d{n}"), str(n)], check=True, env=env, cwd=root)
    s1, s2 = R.load_stats(str(tmp_path / "d1")), R.load_stats(str(tmp_path / "d2"))
    np.testing.assert_allclose(s1, s2, rtol=1e-5, atol=1e-5)


@pytest.mark.slow
def test_another_seed_rate_object_or_length_reuses_the_compiled_program(tmp_path):
    cfg = E.EvoConfig(runs=1, generations=2, population=4, n_elite=1, n_parents=3, trials=1, steps=6, n_robots=2,
                      checkpoint_every=2, seed=0)
    a = driver.evolve(str(tmp_path / "a"), cfg, progress=False)
    n = len(E._PROGRAMS)
    b = driver.evolve(str(tmp_path / "b"), cfg.replace(seed=5, generations=4), progress=False)
    assert len(E._PROGRAMS) == n  # nothing new compiled
    assert a["first_best_per_run"] != b["first_best_per_run"]  # and the seed took effect
    # the GA's rates and the object are inputs of the program too
    c = driver.evolve(str(tmp_path / "c"), cfg.replace(mutation_rate=1.0, mutation_sigma=0.5, crossover=1.0), progress=False)
    d = driver.evolve(str(tmp_path / "d"), cfg.replace(obj_mass=0.9, obj_length=0.4, success_distance=1.0), progress=False)
    assert len(E._PROGRAMS) == n
    pa, pc = (R.load_checkpoint(str(tmp_path / x), cfg).pops for x in "ac")
    assert not np.array_equal(pa[0, 1:], pc[0, 1:])  # the children differ: the rates took effect
    assert c["first_best_per_run"] == a["first_best_per_run"]  # generation 0 is bred by nobody
    assert d["first_best_per_run"] != a["first_best_per_run"]  # another object, another fitness
    # so is a changed world (EvoConfig.world): robots 100x slower score otherwise
    w = driver.evolve(str(tmp_path / "w"), cfg.replace(world=(("v_max", 0.00128),)), progress=False)
    assert len(E._PROGRAMS) == n
    assert w["first_best_per_run"] != a["first_best_per_run"]
    # what fixes shapes compiles anew
    driver.evolve(str(tmp_path / "e"), cfg.replace(population=6), progress=False)
    assert len(E._PROGRAMS) == n + 1


@pytest.mark.slow
def test_every_generation_reports_to_the_host_and_the_bits_stay():
    """The progress bar's per-generation tick (a host callback on the loop
    counter) fires once per generation and leaves the results bit-identical."""
    cfg = E.EvoConfig(runs=2, generations=3, population=4, n_elite=1, n_parents=3, trials=1, steps=6, n_robots=2)
    pops = E.initial_population(cfg)
    rkeys = jnp.stack([E.run_key(0, r) for r in range(2)])
    params = E.program_inputs(cfg)
    seen = []
    with E.reporting(seen.append):
        p1, s1 = E.evolve_chunk(pops, jnp.int32(4), rkeys, params, cfg, 3, tick=True)
        jax.block_until_ready(p1)
        jax.effects_barrier()
    assert sorted(set(seen)) == [4, 5, 6]
    p0, s0 = E.evolve_chunk(pops, jnp.int32(4), rkeys, params, cfg, 3)
    np.testing.assert_array_equal(p0, p1)
    np.testing.assert_array_equal(s0[0], s1[0])


def test_world_config_round_trips_and_bad_worlds_are_refused():
    cfg = SMALL.replace(world=E.world_pairs({"mu_contact": 0.35, "flow_noise": 0.05}))
    assert cfg.validate().world == (("flow_noise", 0.05), ("mu_contact", 0.35))  # sorted by name
    assert cfg.to_json()["world"] == {"flow_noise": 0.05, "mu_contact": 0.35}
    assert E.EvoConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg
    p = cfg.sim_params()
    assert float(p.mu_contact) == pytest.approx(0.35) and float(p.obj_mass) == pytest.approx(SMALL.obj_mass)
    # a config.json from before 0.8.3 has no world: the calibrated model
    old = {k: v for k, v in SMALL.to_json().items() if k != "world"}
    assert E.EvoConfig.from_json(old).world == ()
    for world, msg in [({"obj_mass": 1.0}, "obj_mass is set by the evolution's own options"),
                       ({"friction": 0.3}, "unknown parameter(s): friction"),
                       ({"mu_contact": -0.1}, "mu_contact must be non-negative"),
                       ({"ext_force": 1.0}, "only scalar world parameters")]:
        with pytest.raises(E.ConfigError, match=msg.replace("(", r"\(").replace(")", r"\)")):
            E.world_pairs(world)
    with pytest.raises(E.ConfigError, match="sorted by name"):
        SMALL.replace(world=(("mu_contact", 0.35), ("flow_noise", 0.05))).validate()


def test_migrate_on_a_ring_by_hand():
    """Run r's first m rows (its elites, best first) replace the last m rows of run r + 1."""
    pops = jnp.arange(3 * 4 * 2, dtype=jnp.float32).reshape(3, 4, 2)
    out = np.asarray(ga_ops.migrate(pops, 1))
    p = np.asarray(pops)
    np.testing.assert_array_equal(out[:, :3], p[:, :3])  # elites and the other children stay
    np.testing.assert_array_equal(out[0, 3], p[2, 0])
    np.testing.assert_array_equal(out[1, 3], p[0, 0])
    np.testing.assert_array_equal(out[2, 3], p[1, 0])
    two = np.asarray(ga_ops.migrate(pops, 2))
    np.testing.assert_array_equal(two[1, 2:], p[0, :2])


def test_islands_migrate_between_chunks_and_resume_bit_for_bit(tmp_path):
    """migrate_every 2: after generation 2 the checkpoint is the independent
    runs' populations with run r's 2 elites in the last rows of run r + 1;
    the runs then differ from independent ones, and a resume across the
    migration is the uninterrupted run, bit for bit."""
    free, isl, res = (str(tmp_path / x) for x in ("free", "isl", "res"))
    islands = SMALL.replace(migrate_every=2, migrants=2)
    driver.evolve(free, SMALL.replace(generations=2), progress=False)
    driver.evolve(isl, islands.replace(generations=2), progress=False)
    a = R.load_checkpoint(free, SMALL).pops
    b = R.load_checkpoint(isl, islands).pops
    np.testing.assert_array_equal(b[:, :6], a[:, :6])
    np.testing.assert_array_equal(b[1, 6:], a[0, :2])
    np.testing.assert_array_equal(b[0, 6:], a[1, :2])
    np.testing.assert_array_equal(R.load_stats(isl), R.load_stats(free))  # generations 0-1: no migration yet
    driver.evolve(free, SMALL, resume=True, progress=False)
    driver.evolve(isl, islands, resume=True, progress=False)
    driver.evolve(res, islands, progress=False)  # uninterrupted
    assert not np.array_equal(R.load_stats(isl)[:, 2:], R.load_stats(free)[:, 2:])
    np.testing.assert_array_equal(R.load_stats(res), R.load_stats(isl))
    np.testing.assert_array_equal(R.load_checkpoint(res, islands).pops, R.load_checkpoint(isl, islands).pops)
    for changes, message in ((dict(migrate_every=3), "multiple of checkpoint_every"),
                             (dict(migrate_every=2, runs=1), "runs >= 2"),
                             (dict(migrate_every=2, migrants=3), r"migrants must be in 1\.\.2"),
                             (dict(migrate_every=2, migrants=0), "migrants must be in")):
        with pytest.raises(ConfigError, match=message):
            SMALL.replace(**changes).validate()
    with pytest.raises(ConfigError, match="migrate_every"):  # not silently changed on resume
        driver.evolve(isl, SMALL.replace(generations=6), resume=True, progress=False)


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
