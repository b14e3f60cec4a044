"""io/champion.py: champion selection written to run directories: refusals, pooling, ranges, finalists,
the grid round, distinct genotypes."""

import dataclasses
import json
import os

import numpy as np
import pytest

from jaxtransport import ctrnn
from jaxtransport.analysis import champion
from jaxtransport.config import ConfigError
from jaxtransport.evolution.engine import EvoConfig
from jaxtransport.io import champion as io_champion, sources
from jaxtransport.io.rundir import RunState, prepare_run_dir, write_best, write_outputs

from tests._scripts import script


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
    write_best(b, best_b)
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
    # the pooled champion replaces a paper.json of other genes, which it keeps as paper-before first
    ship_champion = script("ship_controller")["ship_champion"]
    paper = tmp_path / "paper.json"
    paper.write_text(json.dumps({**shipped, "genotype": [0.25] * len(champ["genotype"])}))
    with pytest.raises(ConfigError, match="already ships other genes"):
        ship_champion(out, path=str(paper))
    new = ship_champion(out, path=str(paper), retire_as="paper-before")
    assert new["retired"] == str(tmp_path / "paper-before.json") and "retired" not in json.loads(paper.read_text())
    assert json.loads(paper.read_text())["genotype"] == champ["genotype"]
    kept = json.loads((tmp_path / "paper-before.json").read_text())
    assert kept["genotype"] == [0.25] * len(champ["genotype"]) and kept["name"] == "paper-before"
    assert kept["was"]["replaced_by"] == f"run {champ['run']}, generation {champ['generation']} of {champ['run_dir']}"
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
    cfg["config"]["disable_sensors"] = []
    cfg["config"]["trials"] = 3  # another protocol: refused before anything is evaluated
    (tmp_path / "s1" / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ConfigError, match=r"another protocol than .*\(trials 2 vs 3\): pool runs of one protocol"):
        io_champion.select_champion([a, b], cc, out_dir=str(tmp_path / "z"))
    assert not os.path.exists(tmp_path / "z")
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

    def fake_rank(genotypes, cc, sim=None, progress=None, mask=None, world=None, policy=None):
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

def test_champion_grid_round_decides_by_conditions_met(tmp_path, monkeypatch, capsys):
    """With grid finalists, the third round orders the top K by conditions met
    (not by successes); champion.json keeps the second round's score and the
    third round's per-condition successes; the CLI names the round."""
    run = str(tmp_path / "run")
    _fake_run(run)

    def fake_rank(genotypes, cc, sim=None, progress=None, mask=None, world=None, policy=None):
        if cc.seed == 1:  # first round over the 6 candidates
            return np.array([5.0, 4.0, 3.0, 2.0, 0.0, 0.0]), np.zeros(6)
        return np.array([9.0, 8.0, 1.0]), np.ones(3)  # second round: candidates 0 > 1 > 2

    def fake_grid(genotypes, cc, sim=None, mask=None, world=None, progress=None, policy=None):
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

    def fake_rank(genotypes, cc, sim=None, progress=None, mask=None, world=None, policy=None):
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
