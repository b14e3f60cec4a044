"""analysis/grid.py: the Fig. 2a grid, its totals, scripted pushers on it, reproducibility, the world
of every trial."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import policies, rollout
from jaxtransport.analysis import champion, grid, stats
from jaxtransport.config import ConfigError, SimConfig
from jaxtransport.io import evaluation

from tests.helpers import PUSH, _grid


def test_fig2a_conditions_are_the_papers_grid():
    conds = grid.fig2a_conditions()
    assert len(conds) == 16
    assert {c.n_robots for c in conds} == {3, 4, 5, 6}
    six = [c for c in conds if c.n_robots == 6]
    assert sorted({round(c.mass, 4) for c in six}) == [0.9, 0.98]
    assert sorted({c.length for c in six}) == [0.3, 0.4]
    with pytest.raises(ConfigError):
        grid.fig2a_conditions((0, 3))
    assert len(grid.fig2a_conditions((64,))) == 4  # groups up to 64 (config.MAX_ROBOTS)
    with pytest.raises(ConfigError, match=r"1\.\.64, got \[65\]"):
        grid.fig2a_conditions((65,))

def test_condition_results_round_trip_their_failure_counts():
    """Every failure count survives as_dict / from_dict; ``cornered`` (another
    shape's) is left out of the cuboid's rows and reads back as None, as do
    counts absent from older files."""
    c = grid.fig2a_conditions((3,))[0]
    r = grid.ConditionResult(c, 10, 4, 2, 5, 30.0, 0.6, 0.5, stalemates=3, circling=1, cornered=2)
    d = r.as_dict()
    assert (d["stalemates"], d["circling"], d["cornered"]) == (3, 1, 2)
    back = grid.ConditionResult.from_dict(d)
    assert back.as_dict() == d and (back.stalemates, back.circling, back.cornered) == (3, 1, 2)
    cuboid = dataclasses.replace(r, cornered=None).as_dict()
    assert "cornered" not in cuboid and grid.ConditionResult.from_dict(cuboid).cornered is None


def test_grid_total_sums_trials_and_counts_conditions_at_the_target():
    conds = grid.fig2a_conditions((3,))[:3]
    # 8/10 is at the target (>= 0.8 counts), 79/100 is not, 0/5 not
    rs = [grid.ConditionResult(c, t, s, 0, t // 2, None, 0.0, None) for c, (s, t) in zip(conds, [(8, 10), (79, 100), (0, 5)])]
    tot = grid.total(rs)
    assert (tot.successes, tot.trials, tot.conditions, tot.at_target) == (87, 115, 3, 1)
    assert tot.rate == pytest.approx(87 / 115)
    assert tot.ci == stats.wilson_interval(87, 115)
    assert grid.total(rs, threshold=0.75).at_target == 2
    empty = grid.total([])
    assert (empty.successes, empty.trials, empty.at_target, empty.rate) == (0, 0, 0, 0.0)

@pytest.mark.slow
def test_grid_counts_successes_of_scripted_pushers():
    """3 pushers, 2 on one side and 1 on the other: from the long sides the
    pair usually wins against a 10 g object from the long sides, but never
    against the paper's 450 g (one robot's net force cannot move it). From the
    short sides the rows (12 cm apart) mostly miss the 6 cm face. The 2-vs-1
    contest over a 10 g object is chaotic (a trial can jam the object between
    the robots, and float rounding decides which trials do: 1 or 2 of the
    first 2 long-side trials succeed depending on the batch split), hence 3
    long-side trials and at least 2 successes."""
    light = _grid(groups=(3,), trials=6, mass_per_robot=(0.01 / 3,), lengths=(0.30,))
    (r,) = light
    assert (r.trials_long, r.trials) == (3, 6)
    assert r.successes_long >= 2
    assert r.mean_time_s is not None and r.mean_time_s < 150 * 0.13
    assert r.detachments is not None and r.detachments >= 0
    heavy = _grid(groups=(3,), trials=4, mass_per_robot=(0.150,), lengths=(0.30,))
    assert heavy[0].successes == 0 and heavy[0].mean_time_s is None
    assert heavy[0].mean_displacement < 0.05

@pytest.mark.slow
def test_grid_is_reproducible_and_chunks_are_the_same_trials(monkeypatch):
    a = _grid(groups=(3,), trials=5, steps=60, mass_per_robot=(0.01,))
    b = _grid(groups=(3,), trials=5, steps=60, mass_per_robot=(0.01,))
    assert [r.as_dict() for r in a] == [r.as_dict() for r in b]
    # conditions of one group size do not depend on the other sizes evaluated
    both = _grid(groups=(3, 4), trials=5, steps=60, mass_per_robot=(0.01,))
    assert [r.as_dict() for r in both[:2]] == [r.as_dict() for r in a]
    # chunks of 2 (the last one padded by wrapping) are exactly the trials the
    # same compiled program gives pair by pair (other batch sizes are other
    # programs: contact dynamics amplify their float rounding differences)
    from jaxtransport.rollout import run_batch

    cs = grid.fig2a_conditions((3,), mass_per_robot=(0.01,))
    cfg, keys, bodies, params, _ = grid.grid_batch(cs, 5, 0, SimConfig())
    monkeypatch.setattr(rollout, "MAX_CHUNK", 2)
    seen = []
    got = grid.run_chunked(keys, bodies, PUSH, params, cfg, 60, "events", policy=policies.CONSTANT,
                                 on_chunk=lambda start, f, tr: seen.append((start, f.steps.shape[0], tr.done.shape)))
    assert seen == [(0, 2, (2, 60)), (2, 2, (2, 60)), (4, 2, (2, 60)), (6, 2, (2, 60)), (8, 2, (2, 60))]
    for start in range(0, 10, 2):
        idx = np.arange(start, start + 2)
        take = lambda t: jax.tree_util.tree_map(lambda x: x[idx], t)  # noqa: E731
        want, _ = run_batch(keys[idx], take(bodies), PUSH, take(params), cfg, policies.CONSTANT, 60,
                            record="events", params_batched=True)
        np.testing.assert_array_equal(got.bodies.robot_pos[idx], np.asarray(want.bodies.robot_pos))

@pytest.mark.slow
def test_blind_pushers_end_in_stalemates():
    """Scripted pushers started half on each side drive into opposite faces
    and push against each other: the grid counts those failed trials as
    stalemates (never more than the failures); an evaluation written before
    the field existed loads with None."""
    res = grid.evaluate_grid(PUSH, groups=(4,), trials=4, steps=300, policy=policies.CONSTANT)
    assert all(r.stalemates <= r.trials - r.successes for r in res)
    assert sum(r.stalemates for r in res) >= 8
    old = res[0].as_dict()
    del old["stalemates"]
    assert grid.ConditionResult.from_dict(old).stalemates is None
    assert grid.evaluate_grid(PUSH, groups=(4,), trials=2, steps=20, policy=policies.CONSTANT,
                              record_events=False)[0].stalemates is None

@pytest.mark.slow
def test_a_curving_pusher_pushes_the_object_round(tmp_path):
    """A scripted robot with one wheel at 90 % drives a circle; when it
    catches a light (20 g) object it pushes it round that circle, more than
    1 m in all but ending nearer its start: the grid counts such failed
    trials as circling (never more than the failures); not recorded: None."""
    res = grid.evaluate_grid(jnp.array([1.0, 0.9]), groups=(1,), trials=4, steps=1384, policy=policies.CONSTANT,
                             mass_per_robot=(0.02,), lengths=(0.3,))
    r = res[0]
    assert r.successes == 0 and 1 <= r.circling <= r.trials - r.successes
    assert r.as_dict()["circling"] == r.circling
    straight = grid.evaluate_grid(PUSH, groups=(1,), trials=4, steps=1384, policy=policies.CONSTANT,
                                  mass_per_robot=(0.02,), lengths=(0.3,))[0]
    assert straight.successes >= 1 and straight.circling <= straight.trials - straight.successes
    # with events recorded the evaluation also draws how the trials ended
    names = evaluation.write_evaluation(str(tmp_path), res + [straight], {"seed": 0})
    assert "outcomes.png" in names and (tmp_path / "outcomes.png").stat().st_size > 1000
    _, back = evaluation.load_evaluation(str(tmp_path))
    assert [b.circling for b in back] == [r.circling, straight.circling]
    old = r.as_dict()
    del old["circling"]
    assert grid.ConditionResult.from_dict(old).circling is None
    assert grid.evaluate_grid(PUSH, groups=(1,), trials=2, steps=20, policy=policies.CONSTANT,
                              record_events=False)[0].circling is None

@pytest.mark.slow
def test_world_overrides_change_the_world_of_every_trial():
    """``world``: one scripted robot pushing the centre of a 30 cm / 150 g
    object moves it (calibration check L); with half the traction force
    (below mu_o m g) it cannot; the conditions and the start poses stay."""
    kw = dict(groups=(1,), trials=2, steps=300, policy=policies.CONSTANT, mass_per_robot=(0.15,), lengths=(0.3,))
    base = grid.evaluate_grid(PUSH, **kw)[0]
    weak = grid.evaluate_grid(PUSH, world={"push_force": 0.43}, **kw)[0]
    assert base.mean_displacement > 0.1 and weak.mean_displacement < 0.01
    assert weak.condition == base.condition
    cs = grid.fig2a_conditions((1,), mass_per_robot=(0.15,))
    _, _, b0, p0, _ = grid.grid_batch(cs, 2, 0, SimConfig())
    _, _, b1, p1, _ = grid.grid_batch(cs, 2, 0, SimConfig(), {"mu_contact": 0.3})
    np.testing.assert_array_equal(np.asarray(b0.robot_pos), np.asarray(b1.robot_pos))
    np.testing.assert_allclose(np.asarray(p1.mu_contact), 0.3)
    np.testing.assert_array_equal(np.asarray(p1.obj_mass), np.asarray(p0.obj_mass))
    with pytest.raises(ConfigError, match="success_distance is set per trial by the protocol"):
        grid.check_world({"success_distance": 2.0})
    # champion selection's trials too (a run evolved in a changed world)
    cc = champion.ChampionConfig(groups=(3,), trials=2, steps=20)
    _, _, cb0, cp0 = champion._champion_trials(3, cc, SimConfig())
    _, _, cb1, cp1 = champion._champion_trials(3, cc, SimConfig(), {"mu_contact": 0.3})
    np.testing.assert_array_equal(np.asarray(cb0.robot_pos), np.asarray(cb1.robot_pos))
    np.testing.assert_allclose(np.asarray(cp1.mu_contact), 0.3)
    np.testing.assert_allclose(np.asarray(cp0.mu_contact), 0.7)
    with pytest.raises(ConfigError, match="obj_mass is set by the champion trials"):
        champion._champion_trials(3, cc, SimConfig(), {"obj_mass": 2.0})
    # a rendered trial takes the same overrides
    from jaxtransport.analysis.recording import RenderConfig, record_trial

    p, _, _ = record_trial(np.full(165, 0.5), RenderConfig(n_robots=2, steps=2), world={"mu_contact": 0.3})
    np.testing.assert_allclose(np.asarray(p.mu_contact), 0.3)

def test_group_sizes_are_balanced_over_the_devices():
    """Largest first to the least loaded device (cost ~N^2 + 8N per trial)."""
    assert grid.place_groups([3, 4, 5, 6], 2) == {6: 0, 5: 1, 4: 1, 3: 0}
    assert set(grid.place_groups([3, 4, 5, 6], 1).values()) == {0}
    many = grid.place_groups(list(range(3, 17)), 2)
    loads = [sum(n * n + 8 * n for n, d in many.items() if d == k) for k in (0, 1)]
    assert abs(loads[0] - loads[1]) <= 16 * 16 + 8 * 16  # within one group's cost
