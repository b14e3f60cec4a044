"""The Fig. 2a grid, champion selection, genotype loading, behaviour tests."""

import dataclasses
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import ctrnn, policies, rollout
from jaxtransport.io import champion as io_champion
from jaxtransport.io import evaluation, sources
from jaxtransport.analysis import behaviour, champion, grid, stats
from jaxtransport.config import ConfigError, SimConfig
from jaxtransport.evolution.engine import EvoConfig
from jaxtransport.io.rundir import RunState, prepare_run_dir, write_outputs
from jaxtransport.files import genotype_digest
from tests._scripts import script

PUSH = jnp.ones(2)  # scripted pushers: both wheels at full speed


def test_fig2a_conditions_are_the_papers_grid():
    conds = grid.fig2a_conditions()
    assert len(conds) == 16
    assert {c.n_robots for c in conds} == {3, 4, 5, 6}
    six = [c for c in conds if c.n_robots == 6]
    assert sorted({round(c.mass, 4) for c in six}) == [0.9, 0.98]
    assert sorted({c.length for c in six}) == [0.3, 0.4]
    with pytest.raises(ConfigError):
        grid.fig2a_conditions((0, 3))
    with pytest.raises(ConfigError):
        grid.fig2a_conditions((17,))


def test_wilson_interval_known_values():
    lo, hi = stats.wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = stats.wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = stats.wilson_interval(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.7225, abs=1e-4)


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


def _grid(**kw):
    kw.setdefault("steps", 150)
    return grid.evaluate_grid(PUSH, policy=policies.CONSTANT, **kw)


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


@pytest.mark.slow
def test_results_load_back(tmp_path):
    res = _grid(groups=(3, 4), trials=2, steps=20, record_events=False)
    names = evaluation.write_evaluation(str(tmp_path), res, {"seed": 0})
    assert set(names) == {"evaluation.json", "evaluation.csv", "fig2a.png", "scalability.png"}
    meta, back = evaluation.load_evaluation(str(tmp_path))
    assert meta["seed"] == 0
    assert [r.as_dict() for r in back] == [r.as_dict() for r in res]
    csv = (tmp_path / "evaluation.csv").read_text().splitlines()
    assert len(csv) == 1 + 8 and csv[0].startswith("n_robots,length,mass")
    (tmp_path / "evaluation.json").write_text("{not json")
    with pytest.raises(ConfigError, match="corrupt"):
        evaluation.load_evaluation(str(tmp_path))


def test_genotype_checks(tmp_path):
    g = np.full(ctrnn.N_GENES, 0.5, np.float32)
    np.testing.assert_array_equal(ctrnn.check_genotype(g[None]), g)
    with pytest.raises(ConfigError, match="165 genes"):
        ctrnn.check_genotype(np.zeros(10))
    with pytest.raises(ConfigError, match=r"\[0, 1\]"):
        ctrnn.check_genotype(np.full(ctrnn.N_GENES, 2.0))
    np.save(tmp_path / "g.npy", g)
    got, _ = sources.load_genotype(str(tmp_path / "g.npy"))
    np.testing.assert_array_equal(got, g)
    (tmp_path / "bad.npy").write_bytes(b"garbage")
    with pytest.raises(ConfigError, match="corrupt"):
        sources.load_genotype(str(tmp_path / "bad.npy"))
    with pytest.raises(ConfigError, match="does not exist"):
        sources.load_genotype(str(tmp_path / "missing.npy"))
    (tmp_path / "x.txt").write_text("1")
    with pytest.raises(ConfigError, match="expected"):
        sources.load_genotype(str(tmp_path / "x.txt"))


def _fake_run(path, runs=2, gens=3):
    """A run directory whose best genotype per generation is known."""
    cfg = EvoConfig(runs=runs, generations=gens, population=4, trials=2, steps=10)
    prepare_run_dir(path, cfg)
    rng = np.random.default_rng(0)
    best = rng.uniform(size=(runs, gens, ctrnn.N_GENES)).astype(np.float32)
    stats = np.zeros((runs, gens, 3), np.float32)
    stats[:, :, 0] = np.arange(gens)[None] + np.arange(runs)[:, None] * 10  # run 1's last gen is fittest
    st = RunState(np.zeros((runs, 4, ctrnn.N_GENES), np.float32), gens, stats, best)
    write_outputs(path, cfg, st, plot=False)
    return best


@pytest.mark.slow
def test_champion_selection_writes_and_refuses_to_overwrite(tmp_path):
    run = str(tmp_path / "run")
    best = _fake_run(run)
    got, desc = sources.load_genotype(run)  # no champion yet: run 1, last generation
    np.testing.assert_array_equal(got, best[1, 2])
    assert "no champion" in desc
    cc = champion.ChampionConfig(first=1000, last=3000, groups=(3,), trials=2, steps=20)
    notes = []
    champ = io_champion.select_champion(run, cc, log=notes.append)
    assert notes and "none in 1000-3000" in notes[0]  # short run: every generation is a candidate
    assert champ["candidates"] == 6 and champ["trials"] == 2
    np.testing.assert_allclose(champ["genotype"], best[champ["run"], champ["generation"]], atol=1e-7)
    rows = (tmp_path / "run" / "champion_ranking.csv").read_text().splitlines()
    assert len(rows) == 7
    first = rows[1].split(",")
    assert (int(first[0]), int(first[1])) == (champ["run"], champ["generation"])
    got, desc = sources.load_genotype(run)
    np.testing.assert_allclose(got, champ["genotype"])
    assert "champion" in desc
    with pytest.raises(ConfigError, match="already has a champion"):
        io_champion.select_champion(run, cc)
    assert io_champion.select_champion(run, cc, overwrite=True)["genotype"] == champ["genotype"]
    # a champion of the first 2 generations only, written elsewhere; the run's own is kept
    part = str(tmp_path / "first2")
    early = io_champion.select_champion(run, dataclasses.replace(cc, first=0, last=2), out_dir=part)
    assert early["candidates"] == 4 and early["generation"] < 2
    assert sources.load_genotype(part)[1].startswith("champion of")
    assert sources.load_genotype(run)[0].tolist() == champ["genotype"]
    with pytest.raises(ConfigError):
        champion.ChampionConfig(first=5, last=5).validate()


@pytest.mark.slow
def test_champion_pooled_over_run_directories(tmp_path, capsys):
    """Several run directories (other seeds) in one selection: every run of
    each is a candidate, and the champion names the directory it came from."""
    a, b = str(tmp_path / "s0"), str(tmp_path / "s1")
    best_a = _fake_run(a, runs=2, gens=3)
    best_b = _fake_run(b, runs=1, gens=2)
    best_b[0, 1] = best_a[0, 0]  # a duplicate genotype: the tie goes to the first directory
    np.save(os.path.join(b, "best_genotypes.npy"), best_b)
    cc = champion.ChampionConfig(first=0, last=3, groups=(3,), trials=2, steps=20)
    out = str(tmp_path / "pooled")
    champ = io_champion.select_champion([a, b], cc, out_dir=out)
    assert champ["candidates"] == 2 * 3 + 1 * 2
    assert [p["runs"] for p in champ["pooled"]] == [2, 1]
    src = {os.path.normpath(a): best_a, os.path.normpath(b): best_b}[champ["run_dir"]]
    np.testing.assert_allclose(champ["genotype"], src[champ["run"], champ["generation"]], atol=1e-7)
    assert champ["provenance"]["run_dir"] == champ["run_dir"]
    rows = [r.split(",") for r in (tmp_path / "pooled" / "champion_ranking.csv").read_text().splitlines()]
    assert rows[0][:3] == ["run_dir", "run", "generation"] and len(rows) == 9
    assert {r[0] for r in rows[1:]} == {os.path.normpath(a), os.path.normpath(b)}
    # scores of a genotype do not depend on which directory holds it
    by_key = {(r[0], r[1], r[2]): r[3:5] for r in rows[1:]}
    assert by_key[(os.path.normpath(a), "0", "0")] == by_key[(os.path.normpath(b), "0", "1")]
    assert sources.load_genotype(out)[0].tolist() == champ["genotype"]
    # a champion directory that is not itself a run directory ships too
    shipped = script("ship_controller")["ship_champion"](out, path=str(tmp_path / "shipped.json"))
    assert shipped["provenance"]["run_dir"] == champ["run_dir"] and shipped["genotype"] == champ["genotype"]
    with pytest.raises(ConfigError, match="needs an output directory"):
        io_champion.select_champion([a, b], cc)
    with pytest.raises(ConfigError, match="given twice"):
        io_champion.select_champion([a, a + "/"], cc, out_dir=str(tmp_path / "x"))
    with pytest.raises(ConfigError, match="already has a champion"):
        io_champion.select_champion([a, b], cc, out_dir=out)
    cfg = json.loads((tmp_path / "s1" / "config.json").read_text())
    cfg["config"]["disable_sensors"] = ["optic_flow"]
    (tmp_path / "s1" / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ConfigError, match="one sensor set"):
        io_champion.select_champion([a, b], cc, out_dir=str(tmp_path / "y"))
    from jaxtransport.cli import main
    assert main(["champion", a, b, "--no-progress"]) == 2
    assert "needs --out" in capsys.readouterr().err


def test_champion_pooled_with_a_range_per_directory(tmp_path, capsys):
    """DIR:FIRST-LAST gives a directory its own generation range (runs of
    different lengths); the others keep --generations."""
    a, b = str(tmp_path / "s0"), str(tmp_path / "s1")
    _fake_run(a, runs=2, gens=3)
    _fake_run(b, runs=1, gens=4)
    cc = champion.ChampionConfig(first=1, last=3, groups=(3,), trials=2, steps=20)
    done = []
    champ = io_champion.select_champion([a, b], cc, out_dir=str(tmp_path / "p"), ranges=[None, (2, 4)],
                                    progress=done.append)
    assert champ["candidates"] == 2 * 2 + 1 * 2
    assert sum(done) == champion.selection_trials(6, cc) == 6 * 2  # the bar ends at its total
    # by hand: 5 candidates x 2 groups x 2 trials; finalists capped at 5 (x 2 groups x 40); 3 x 8 conditions x 10
    later = dataclasses.replace(cc, groups=(3, 4), finalists=20, finalist_trials=40, grid_finalists=3,
                                grid_finalist_trials=10)
    assert champion.selection_trials(5, later) == 5 * 2 * 2 + 5 * 2 * 40 + 3 * 8 * 10
    # the candidates, whatever the group sizes (the bar's total multiplies them in)
    assert io_champion.candidate_count([a, b], cc, [None, (2, 4)]) == champ["candidates"] == 6
    assert io_champion.candidate_count([a, b], dataclasses.replace(cc, groups=(3, 4)), [None, None]) == 4 + 2
    assert [p["generations"] for p in champ["pooled"]] == [[1, 3], [2, 4]]
    rows = [r.split(",") for r in (tmp_path / "p" / "champion_ranking.csv").read_text().splitlines()[1:]]
    gens = {(os.path.basename(r[0]), int(r[2])) for r in rows}
    assert gens == {("s0", 1), ("s0", 2), ("s1", 2), ("s1", 3)}
    with pytest.raises(ConfigError, match="1 generation ranges for 2"):
        io_champion.select_champion([a, b], cc, out_dir=str(tmp_path / "q"), ranges=[None])
    from jaxtransport.cli import main
    assert main(["champion", a, b + ":2-4", "--generations", "1-3", "--groups", "3", "--trials", "2",
                 "--steps", "20", "--no-progress", "--json", "--out", str(tmp_path / "c")]) == 0
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert line["candidates"] == 6 and line["pooled"][1]["generations"] == [2, 4]
    for bad, message in ((b + ":4-2", "empty generation range"), (b + ":x", "FIRST-LAST"),
                         (str(tmp_path / "none") + ":1-2", "is not a directory")):
        assert main(["champion", a, bad, "--out", str(tmp_path / "d"), "--no-progress"]) == 2
        assert message in capsys.readouterr().err


def test_champion_finalists_decide_the_winner(tmp_path, monkeypatch):
    """With finalists, the second round's scores (new trials) order the top K."""
    run = str(tmp_path / "run")
    _fake_run(run)
    calls = []

    def fake_rank(genotypes, cc, sim=None, progress=None, mask=None, world=None):
        calls.append((len(genotypes), cc.trials, cc.seed))
        if len(calls) == 1:  # first round over the 6 candidates: 5 > 4 > 3 ...
            return np.array([5.0, 4.0, 3.0, 0.0, 0.0, 0.0]), np.zeros(6)
        return np.array([1.0, 7.0, 2.0]), np.ones(3)  # second round over the top 3: the 2nd wins

    monkeypatch.setattr(champion, "rank_candidates", fake_rank)
    cc = champion.ChampionConfig(groups=(3,), trials=2, steps=20, finalists=3, finalist_trials=10)
    champ = io_champion.select_champion(run, cc)
    assert calls == [(6, 2, 1), (3, 10, 2)]
    assert (champ["run"], champ["generation"]) == (0, 1) and champ["successes"] == 7 and champ["trials"] == 10
    assert champ["first_round"]["successes"] == 4
    rows = [r.split(",") for r in (tmp_path / "run" / "champion_ranking.csv").read_text().splitlines()]
    assert rows[0][-1] == "final_mean_displacement" and [r[1] for r in rows[1:4]] == ["1", "2", "0"]
    assert rows[4][-1] == ""  # not a finalist


def test_grid_round_counts_conditions_at_the_threshold(monkeypatch):
    """The third round's count: a condition is met at >= threshold x trials
    successes (8 of 10 at 0.8 is met, 7 is not), summed per genotype."""
    conds = grid.fig2a_conditions((3,))
    table = {0: [8, 7, 10, 0], 1: [9, 9, 9, 2]}  # genotype -> successes per condition (10 trials)
    seen = []

    def fake_grid(g, groups, trials, seed, steps, record_events=True, sim=None, mask=None, world=None, progress=None):
        seen.append((groups, trials, seed, steps, record_events))
        k = int(np.asarray(g)[0])
        return [grid.ConditionResult(c, trials, s, 0, 5, None, 0.1 * s, None) for c, s in zip(conds, table[k])]

    monkeypatch.setattr(champion, "evaluate_grid", fake_grid)
    cc = champion.ChampionConfig(groups=(3,), steps=30, seed=4, grid_finalists=2, grid_finalist_trials=10)
    genos = np.zeros((2, ctrnn.N_GENES), np.float32)
    genos[1, 0] = 1
    met, succ, disp, per = champion.grid_round(genos, cc)
    assert met.tolist() == [2, 3] and succ.tolist() == [25, 29] and per.tolist() == [table[0], table[1]]
    np.testing.assert_allclose(disp, [0.625, 0.725])  # mean over conditions of 0.1 x successes
    assert seen[0] == ((3,), 10, 6, 30, False)  # seed + 2, the champion's steps, no events
    met, _, _, _ = champion.grid_round(genos, dataclasses.replace(cc, grid_threshold=0.9))
    assert met.tolist() == [1, 3]
    monkeypatch.undo()
    # the real round (4 conditions of 3 robots): no genotype moves the object 1 m in 10 steps
    done = []
    real = champion.grid_round(genos[:1], dataclasses.replace(cc, steps=10, grid_finalist_trials=2),
                               progress=done.append)
    assert real[0].tolist() == [0] and real[1].tolist() == [0] and real[3].shape == (1, 4)
    assert sum(done) == 4 * 2  # every trial of the round reported


def test_champion_grid_round_decides_by_conditions_met(tmp_path, monkeypatch, capsys):
    """With grid finalists, the third round orders the top K by conditions met
    (not by successes); champion.json keeps the second round's score and the
    third round's per-condition successes; the CLI names the round."""
    run = str(tmp_path / "run")
    _fake_run(run)

    def fake_rank(genotypes, cc, sim=None, progress=None, mask=None, world=None):
        if cc.seed == 1:  # first round over the 6 candidates
            return np.array([5.0, 4.0, 3.0, 2.0, 0.0, 0.0]), np.zeros(6)
        return np.array([9.0, 8.0, 1.0]), np.ones(3)  # second round: candidates 0 > 1 > 2

    def fake_grid(genotypes, cc, sim=None, mask=None, world=None, progress=None):
        assert len(genotypes) == 2  # the second round's best two
        per = np.array([[40, 40, 40, 10], [33, 32, 32, 32]])  # 0: 130 successes, 3 met; 1: 129, 4 met
        return (per >= 32).sum(1), per.sum(1), np.array([0.9, 0.8]), per

    monkeypatch.setattr(champion, "rank_candidates", fake_rank)
    monkeypatch.setattr(champion, "grid_round", fake_grid)
    cc = champion.ChampionConfig(groups=(3,), trials=2, steps=20, finalists=3, finalist_trials=10,
                                 grid_finalists=2, grid_finalist_trials=40)
    champ = io_champion.select_champion(run, cc)
    assert (champ["run"], champ["generation"]) == (0, 1)  # candidate 1: 4 conditions met beats 130 successes
    assert champ["successes"] == 129 and champ["trials"] == 4 * 40 and champ["mean_displacement"] == 0.8
    assert champ["second_round"]["successes"] == 8 and champ["first_round"]["successes"] == 4
    gr = champ["grid_round"]
    assert gr["conditions_met"] == 4 and gr["conditions"] == 4 and gr["seed"] == 3
    assert gr["per_condition"]["3 robots / 40 cm / 490 g"] == 32
    rows = [r.split(",") for r in (tmp_path / "run" / "champion_ranking.csv").read_text().splitlines()]
    assert rows[0][-3:] == ["grid_conditions_met", "grid_successes", "grid_trials"]
    assert [r[1] for r in rows[1:4]] == ["1", "0", "2"] and rows[1][-3:] == ["4", "129", "160"]
    assert rows[3][-1] == "" and rows[3][-5] != ""  # a second-round finalist outside the third round
    from jaxtransport.cli import main
    for bad, message in ((["--grid-finalists", "-1"], "grid_finalists must be >= 0"),
                         (["--grid-threshold", "1.5"], "grid_threshold must be in (0, 1]"),
                         (["--grid-finalist-trials", "0"], "grid_finalist_trials")):
        assert main(["champion", run, "--overwrite", "--no-progress", *bad]) == 2
        assert message in capsys.readouterr().err
    assert json.loads((tmp_path / "run" / "champion.json").read_text())["grid_round"]["conditions_met"] == 4
    assert json.loads((tmp_path / "run" / "champion.json").read_text())["grid_round"]["ranked_by"] == "conditions"
    # ranked by successes, the same rounds give candidate 0 (130 successes, 3 met) the place
    champ = io_champion.select_champion(run, dataclasses.replace(cc, grid_rank="successes"), overwrite=True)
    assert (champ["run"], champ["generation"]) == (0, 0) and champ["successes"] == 130
    assert champ["grid_round"]["conditions_met"] == 3 and champ["grid_round"]["ranked_by"] == "successes"
    assert json.loads((tmp_path / "run" / "champion.json").read_text())["config"]["grid_rank"] == "successes"
    with pytest.raises(ConfigError, match="grid_rank must be one of conditions, successes"):
        dataclasses.replace(cc, grid_rank="luck").validate()
    with pytest.raises(SystemExit) as exc:
        main(["champion", run, "--overwrite", "--no-progress", "--grid-rank", "luck"])
    assert exc.value.code == 2 and "invalid choice: 'luck'" in capsys.readouterr().err


def test_champion_distinct_evaluates_each_genotype_once(tmp_path, monkeypatch):
    """With distinct, a genotype kept by elitism over several generations is
    evaluated once, takes one finalist's place, and its copies follow it in
    the ranking with same_as naming the first occurrence."""
    run = str(tmp_path / "run")
    cfg = EvoConfig(runs=1, generations=5, population=4, trials=2, steps=10)
    prepare_run_dir(run, cfg)
    best = np.random.default_rng(1).uniform(size=(1, 5, ctrnn.N_GENES)).astype(np.float32)
    best[0, 1] = best[0, 0]  # generations 0-1 one genotype, 2-4 another, 3 is new
    best[0, 4] = best[0, 2]
    best[0, :, 0] = best[0, :, 0].round(3)
    st = RunState(np.zeros((1, 4, ctrnn.N_GENES), np.float32), 5, np.zeros((1, 5, 3), np.float32), best)
    write_outputs(run, cfg, st, plot=False)
    score = {float(best[0, g, 0]): s for g, s in ((0, 9.0), (2, 8.0), (3, 1.0))}
    calls = []

    def fake_rank(genotypes, cc, sim=None, progress=None, mask=None, world=None):
        calls.append(len(genotypes))
        s = np.array([score[float(g[0])] for g in genotypes])
        return (s if cc.seed == 1 else -s), np.zeros(len(genotypes))  # the second round reverses the order

    monkeypatch.setattr(champion, "rank_candidates", fake_rank)
    cc = champion.ChampionConfig(groups=(3,), trials=2, steps=20, finalists=2, finalist_trials=4, distinct=True)
    assert io_champion.candidate_count([run], cc, [None]) == 3  # distinct genotypes
    champ = io_champion.select_champion(run, cc)
    assert calls == [3, 2]  # 3 distinct genotypes; 2 finalists, both distinct (not generations 0 and 1)
    assert champ["generation"] == 2 and champ["successes"] == -8.0
    rows = [r.split(",") for r in (tmp_path / "run" / "champion_ranking.csv").read_text().splitlines()]
    assert rows[0][-1] == "same_as"
    assert [(r[1], r[2], r[-1]) for r in rows[1:]] == [("2", "8", ""), ("4", "8", "0/2"), ("0", "9", ""),
                                                     ("1", "9", "0/0"), ("3", "1", "")]
    assert rows[2][-5] == ""  # a copy takes no part in the second round
    monkeypatch.setattr(champion, "rank_candidates", lambda g, cc, *a, **k: (np.zeros(len(g)), np.zeros(len(g))))
    plain = io_champion.select_champion(run, dataclasses.replace(cc, distinct=False), overwrite=True)
    assert plain["candidates"] == 5 and io_champion.candidate_count([run], dataclasses.replace(cc, distinct=False),
                                                                 [None]) == 5


def test_single_robot_tests_with_a_scripted_pusher():
    t = behaviour.single_robot_tests(PUSH, trials=4, policy=policies.CONSTANT)
    assert set(t) == {"L", "H", "R", "static", "non-static"}
    # one robot transports L: a blind pusher with motor noise turns the bar in
    # some trials and circles with it, but carries it far in most
    assert np.median(t["L"]["displacement"]) > 1.0
    assert max(t["H"]["displacement"]) < 0.01  # ... but not H
    assert max(t["static"]["displacement"]) < 0.01
    # a pusher that never lets go never repositions
    assert all(sum(t[k]["repositioning"]) == 0 for k in t)
    # the hand moves the non-static object against the robot (which faces +y)
    assert min(t["non-static"]["displacement"]) > 0.1
    rows = behaviour.summarize(t)
    assert [r["test"] for r in rows] == ["L", "H", "R", "static", "non-static"]
    assert rows[0]["trials"] == 4 and rows[0]["trials_none_on_first_long_side"] == 4
    # ... and pushes head-on all the time it touches the object (it faces the face)
    assert all(r["head_on_share"] == 1.0 and r["contact_s_mean"] > 50 for r in rows)
    # in a world with half the traction force (below mu_o m g of L) it cannot
    weak = behaviour.single_robot_tests(PUSH, trials=4, policy=policies.CONSTANT, world={"push_force": 0.43})
    assert max(weak["L"]["displacement"]) < 0.01
    with pytest.raises(ConfigError, match="obj_length is set per trial"):
        behaviour.single_robot_tests(PUSH, trials=1, policy=policies.CONSTANT, world={"obj_length": 0.3})


def test_counter_push_moves_the_object_towards_the_robot():
    from jaxtransport import scenarios
    from jaxtransport.config import SimConfig, default_params
    from jaxtransport.rollout import run_batch

    cfg = SimConfig(n_robots=1, counter_push=True)
    p = default_params(obj_mass=0.6, motor_noise=0.0, counter_force=4.2)
    b = jax.tree_util.tree_map(lambda x: x[None], scenarios.single_start(p, cfg))
    keys = jax.random.split(jax.random.key(0), 1)
    final, tr = run_batch(keys, b, PUSH, p, cfg, policies.CONSTANT, 200, record="events")
    y = np.asarray(tr.obj_pos[0, :, 1])
    assert y[-1] < -0.1  # pushed along -y, against the robot's +y heading
    assert np.asarray(final.bodies.robot_pos)[0, 0, 1] < -0.2 - 0.03  # the robot was pushed back
    assert tr.inputs is None and tr.touch_object.shape == (1, 200, 1)


def test_the_hand_pushes_only_while_the_robot_pushes():
    """The non-static test's hand (SimConfig.counter_rule): a robot that
    touches the object standing still, or drives along its face, is not
    pushing it, so the object stays put under the "pushing" rule (the
    default); under "touching" (before 0.8.13) the hand moves it all the same.
    A robot driving into the face is pushed back under both rules."""
    from jaxtransport import scenarios
    from jaxtransport.config import SimConfig, default_params
    from jaxtransport.rollout import run_batch

    p = default_params(obj_mass=0.6, motor_noise=0.0, counter_force=4.2)
    y = -float(p.obj_width / 2 + p.robot_radius + 0.001)  # touching the y < 0 long face

    def moved(rule, heading, wheels, x=0.0):
        cfg = SimConfig(n_robots=1, counter_push=True, counter_rule=rule)
        b = scenarios.explicit_start([[x, y]], [heading], p, cfg)
        b = jax.tree_util.tree_map(lambda a: a[None], b)
        final, _ = run_batch(jax.random.split(jax.random.key(0), 1), b, jnp.asarray(wheels, jnp.float32), p, cfg,
                             policies.CONSTANT, 20)
        return float(np.linalg.norm(np.asarray(final.bodies.obj_pos)[0]))

    standing, along, into = (np.pi / 2, (0.0, 0.0)), (0.0, (1.0, 1.0)), (np.pi / 2, (1.0, 1.0))
    assert moved("pushing", *standing) < 1e-4 and moved("touching", *standing) > 0.01
    assert moved("pushing", *along, x=-0.1) < 1e-3 and moved("touching", *along, x=-0.1) > 0.01
    assert moved("pushing", *into) > 0.01 and moved("touching", *into) > 0.01
    with pytest.raises(ConfigError, match="counter_rule must be one of pushing, touching"):
        SimConfig(counter_rule="always").validate()
    with pytest.raises(ConfigError, match="counter_rule"):
        behaviour.single_robot_tests(PUSH, trials=1, policy=policies.CONSTANT, hand="hand")


def _check_shipped(name: str, root: str):
    """A shipped controller: loaded under its name, its genes those of the
    run directory, run and generation it names (committed under results/),
    its stated digest its genes', run in the world it was evolved in."""
    from jaxtransport.io.controllers import packaged_champion
    from jaxtransport.io.sources import load_controller, load_run_history

    d = packaged_champion(name)
    assert d["name"] == name and d["purpose"]
    g, desc, sensors, world = load_controller(f"packaged:{name}")
    assert np.array_equal(g, np.asarray(d["genotype"], np.float32)) and sensors == ()
    best, _ = load_run_history(os.path.join(root, d["provenance"]["run_dir"]))
    assert np.array_equal(best[d["run"], d["generation"]], g)
    assert world == (d["provenance"]["evolution"].get("world") or {})
    if "genotype_sha256" in d:
        assert d["genotype_sha256"] == genotype_digest(g)
    # the same genes as the source RUN_DIR#R@G the card names
    run_gen = os.path.join(root, d["provenance"]["run_dir"]) + f"#{d['run']}@{d['generation']}"
    g2, _, _, world2 = load_controller(run_gen)
    assert np.array_equal(g, g2) and world2 == world
    return d, g, desc


def test_shipped_controllers_are_committed_runs_best_genotypes():
    """`paper` (the default SOURCE) and `best`, each with its card; `best`
    meets the whole target on its own samples; old names are aliases or
    retired with a message saying where the genes are."""
    from jaxtransport.io.controllers import PACKAGED_CHAMPIONS, controller_card
    from jaxtransport.io.sources import load_genotype

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    assert sorted(PACKAGED_CHAMPIONS) == ["best", "paper"]
    d, g, desc = _check_shipped("paper", root)
    assert "packaged champion" in desc and np.array_equal(load_genotype(None)[0], g)
    assert d["provenance"]["evolution"]["n_robots"] == 4 and 0 < d["score"] <= 1
    assert d["config"]["first"] == 1000 and d["config"]["last"] == 3000  # the paper's range
    card = controller_card("paper")
    assert "deviations: none" in card and "751/1600 trials, 4 of 16" in card
    # best: re-tested, not selected; Table 1 (both halves on 100 pooled trials), Fig. 2b's order on the
    # first long face, and 12 of 16 conditions at >= 80 % in each of its Fig. 2a samples
    a, g, desc = _check_shipped("best", root)
    assert "from the packaged genotype 'best'" in desc
    pooled = a["table1"]["pooled"]
    first = {k: v["first_long_side_mean"] for k, v in pooled.items()}
    assert pooled["static"]["trials"] >= 100 and first["static"] >= 1 and first["non-static"] <= 0.2
    assert first["H"] > max(first["L"], first["R"])
    assert len({f["seed"] for f in a["fig2a_samples"]}) >= 2 and all(f["of"] == 1600 for f in a["fig2a_samples"])
    assert all(sum(r >= 0.8 for r in f["conditions"].values()) >= 12 for f in a["fig2a_samples"])
    assert {s["genotype_sha256"] for s in [*a["fig2a_samples"], *a["table1"]["samples"]]} == {a["genotype_sha256"]}
    card = controller_card("best")
    for words in ("mu_contact = 0.35", "fitness_worst = 0.75", "table1_trials = 8", "trials = 48",
                  "12 of 16 conditions", "static 1.42, non-static 0.12", "#1@315"):
        assert words in card
    # old names: target is best's genes under its old name; table1 is retired, its genes in its run directory
    assert np.array_equal(load_genotype("packaged:target")[0], g)
    with pytest.raises(ConfigError, match="packaged:table1 is retired in 0.9.0.*#1@495"):
        load_genotype("packaged:table1")
    with pytest.raises(ConfigError, match="unknown packaged controller 'nope' \\(packaged: paper, best\\)"):
        load_genotype("packaged:nope")


def test_run_generation_source_names_one_best_genotype(tmp_path):
    """RUN_DIR#R@G: run R's best genotype of generation G, in the run's world;
    a run or generation outside the run is refused."""
    from jaxtransport.io.sources import load_controller, load_run_history

    run = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "run-mu035")
    best, _ = load_run_history(run)
    g, desc, sensors, world = load_controller(f"{run}#1@37")
    assert np.array_equal(g, best[1, 37]) and "run 1, generation 37" in desc and world == {"mu_contact": 0.35}
    for bad in ("#2@0", "#0@120"):
        with pytest.raises(ConfigError, match="has runs 0-1 and generations 0-119"):
            load_controller(run + bad)


def test_group_sizes_are_balanced_over_the_devices():
    """Largest first to the least loaded device (cost ~N^2 + 8N per trial)."""
    assert grid.place_groups([3, 4, 5, 6], 2) == {6: 0, 5: 1, 4: 1, 3: 0}
    assert set(grid.place_groups([3, 4, 5, 6], 1).values()) == {0}
    many = grid.place_groups(list(range(3, 17)), 2)
    loads = [sum(n * n + 8 * n for n, d in many.items() if d == k) for k in (0, 1)]
    assert abs(loads[0] - loads[1]) <= 16 * 16 + 8 * 16  # within one group's cost
