"""evolution/objectives/trials.py: the Fig. 2a and mixed trial sets (their scenes, f1 scaling, keys)
and their refusals."""

import json

import jax
import numpy as np
import pytest

from jaxtransport import scenarios
from jaxtransport.config import ConfigError, MASS_PER_ROBOT
from jaxtransport.evolution import engine as E

from tests.helpers import FIG2A, _one_generation, fig2a_trials


MIXED = FIG2A.replace(trial_set="mixed", trials=7, paper_trials=3, obj_length=0.4, obj_mass=0.5)

def test_fig2a_trials_are_grid_conditions_and_valid_scenes():
    params = FIG2A.sim_params()
    trials = fig2a_trials(jax.random.key(5), params, FIG2A.replace(trials=40))
    assert sorted(trials) == [3, 6]
    seen_long = seen_short = 0
    for n, (keys, bodies, p) in trials.items():
        assert keys.shape == (20,) and bodies.robot_pos.shape == (20, n, 2)
        length, mass = np.asarray(p.obj_length), np.asarray(p.obj_mass)
        np.testing.assert_allclose(sorted(set(length.tolist())), [0.3, 0.4], rtol=1e-6)
        np.testing.assert_allclose(sorted(set(mass.tolist())), sorted(n * np.array(MASS_PER_ROBOT)), rtol=1e-6)
        # the rest of the world is the evolution's, trial for trial
        np.testing.assert_array_equal(np.asarray(p.push_force), np.full(20, np.asarray(params.push_force)))
        for t in range(20):
            one = jax.tree_util.tree_map(lambda x, t=t: x[t], p)
            b = jax.tree_util.tree_map(lambda x, t=t: x[t], bodies)
            scenarios.validate_scene(b, one, FIG2A.sim_config().replace(n_robots=n))
            pos = np.asarray(b.robot_pos)
            # half the group (ceil) on one side, the rest opposite, 0.5 m out (+- the 2 cm jitter)
            if np.all(np.abs(np.abs(pos[:, 1]) - 0.5) < 0.021):
                seen_long += 1
                assert np.sum(pos[:, 1] < 0) == (n + 1) // 2
            else:
                assert np.all(np.abs(np.abs(pos[:, 0]) - 0.5) < 0.021)
                seen_short += 1
                assert np.sum(pos[:, 0] < 0) == (n + 1) // 2
    assert seen_long > 5 and seen_short > 5
    # every group size draws its own trials
    a, b = trials[3][2].obj_length, trials[6][2].obj_length
    assert not np.array_equal(np.asarray(a), np.asarray(b))

@pytest.mark.slow
def test_fig2a_f1_is_scaled_to_the_reference_group():
    """After one control step every robot is still ~its start distance d from
    the object: f1 = (4 / N) * sum(1 - d) per trial, whatever N (unscaled, the
    6-robot trials would weigh 1.5 times the 4-robot ones)."""
    cfg = FIG2A
    params, key, pop, comp = _one_generation(cfg)
    expect = []
    for n, (_, bodies, _) in fig2a_trials(key, params, cfg).items():
        d = np.linalg.norm(np.asarray(bodies.robot_pos), axis=-1)  # object at the origin
        expect.append(4 / n * np.sum(1 - d, -1))
    f1 = np.mean(np.concatenate(expect))
    # one step moves a robot at most v_max * dt = 1.7 cm
    np.testing.assert_allclose(comp[:, 0], f1, atol=4 * 0.017)
    unscaled = np.mean(np.concatenate([e * n / 4 for e, n in zip(expect, (3, 6))]))
    assert abs(unscaled - f1) > 0.15
    np.testing.assert_allclose(comp[:, 2], 1.0)  # f3: no trial ended early
    assert np.all(comp[:, 1] < 0.01)

@pytest.mark.slow
def test_mixed_scores_paper_and_grid_trials_together():
    """"mixed" = the mean over its 3 paper trials (4 robots on a 0.5 m circle
    around the configured 40 cm / 500 g object) and its 4 grid trials (2 per
    group size, f1 scaled to 4 robots): after one step f1 is the hand-computed
    sum(1 - d) over the start distances, weighted 3 : 4."""
    cfg = MIXED.validate()
    assert cfg.objective.trials.grid_trials(cfg) == 4 and cfg.objective.trials.groups(cfg) == (3, 6)
    params = cfg.sim_params()
    key = jax.random.key(12)
    pop = jax.random.uniform(jax.random.key(1), (cfg.population, 165))
    comp = np.asarray(E.evaluate_generation(key, pop, params, cfg))
    grid = fig2a_trials(key, params, cfg)
    assert {n: k.shape for n, (k, _, _) in grid.items()} == {3: (2,), 6: (2,)}
    expect = [4 / n * np.sum(1 - np.linalg.norm(np.asarray(b.robot_pos), axis=-1), -1) for n, (_, b, _) in grid.items()]
    sim = cfg.sim_config()
    keys = jax.random.split(jax.random.fold_in(key, 0), 3)
    paper = [scenarios.evolution_start(k, params, sim) for k in keys]
    for b in paper:  # the configured object, the paper's circle start
        assert np.asarray(b.robot_pos).shape == (4, 2)
        np.testing.assert_allclose(np.linalg.norm(np.asarray(b.robot_pos), axis=-1), 0.5, atol=0.03)
    assert float(params.obj_length) == pytest.approx(0.4) and float(params.obj_mass) == pytest.approx(0.5)
    expect.append(np.array([np.sum(1 - np.linalg.norm(np.asarray(b.robot_pos), axis=-1)) for b in paper]))
    f1 = np.mean(np.concatenate(expect))
    np.testing.assert_allclose(comp[:, 0], f1, atol=4 * 0.017)
    np.testing.assert_allclose(comp[:, 2], 1.0)
    # exactly the 3 : 4 weighted mean of the two sets evaluated on their own
    # (the grid trials with the same key, the paper's with fold_in(key, 0))
    grid_only = np.asarray(E.evaluate_generation(key, pop, params, FIG2A.replace(trials=4)))
    paper_cfg = FIG2A.replace(trial_set="paper", group_sizes=(), trials=3, obj_length=0.4, obj_mass=0.5)
    paper_only = np.asarray(E.evaluate_generation(jax.random.fold_in(key, 0), pop, params, paper_cfg))
    np.testing.assert_allclose(comp, (4 * grid_only + 3 * paper_only) / 7, rtol=2e-6, atol=1e-7)
    assert np.max(np.abs(comp - (grid_only + paper_only) / 2)) > 1e-4

@pytest.mark.slow
def test_paper_groups_scale_mass_and_f1_to_the_reference_group():
    """``paper_groups=(2, 4)`` with ``n_robots=4``: 2 paper trials per group
    size, each on the paper's circle start around the 40 cm object; the
    2-robot trials get 500 g x 2 / 4 and f1 x 4 / 2. The mean equals the
    three parts evaluated on their own (the 4-robot trials as a paper run
    with the 2 trials of key fold_in(fold_in(key, 0), 4)), weighted 4 : 2 : 2."""
    cfg = MIXED.replace(trials=8, paper_trials=4, paper_groups=(2, 4)).validate()
    assert cfg.objective.trials.paper_trial_groups(cfg) == (2, 4)
    assert MIXED.objective.trials.paper_trial_groups(MIXED) == (4,)
    params = cfg.sim_params()
    key = jax.random.key(13)
    pop = jax.random.uniform(jax.random.key(2), (cfg.population, 165))
    comp = np.asarray(E.evaluate_generation(key, pop, params, cfg))
    grid_only = np.asarray(E.evaluate_generation(key, pop, params, FIG2A.replace(trials=4)))
    paper = FIG2A.replace(trial_set="paper", group_sizes=(), trials=2, obj_length=0.4, obj_mass=0.5)
    pkey = jax.random.fold_in(key, 0)
    four = np.asarray(E.evaluate_generation(jax.random.fold_in(pkey, 4), pop, params, paper))
    two_cfg = paper.replace(n_robots=2, obj_mass=0.25)
    two = np.asarray(E.evaluate_generation(jax.random.fold_in(pkey, 2), pop, two_cfg.sim_params(), two_cfg))
    two_scaled = two * np.array([2.0, 1.0, 1.0])
    np.testing.assert_allclose(comp, (4 * grid_only + 2 * two_scaled + 2 * four) / 8, rtol=2e-6, atol=1e-6)
    # by hand after one step: the 2-robot trials' f1 is 2 x sum(1 - 0.5 m)
    keys = jax.random.split(jax.random.fold_in(pkey, 2), 2)
    starts = [scenarios.evolution_start(k, two_cfg.sim_params(), two_cfg.sim_config()) for k in keys]
    d = np.array([np.linalg.norm(np.asarray(b.robot_pos), axis=-1) for b in starts])
    assert d.shape == (2, 2)
    np.testing.assert_allclose(two_scaled[:, 0], np.mean(2 * np.sum(1 - d, -1)), atol=4 * 0.017)
    # unscaled, the 2-robot trials would count half
    assert np.max(np.abs(comp - (4 * grid_only + 2 * two + 2 * four) / 8)) > 0.05
    # paper_groups=(n_robots,) is the default: the same keys, the same bits
    same = np.asarray(E.evaluate_generation(key, pop, params, MIXED.replace(paper_groups=(4,)).validate()))
    np.testing.assert_array_equal(same, np.asarray(E.evaluate_generation(key, pop, params, MIXED)))
    back = E.EvoConfig.from_json(json.loads(json.dumps(cfg.to_json())))
    assert back == cfg and back.objective.trials.paper_groups == (2, 4)

@pytest.mark.parametrize("changes, message", [
    (dict(paper_groups=(2, 4)), "paper trials \\(3\\) must be a multiple of the 2 paper_groups"),
    (dict(paper_groups=(4, 4), paper_trials=4, trials=8), "paper_groups must be distinct"),
    (dict(paper_groups=(0,)), "paper_groups must be distinct sizes in 1..64"),
    (dict(trial_set="fig2a", paper_trials=0, obj_length=0.3, obj_mass=0.6, paper_groups=(4,)),
     "paper_groups applies to trial_set mixed only"),
])
def test_bad_paper_groups_are_refused(changes, message):
    with pytest.raises(ConfigError, match=message):
        MIXED.replace(**changes).validate()

@pytest.mark.parametrize("changes, message", [
    (dict(paper_trials=0), "paper_trials must be in 1..trials-1"),
    (dict(paper_trials=7), "paper_trials must be in 1..trials-1"),
    (dict(paper_trials=2), "grid trials \\(5\\) must be a multiple of the 2 group sizes"),
    (dict(trial_set="fig2a", obj_length=0.3, obj_mass=0.6), "paper_trials applies to trial_set mixed only"),
])
def test_bad_mixed_configs_are_refused(changes, message):
    with pytest.raises(ConfigError, match=message):
        MIXED.replace(**changes).validate()

@pytest.mark.parametrize("changes, message", [
    (dict(trial_set="fig3"), "unknown trial_set"),
    (dict(trials=7), "grid trials \\(7\\) must be a multiple of the 2 group sizes"),
    (dict(group_sizes=(3, 3)), "distinct"),
    (dict(group_sizes=(0, 4)), "distinct sizes in 1..64"),
    (dict(trial_set="paper"), "group_sizes apply to trial_set fig2a or mixed only"),
    (dict(obj_mass=0.9), "do not apply"),
    (dict(init_from="x", algorithm="openai-es", n_elite=8, n_parents=60), "init_from"),
])
def test_bad_trial_set_configs_are_refused(changes, message):
    with pytest.raises(ConfigError, match=message):
        FIG2A.replace(**changes).validate()

def test_default_fig2a_groups_and_json_round_trip():
    cfg = FIG2A.replace(group_sizes=(), trials=12)
    assert cfg.validate().objective.trials.groups(cfg) == (3, 4, 5, 6)
    assert E.EvoConfig().objective.trials.groups(E.EvoConfig()) == (4,)
    back = E.EvoConfig.from_json(json.loads(json.dumps(FIG2A.to_json())))
    assert back == FIG2A and back.objective.trials.group_sizes == (3, 6)
    assert E.EvoConfig.from_json(json.loads(json.dumps(MIXED.to_json()))) == MIXED
    # a config.json written before "mixed" existed reads back (paper_trials 0)
    old = {k: v for k, v in FIG2A.flat().items() if k != "paper_trials"}
    assert E.EvoConfig.from_json(old) == FIG2A


SHAPES = E.EvoConfig(runs=1, generations=1, population=3, trials=4, steps=12, n_elite=1, n_parents=2).replace(
    trial_set="shapes", objects=("box:0.3,0.06", "disc:0.1"))


def test_shapes_trials_round_trip_and_refusals():
    cfg = SHAPES.validate()
    assert cfg.objective.trials.to_json() == {"name": "shapes", "objects": ["box:0.3,0.06", "disc:0.1"]}
    assert E.EvoConfig.from_json(json.loads(json.dumps(cfg.to_json()))) == cfg
    assert "2 trials around each of box:0.3,0.06, disc:0.1" in cfg.objective.trials.describe(cfg)
    for changes, words in [(dict(trials=3), "multiple of the 2 objects"),
                           (dict(objects=("disc:0.1", "disc:0.1")), "distinct"),
                           (dict(objects=("polygon:0,0;0,1;1,0",)), "clockwise"),
                           (dict(objects=()), "needs objects")]:
        with pytest.raises(ConfigError, match=words):
            SHAPES.replace(**changes).validate()
    with pytest.raises(ConfigError, match="objects apply to trial_set shapes only"):
        E.EvoConfig().replace(objects=("disc:0.1",)).validate()


def test_shapes_trials_score_each_object_with_its_own_trials():
    """The cuboid's share of a shapes trial set is the paper's trial around
    that cuboid; the disc's its own trials (other keys, another shape)."""
    cfg = SHAPES.validate()
    pop = jax.random.uniform(jax.random.key(0), (3, 165))
    comps = np.asarray(cfg.objective.trials.components(jax.random.key(1), pop, cfg.sim_params(), cfg))
    assert comps.shape == (3, 4, 3) and np.all(np.isfinite(comps))
    # the first object's trials are PaperTrials' trials with the keys fold_in(key, 1000)
    paper = cfg.replace(trial_set="paper", objects=(), trials=2)
    ref = np.asarray(paper.objective.trials.components(jax.random.fold_in(jax.random.key(1), 1000), pop,
                                                      paper.sim_params(), paper))
    np.testing.assert_allclose(comps[:, :2], ref, rtol=1e-6, atol=1e-6)
    assert not np.allclose(comps[:, 2:], comps[:, :2])
