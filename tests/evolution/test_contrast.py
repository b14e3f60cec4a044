"""evolution/contrast.py: the jax Table 1 count agrees with the NumPy one of analysis/events.py on
hand-built and random contact sequences and on recorded trials, and the generation's fitness gains
the
bonus term."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.analysis import events
from jaxtransport.evolution import contrast, engine as E


DT = 0.13

def _jax_count(touch, face, along):
    t = jnp.asarray(np.asarray(touch, bool)[:, None])
    return int(contrast.first_long_side_events(t, jnp.asarray(np.asarray(face, np.int32)[:, None]),
                                               jnp.asarray(np.asarray(along, np.float32)[:, None]), DT)[0])

def _np_count(touch, face, along):
    return events.first_long_side_count(touch, face, along, DT)["events"]

def _seq(*parts):
    """(touch, face, along) from parts (steps, touching, face, along m)."""
    touch, face, along = [], [], []
    for n, on, f, a in parts:
        touch += [on] * n
        face += [f] * n
        along += [a] * n
    return np.array(touch), np.array(face), np.array(along)

HAND = [
    # (parts, Table 1 count): two repositionings on the first long face
    (((5, True, 0, 0.00), (3, False, 0, 0.02), (5, True, 0, 0.05), (4, False, 0, 0.0), (5, True, 0, -0.05)), 2),
    # 23 steps without contact put the episodes 24 steps (3.12 s) apart: too long; 22 (2.99 s) do not
    (((5, True, 0, 0.00), (23, False, 0, 0.0), (5, True, 0, 0.05)), 0),
    (((5, True, 0, 0.00), (22, False, 0, 0.0), (5, True, 0, 0.05)), 1),
    # a shift under 1 cm is no repositioning
    (((5, True, 0, 0.00), (3, False, 0, 0.0), (5, True, 0, 0.005)), 0),
    # back on another face: no event
    (((5, True, 0, 0.00), (3, False, 1, 0.0), (5, True, 1, 0.02)), 0),
    # a short face first, then the long face 2 (the first long one) twice
    (((4, True, 1, 0.00), (2, False, 1, 0.0), (5, True, 2, 0.0), (2, False, 2, 0.0), (5, True, 2, 0.1)), 1),
    # after the opposite long face is touched, events on the first no longer count
    (((5, True, 0, 0.0), (2, False, 0, 0.0), (5, True, 0, 0.1), (10, False, 3, 0.0), (3, True, 2, 0.0),
      (3, False, 0, 0.0), (3, True, 0, 0.0), (2, False, 0, 0.0), (3, True, 0, 0.1)), 1),
    # the trial starts in contact; never touching gives 0
    (((3, True, 2, -0.1), (1, False, 2, 0.0), (3, True, 2, 0.1)), 1),
    (((30, False, 0, 0.0),), 0),
]

@pytest.mark.parametrize("parts,expected", HAND)
def test_count_hand_built(parts, expected):
    seq = _seq(*parts)
    assert _np_count(*seq) == expected
    assert _jax_count(*seq) == expected

def test_count_random_sequences_agree_with_numpy():
    rng = np.random.default_rng(0)
    B, T = 300, 120
    # piecewise contact: runs of 1-30 steps, faces mostly the long ones, along points on a 1 cm x 0.7 grid
    touch = np.zeros((T, B), bool)
    face = np.zeros((T, B), np.int32)
    along = np.zeros((T, B), np.float32)
    for b in range(B):
        t, f = 0, 0
        while t < T:
            n = int(rng.integers(1, 10))
            f = f if rng.random() < 0.7 else rng.choice(4, p=[0.4, 0.1, 0.4, 0.1])  # faces change now and then
            touch[t:t + n, b] = rng.random() < 0.5
            face[t:t + n, b] = f
            along[t:t + n, b] = 0.007 * rng.integers(-20, 20)
            t += n
    got = np.asarray(contrast.first_long_side_events(jnp.asarray(touch), jnp.asarray(face), jnp.asarray(along), DT))
    want = np.array([_np_count(touch[:, b], face[:, b], along[:, b]) for b in range(B)])
    assert want.sum() > 100 and (want == 0).sum() > 30  # the sequences do have events
    np.testing.assert_array_equal(got, want)

def test_faces_agree_with_numpy():
    rng = np.random.default_rng(1)
    r = rng.uniform(-0.4, 0.4, (500, 2)).astype(np.float32)
    o = rng.uniform(-0.1, 0.1, (500, 2)).astype(np.float32)
    th = rng.uniform(-np.pi, np.pi, 500).astype(np.float32)
    f, a = contrast.faces(r[:, 0], r[:, 1], o[:, 0], o[:, 1], th, 0.3, 0.06)
    fn, an = events.faces(r, o, th, 0.3, 0.06)
    np.testing.assert_array_equal(np.asarray(f), fn)
    np.testing.assert_allclose(np.asarray(a), an, atol=1e-5)

@pytest.fixture(scope="module")
def genotypes():
    """Two packaged genotypes that touch the object and reposition."""
    from jaxtransport.io.controllers import packaged_champion

    return jnp.stack([jnp.asarray(packaged_champion(n)["genotype"], jnp.float32) for n in ("best", "paper")])

def test_scores_match_recorded_trials(genotypes):
    """The score from the NumPy count on the same recorded trials (the
    population batch draws other bits than run_batch would)."""
    cfg = E.EvoConfig(population=2, n_elite=1, n_parents=2, trials=2, steps=20).replace(table1_trials=4).validate()
    params = cfg.sim_params()
    key = jax.random.key(5)
    got = np.asarray(jax.jit(lambda k, p: contrast.scores(k, p, params, cfg, 4))(key, genotypes))
    touch, face, along, dt = (np.asarray(x) for x in jax.jit(
        lambda k, p: contrast.traces(k, p, params, cfg, 4))(key, genotypes))
    assert touch.shape == (contrast.STEPS_60S, 2 * 8) and np.allclose(dt, DT)
    counts = np.array([_np_count(touch[:, i], face[:, i], along[:, i]) for i in range(16)]).reshape(2, 8)
    assert counts.sum() > 0 and touch.any(0).all()  # every trial touches the object; some reposition
    want = (counts[:, :4] >= 1).mean(1) - (counts[:, 4:] >= 1).mean(1)
    np.testing.assert_allclose(got, want, atol=1e-6)
    _, _, per, _ = contrast.trials(key, params, 4, contrast.sim_config(cfg))
    force = np.asarray(per.counter_force)
    assert np.all(force[:4] == 0) and np.all(force[4:] > 0)  # the hand pushes in the non-static trials only

@pytest.mark.slow
def test_generation_fitness_gains_the_weighted_contrast(genotypes):
    base = E.EvoConfig(population=2, n_elite=1, n_parents=2, trials=2, steps=20)
    cfg = base.replace(table1_trials=2, table1_weight=0.4).validate()
    inputs = E.program_inputs(cfg)
    rkey = E.run_key(0, 0)
    step = jax.jit(E.generation_step, static_argnames="cfg")
    _, (row, _) = step(genotypes, jnp.int32(3), rkey, inputs, cfg)
    _, (row0, _) = step(genotypes, jnp.int32(3), rkey, inputs, base.validate())
    row, row0 = np.asarray(row), np.asarray(row0)
    k_eval = jax.random.split(jax.random.fold_in(rkey, 3))[0]
    c = np.asarray(contrast.scores(k_eval, genotypes, inputs.params, cfg, 2))
    comp = np.asarray(E.evaluate_generation(k_eval, genotypes, inputs.params, cfg))
    fit = comp[:, 0] + comp[:, 1] - comp[:, 2] + 0.4 * c
    b = int(np.argmax(fit))
    assert row[0] == pytest.approx(fit[b], abs=1e-5)
    assert row[1] == pytest.approx(fit.mean(), abs=1e-5)
    np.testing.assert_allclose(row[3:6], comp[b], atol=1e-6)  # f1, f2, f3 stay the group trials'
    # the group trials are the same as without the option (their keys unchanged)
    assert len(row0) == 9 and len(row) == 11
    np.testing.assert_allclose(row0[6:], row[6:9], atol=1e-6)
    # stats.csv's best_table1 and mean_table1: the bonus term itself
    assert E.stats_columns(cfg)[9:] == ("best_table1", "mean_table1")
    np.testing.assert_allclose(row[9:], [0.4 * c[b], 0.4 * c.mean()], atol=1e-6)

@pytest.mark.slow
def test_generation_fitness_with_the_gate(genotypes):
    """The gated generation: fitness = f1 + f2 - f3 + W x contrast x min(1, f2 / D)
    per genotype, with the same contrast and group trials as ungated."""
    base = E.EvoConfig(population=2, n_elite=1, n_parents=2, trials=2, steps=60).replace(table1_trials=2, table1_weight=0.4)
    cfg = base.replace(table1_gate=0.05).validate()
    inputs = E.program_inputs(cfg)
    rkey = E.run_key(0, 0)
    _, (row, _) = jax.jit(E.generation_step, static_argnames="cfg")(genotypes, jnp.int32(3), rkey, inputs, cfg)
    k_eval = jax.random.split(jax.random.fold_in(rkey, 3))[0]
    c = np.asarray(contrast.scores(k_eval, genotypes, inputs.params, cfg, 2))
    comp = np.asarray(E.evaluate_generation(k_eval, genotypes, inputs.params, cfg))
    fit = comp[:, 0] + comp[:, 1] - comp[:, 2] + 0.4 * c * np.minimum(1.0, comp[:, 1] / 0.05)
    np.testing.assert_allclose(np.asarray(row)[[0, 1]], [fit.max(), fit.mean()], atol=1e-5)

def test_single_robot_trials_use_the_evolution_solver():
    """contrast.sim_config: the EvoConfig's solver and ground, one robot, the hand."""
    cfg = E.EvoConfig(substeps=3, iterations=4, friction_nx=8, ground="points").replace(table1_trials=1).validate()
    sim = contrast.sim_config(cfg)
    assert (sim.n_robots, sim.substeps, sim.iterations, sim.friction_nx, sim.ground) == (1, 3, 4, 8, "points")
    assert sim.counter_push and sim.counter_rule == "pushing" and not sim.walls

@pytest.mark.slow
def test_es_generation_gains_the_contrast_too():
    """--algorithm openai-es: the ES's sampled population is scored the same
    way (group fitness + W x contrast), and the ES mean moves on that fitness."""
    cfg = E.EvoConfig(algorithm="openai-es", population=4, n_elite=0, n_parents=2, trials=2, steps=20).replace(table1_trials=2, table1_weight=0.4).validate()
    inputs = E.program_inputs(cfg)
    state = jax.tree_util.tree_map(lambda x: x[0], E.initial_state(cfg.replace(runs=1)))
    rkey = E.run_key(0, 0)
    nxt, (row, best_g) = jax.jit(E.generation_step, static_argnames="cfg")(state, jnp.int32(2), rkey, inputs, cfg)
    k_eval, k_ga = jax.random.split(jax.random.fold_in(rkey, 2))
    pop = E.ask(k_ga, state, cfg, inputs.rates)
    c = np.asarray(contrast.scores(k_eval, pop, inputs.params, cfg, 2))
    comp = np.asarray(E.evaluate_generation(k_eval, pop, inputs.params, cfg))
    fit = comp[:, 0] + comp[:, 1] - comp[:, 2] + 0.4 * c
    np.testing.assert_allclose(np.asarray(row)[[0, 1]], [fit.max(), fit.mean()], atol=1e-5)
    np.testing.assert_allclose(np.asarray(best_g), np.asarray(pop)[int(np.argmax(fit))], atol=1e-6)
    want = E.tell(k_ga, state, jnp.asarray(fit), cfg, inputs.rates)
    for a, b in zip(jax.tree_util.tree_leaves(nxt), jax.tree_util.tree_leaves(want)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-5)
