"""evolution/engine.py: scan equals loop, one compiled program per shape, host ticks keep the bits,
fitness rises."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.evolution import engine as E
from jaxtransport.io import driver, rundir as R

from tests.helpers import SMALL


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

@pytest.mark.slow
def test_short_evolution_raises_fitness(tmp_path):
    cfg = E.EvoConfig(runs=1, generations=8, population=24, n_elite=4, n_parents=12, trials=3, steps=120,
                      n_robots=4, checkpoint_every=8, seed=1)
    driver.evolve(str(tmp_path / "r"), cfg, progress=False)
    s = R.load_stats(str(tmp_path / "r"))[0]
    assert s[-2:, 0].mean() > s[:2, 0].mean() + 0.2, s[:, 0]
    assert s[-2:, 1].mean() > s[:2, 1].mean(), s[:, 1]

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
