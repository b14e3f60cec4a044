"""The named deviations of evolution: the Fig. 2a and mixed trial sets and
starting from the populations of another run (``trial_set``,
``paper_trials``, ``init_from``)."""

import json
import os

import jax
import numpy as np
import pytest

from jaxtransport import scenarios
from jaxtransport.cli import main
from jaxtransport.config import MASS_PER_ROBOT, ConfigError
from jaxtransport.evolution import engine as E
from jaxtransport.evolution import objectives as O
from jaxtransport.io import driver, sources
from jaxtransport.io import rundir as R
from tests._scripts import script_main

FIG2A = E.EvoConfig(runs=1, generations=2, population=4, n_elite=1, n_parents=3, trials=8, steps=1,
                    checkpoint_every=1).replace(trial_set="fig2a", group_sizes=(3, 6))
MIXED = FIG2A.replace(trial_set="mixed", trials=7, paper_trials=3, obj_length=0.4, obj_mass=0.5)


def fig2a_trials(key, params, cfg):
    """The grid trials of ``cfg``'s trial set."""
    t = cfg.objective.trials
    return O.grid_trials(key, params, cfg, t.grid_trials(cfg), t.groups(cfg))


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


def _one_generation(cfg):
    """The world, trial key, a random population and its fitness components
    (P, 3) under ``cfg``: one generation's evaluation."""
    params = cfg.sim_params()
    key = jax.random.key(11)
    pop = jax.random.uniform(jax.random.key(0), (cfg.population, 165))
    return params, key, pop, np.asarray(E.evaluate_generation(key, pop, params, cfg))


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


def test_worst_trials_mean_by_hand():
    """The mean components over the worst k trials by F = f1 + f2 - f3
    (F = 1, 3, 2, 0.5 here: the worst two are trials 3 and 0)."""
    comps = np.array([[[1, 0, 0], [3, 0, 0], [2, 0, 0], [0, 1, 0.5]]], np.float32)
    np.testing.assert_allclose(O.worst_trials_mean(comps, 2), [[0.5, 0.5, 0.25]])
    np.testing.assert_allclose(O.worst_trials_mean(comps, 1), [[0, 1, 0.5]])
    np.testing.assert_allclose(O.worst_trials_mean(comps, 4), comps.mean(1))
    assert [O.WorstTrials(q).count(FIG2A) for q in (1.0, 0.5, 0.3, 0.01)] == [8, 4, 3, 1]


def test_fitness_worst_averages_the_worst_trials():
    """fitness_worst 0.25 on 8 one-step grid trials: the components are the
    mean over each genotype's two worst trials, each trial run on its own
    here (f1 scaled as the engine does), not over all eight; at 1 they are
    the paper's mean, bit for bit."""
    from jaxtransport import policies
    from jaxtransport.fitness import fitness_components
    from jaxtransport.rollout import run_population

    cfg = FIG2A.replace(fitness_worst=0.25).validate()
    params, key, pop, comp = _one_generation(cfg)
    per_trial = []
    for n, (keys, bodies, tp) in fig2a_trials(key, params, cfg).items():
        final = run_population(keys, bodies, pop, tp, cfg.sim_config().replace(n_robots=n), policies.CTRNN,
                               cfg.steps, None, share=cfg.runs, params_batched=True)
        per_trial.append(np.asarray(fitness_components(final, cfg.steps)) * np.array([4 / n, 1.0, 1.0]))
    per_trial = np.concatenate(per_trial, 1)  # (P, 8, 3)
    f = per_trial[..., 0] + per_trial[..., 1] - per_trial[..., 2]
    worst2 = np.take_along_axis(per_trial, np.argsort(f, 1, kind="stable")[:, :2, None], 1).mean(1)
    np.testing.assert_allclose(comp, worst2, rtol=1e-5, atol=1e-6)
    mean = np.asarray(E.evaluate_generation(key, pop, params, FIG2A))
    np.testing.assert_allclose(mean, per_trial.mean(1), rtol=1e-5, atol=1e-6)
    assert np.all(mean[:, 0] - comp[:, 0] > 0.02)  # the two differ far beyond float rounding
    np.testing.assert_array_equal(mean, np.asarray(E.evaluate_generation(key, pop, params,
                                                                          FIG2A.replace(fitness_worst=1.0))))
    # fitness_mean_share 0.25: a quarter of the mean over all eight, three quarters the worst two
    mixed = np.asarray(E.evaluate_generation(key, pop, params, cfg.replace(fitness_mean_share=0.25).validate()))
    np.testing.assert_allclose(mixed, 0.75 * worst2 + 0.25 * per_trial.mean(1), rtol=1e-5, atol=1e-6)
    for bad in (0.0, 1.5, -0.5):
        with pytest.raises(ConfigError, match="fitness_worst must be in"):
            FIG2A.replace(fitness_worst=bad).validate()
    for bad in (-0.1, 1.0):
        with pytest.raises(ConfigError, match="fitness_mean_share must be in"):
            cfg.replace(fitness_mean_share=bad).validate()
    with pytest.raises(ConfigError, match="it needs fitness_worst < 1"):
        FIG2A.replace(fitness_mean_share=0.2).validate()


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
    (dict(paper_groups=(0,)), "paper_groups must be distinct sizes in 1..16"),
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
    (dict(group_sizes=(0, 4)), "distinct sizes in 1..16"),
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


@pytest.mark.slow
def test_init_from_starts_from_the_saved_populations(tmp_path, capsys):
    src, dst, again = (str(tmp_path / x) for x in ("src", "dst", "again"))
    driver.evolve(src, FIG2A.replace(runs=2), progress=False)
    with np.load(os.path.join(src, "checkpoint.npz")) as z:
        pops = z["state_0"]
    cfg = FIG2A.replace(init_from=src, seed=3)
    driver.evolve(dst, cfg, progress=False)
    np.testing.assert_array_equal(np.load(os.path.join(dst, "init_populations.npy")), pops[:1])
    saved = R.load_config(dst)
    assert saved.hooks.init_from == src and saved.hooks.init_generations == 2
    # the elite of the first generation comes from the source population
    best0 = np.load(os.path.join(dst, "best_genotypes.npy"))[0, 0]
    assert np.any(np.all(pops[0] == best0, -1))
    # the same command, the same bits; and it resumes like any run
    driver.evolve(again, cfg, progress=False)
    np.testing.assert_array_equal(R.load_stats(again), R.load_stats(dst))
    driver.evolve(dst, saved.replace(generations=3), resume=True, progress=False)
    assert R.load_stats(dst).shape[1] == 3
    capsys.readouterr()
    assert main(["evolve", "--resume", dst, "--generations", "4", "--no-progress"]) == 0
    out = capsys.readouterr().out  # the populations come from the checkpoint now: said as where it began
    assert f"resumed; the run started from the populations of {src}" in out and R.load_stats(dst).shape[1] == 4
    # bad sources: a clear message, exit code 2, nothing written
    for args, message in (
        (["--init-from", str(tmp_path / "none")], "not a run directory"),
        (["--init-from", src, "--runs", "3"], "fewer than the 3"),
        (["--init-from", src, "--population", "6"], "4 genotypes per run"),
    ):
        out = str(tmp_path / "bad")
        rc = main(["evolve", "--trial-set", "fig2a", "--group-sizes", "3,6", "--population", "4", "--trials", "8",
                   "--steps", "1", "--generations", "1", "--out", out, "--no-progress"] + args)
        assert rc == 2 and message in capsys.readouterr().err
        assert not os.path.exists(os.path.join(out, "config.json"))


def test_init_from_pools_several_run_directories(tmp_path, capsys):
    """``--init-from A,B``: run r starts from run r of both, an equal share of
    each population in the order given (the elites first); a directory named
    twice is refused before anything is written."""
    a, b, dst = (str(tmp_path / x) for x in ("a", "b", "dst"))
    driver.evolve(a, FIG2A.replace(runs=2), progress=False)
    driver.evolve(b, FIG2A.replace(runs=2, seed=5, generations=3), progress=False)
    pops = []
    for d in (a, b):
        with np.load(os.path.join(d, "checkpoint.npz")) as z:
            pops.append(z["state_0"])
    assert not np.array_equal(pops[0], pops[1])
    cfg = FIG2A.replace(runs=2, init_from=f"{a},{b}", seed=3)
    driver.evolve(dst, cfg, progress=False)
    init = np.load(os.path.join(dst, "init_populations.npy"))
    assert init.shape == pops[0].shape
    for r in range(2):
        np.testing.assert_array_equal(init[r, :2], pops[0][r, :2])
        np.testing.assert_array_equal(init[r, 2:], pops[1][r, :2])
    # the most generations of the two sources
    assert R.load_config(dst).hooks.init_generations == 3
    # three into four genotypes: 2, 1, 1
    init3, _ = sources.initial_populations(cfg.replace(init_from=f"{b}, {a},{dst}"))
    np.testing.assert_array_equal(init3[:, :2], pops[1][:, :2])
    np.testing.assert_array_equal(init3[:, 2], pops[0][:, 0])
    out = str(tmp_path / "bad")
    for arg, message in ((f"{a},{a}", "named twice"), (f"{a},{a}/", "named twice"), (" , ", "no run directory")):
        rc = main(["evolve", "--trial-set", "fig2a", "--group-sizes", "3,6", "--population", "4", "--trials", "8",
                   "--steps", "1", "--generations", "1", "--out", out, "--no-progress", "--init-from", arg])
        assert rc == 2 and message in capsys.readouterr().err
        assert not os.path.exists(os.path.join(out, "config.json"))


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


def test_kept_populations_start_a_run_from_a_past_generation(tmp_path, capsys):
    """``keep_every``: the populations after every K-th generation stay in
    ``populations/``, equal to the checkpoint of a run stopped there; ``DIR@G``
    starts a run from them, and a generation not kept is refused by name."""
    src, short, dst = (str(tmp_path / x) for x in ("src", "short", "dst"))
    cfg = FIG2A.replace(runs=2, generations=4, checkpoint_every=1, keep_every=2)
    driver.evolve(src, cfg, progress=False)
    assert R.kept_generations(src) == [2, 4]
    driver.evolve(short, cfg.replace(generations=2, keep_every=0), progress=False)
    assert R.kept_generations(short) == []
    with np.load(os.path.join(short, "checkpoint.npz")) as z:
        at2 = z["state_0"]
    kept2 = R.load_kept(src, cfg, 2)
    np.testing.assert_array_equal(kept2, at2)  # the population after generation 2, not after a chunk more or less
    with np.load(os.path.join(src, "checkpoint.npz")) as z:
        last = z["state_0"]
    np.testing.assert_array_equal(R.load_kept(src, cfg, 4), last)
    assert not np.array_equal(kept2, last)
    driver.evolve(dst, FIG2A.replace(init_from=f"{src}/@2", seed=3), progress=False)
    np.testing.assert_array_equal(np.load(os.path.join(dst, "init_populations.npy")), at2[:1])
    saved = R.load_config(dst)
    assert sources.init_sources(saved.hooks.init_from) == [f"{src}@2"] and saved.hooks.init_generations == 2
    # pooling two generations of one lineage
    both, done = sources.initial_populations(FIG2A.replace(init_from=f"{src}@2,{src}"))
    np.testing.assert_array_equal(both[0, :2], at2[0, :2])
    assert done == 4
    # a resume may turn keeping on; keep_every must fit the checkpoints
    driver.evolve(short, R.load_config(short).replace(generations=4, keep_every=4), resume=True, progress=False)
    assert R.kept_generations(short) == [4] and R.load_config(short).hooks.keep_every == 4
    with pytest.raises(ConfigError, match="multiple of checkpoint_every"):
        cfg.replace(checkpoint_every=2, keep_every=3).validate()
    for arg, message in ((f"{src}@3", "kept no populations at generation 3 (kept: 2, 4)"),
                         (f"{short}@2", "kept no populations at generation 2 (kept: 4)"),
                         (f"{src}@x", "after '@' comes a generation number")):
        out = str(tmp_path / "bad")
        rc = main(["evolve", "--trial-set", "fig2a", "--group-sizes", "3,6", "--population", "4", "--trials", "8",
                   "--steps", "1", "--generations", "1", "--out", out, "--no-progress", "--init-from", arg])
        assert rc == 2 and message in capsys.readouterr().err
        assert not os.path.exists(os.path.join(out, "config.json"))
    # an overwritten run keeps no populations of the run it replaced
    driver.evolve(src, cfg.replace(keep_every=0), overwrite=True, progress=False)
    assert R.kept_generations(src) == []


def test_init_islands_starts_each_run_from_its_own_source(tmp_path, capsys):
    """``DIR#R`` names one run of a directory; with ``init_islands`` run r
    starts from the whole population of the r-th source (one lineage per
    run), and pooled ``A#1,B`` gives every run A's run 1 beside B's run r."""
    a, b, dst = (str(tmp_path / x) for x in ("a", "b", "dst"))
    driver.evolve(a, FIG2A.replace(runs=2), progress=False)
    driver.evolve(b, FIG2A.replace(runs=2, seed=5), progress=False)
    pa, pb = R.load_checkpoint(a, FIG2A.replace(runs=2)).pops, R.load_checkpoint(b, FIG2A.replace(runs=2)).pops
    cfg = FIG2A.replace(runs=2, init_from=f"{a}#1,{b}#0", init_islands=True, seed=3)
    driver.evolve(dst, cfg, progress=False)
    init = np.load(os.path.join(dst, "init_populations.npy"))
    np.testing.assert_array_equal(init[0], pa[1])
    np.testing.assert_array_equal(init[1], pb[0])
    assert R.load_config(dst).hooks.init_islands and sources.init_sources(f"{a}/#1@2") == [f"{a}#1@2"]
    lineage = script_main("lineage")  # the pooled-lineage attribution does not apply to islands
    assert lineage([dst, "--out", str(tmp_path / "lin")]) == 2
    assert "not pooled" in capsys.readouterr().err
    pooled, _ = sources.initial_populations(FIG2A.replace(runs=2, init_from=f"{a}#1,{b}"))
    for r in range(2):
        np.testing.assert_array_equal(pooled[r, :2], pa[1, :2])
        np.testing.assert_array_equal(pooled[r, 2:], pb[r, :2])
    out = str(tmp_path / "bad")
    base = ["evolve", "--trial-set", "fig2a", "--group-sizes", "3,6", "--population", "4", "--trials", "8",
            "--steps", "1", "--generations", "1", "--out", out, "--no-progress"]
    for args, message in ((["--runs", "2", "--init-islands", "--init-from", f"{a}#0"], "1 source(s) for 2 runs"),
                          (["--runs", "2", "--init-islands", "--init-from", f"{a},{b}#0"], f"name the run of {a}"),
                          (["--init-from", f"{a}#2"], "it has no run 2"),
                          (["--init-from", f"{a}#x"], "after '#' comes a run number"),
                          (["--init-islands"], "give init_from")):
        rc = main(base + args)
        assert rc == 2 and message in capsys.readouterr().err, args
        assert not os.path.exists(os.path.join(out, "config.json"))


@pytest.mark.slow
def test_init_from_a_genotype_file_continues_one_genotype(tmp_path, capsys):
    """``--init-from FILE``: a genotype exported from a run's history (which
    kept no populations) starts every run as that genotype unchanged and P-1
    mutants of it, each run its own mutants, the same bits for the same
    seed; the generations done come from the file; bad files are one-line
    errors, exit code 2, and nothing is written or replaced."""
    src, dst, again = (str(tmp_path / x) for x in ("src", "dst", "again"))
    driver.evolve(src, FIG2A.replace(runs=2, generations=3), progress=False)
    export = script_main("export_genotype")
    gfile = str(tmp_path / "g.json")
    assert export([src, "--run", "1", "--generation", "1", "--out", gfile]) == 0
    best = np.load(os.path.join(src, "best_genotypes.npy"))
    d = json.load(open(gfile))
    np.testing.assert_array_equal(np.float32(d["genotype"]), best[1, 1])  # exactly, through JSON
    assert (d["run"], d["generation"], d["provenance"]["run_dir"]) == (1, 1, src)
    # refused: a second export over it, a run or generation it lacks
    before = open(gfile).read()
    for args, message in ((["--run", "1", "--generation", "1"], "exists; pass --overwrite"),
                          (["--run", "2", "--generation", "0"], "has no run 2"),
                          (["--run", "0", "--generation", "3"], "has no generation 3")):
        assert export([src, "--out", gfile] + args) == 2 and message in capsys.readouterr().err
    assert open(gfile).read() == before

    cfg = FIG2A.replace(runs=2, population=6, n_parents=4, init_from=gfile, seed=3, mutation_rate=0.5)
    driver.evolve(dst, cfg, progress=False)
    init = np.load(os.path.join(dst, "init_populations.npy"))
    assert init.shape == (2, 6, 165)
    np.testing.assert_array_equal(init[:, 0], np.stack([best[1, 1]] * 2))
    changed = np.any(init[:, 1:] != best[1, 1], -1)
    assert changed.all() and not np.array_equal(init[0, 1:], init[1, 1:])  # mutants, each run its own
    assert np.abs(init[:, 1:] - best[1, 1]).max() < 1  # near it, in [0, 1]
    assert R.load_config(dst).hooks.init_generations == 2
    driver.evolve(again, cfg, progress=False)
    np.testing.assert_array_equal(np.load(os.path.join(again, "init_populations.npy")), init)
    np.testing.assert_array_equal(R.load_stats(again), R.load_stats(dst))
    # a .npy of K genotypes: the K first, then mutants of them in turn; no generations known
    two = str(tmp_path / "two.npy")
    np.save(two, best[:, 2])
    pops, done = sources.initial_populations(cfg.replace(init_from=two))
    np.testing.assert_array_equal(pops[:, :2], np.stack([best[:, 2]] * 2))
    assert done == 0 and np.abs(pops[:, 2::2] - best[0, 2]).max() <= np.abs(pops[:, 2::2] - best[1, 2]).max()
    # bad files
    bad_shape, bad_genes, not_json = (str(tmp_path / x) for x in ("shape.npy", "genes.npy", "nojson.json"))
    np.save(bad_shape, np.zeros((2, 3, 165), np.float32))
    np.save(bad_genes, np.full(165, 2.0, np.float32))
    open(not_json, "w").write("{")
    out = str(tmp_path / "bad")
    for arg, message in ((bad_shape, "expected 165 genes or K x 165"), (bad_genes, "genes must be finite and in [0, 1]"),
                         (not_json, "is corrupt"), (str(tmp_path / "none.npy"), "does not exist"),
                         (f"{gfile},{src}", "pools with no other source")):
        rc = main(["evolve", "--trial-set", "fig2a", "--group-sizes", "3,6", "--population", "4", "--trials", "8",
                   "--steps", "1", "--generations", "1", "--out", out, "--no-progress", "--init-from", arg])
        err = capsys.readouterr().err
        assert rc == 2 and message in err and len(err.strip().splitlines()) == 1, err
        assert not os.path.exists(os.path.join(out, "config.json"))
    # the banner names the start
    rc = main(["evolve", "--trial-set", "fig2a", "--group-sizes", "3,6", "--population", "4", "--elite", "1",
               "--parents", "3", "--trials", "8", "--steps", "1", "--generations", "1", "--runs", "1", "--out", out,
               "--no-progress", "--init-from", gfile])
    assert rc == 0 and f"from the genotype(s) of {gfile} and mutants of them" in capsys.readouterr().out
