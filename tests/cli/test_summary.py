"""cli/summary.py: ``jaxtransport summary`` tables and blocks from stats.csv."""

import json

import pytest

from jaxtransport.cli import main


def _stats_run(path, columns=9):
    """A run directory with hand-made stats: run 0's best genotype first moves
    the object 1 m in generation 2 and is fittest in generation 3, its
    largest f2 is in generation 4; run 1 never moves it."""
    import numpy as np

    from jaxtransport.evolution.engine import EvoConfig
    from jaxtransport.io.rundir import RunState, prepare_run_dir, write_outputs

    cfg = EvoConfig(runs=2, generations=8, population=4, trials=2, steps=10)
    prepare_run_dir(path, cfg)
    stats = np.zeros((2, 5, 9), np.float32)
    stats[0, :, 0] = [3.0, 3.5, 4.9, 5.4, 5.1]  # best fitness
    stats[0, :, 3:6] = [[4, 0.1, 1], [4, 0.4, 1], [4, 1.2, 0.3], [4, 1.8, 0.4], [4, 1.9, 0.8]]
    stats[0, :, 7] = [0, 0.1, 0.2, 0.3, 0.25]  # population mean f2
    stats[1, :, 0] = [3.0, 3.2, 3.1, 3.2, 3.3]
    stats[1, :, 3:6] = [4, 0.3, 1]
    best = np.zeros((2, 5, 165), np.float32)
    write_outputs(path, cfg, RunState(np.zeros((2, 4, 165), np.float32), 5, stats[:, :, :columns], best), plot=False)

def test_summary_reads_what_results_quote(tmp_path, capsys):
    from jaxtransport.io.summaries import run_summary

    run = str(tmp_path / "run")
    _stats_run(run)
    sm = run_summary(run)
    assert (sm["generations"], sm["generations_run"], sm["generations_planned"]) == (5, 5, 8)
    r0, r1 = sm["runs"]
    assert (r0["best_generation"], r0["first_moved"], r0["max_f2_generation"]) == (3, 2, 4)
    assert r0["best"] == pytest.approx(5.4) and r0["best_f2"] == pytest.approx(1.8)
    assert r0["last_mean_f2"] == pytest.approx(0.25) and r1["first_moved"] is None
    # the first 2 generations only: no transport yet; --moved moves the bar
    assert run_summary(run, 2)["runs"][0]["first_moved"] is None
    assert run_summary(run, moved=1.85)["runs"][0]["first_moved"] == 4
    # --sustain W: the first of W consecutive generations at the bar (f2 1.2, 1.8, 1.9 from generation 2)
    assert [run_summary(run, sustain=w)["runs"][0]["first_moved"] for w in (2, 3, 4)] == [2, 2, None]
    assert run_summary(run, moved=1.5, sustain=2)["runs"][0]["first_moved"] == 3
    assert main(["summary", run]) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith(f"| {run} ")]
    assert len(rows) == 2
    assert "| 0 | 5 of 8 | 5.400 (3: 4.00, 1.800 m, 0.400) | 1.900 m (4) | 2 | 0.250 m |" in rows[0]
    assert "| never |" in rows[1]
    assert main(["summary", run, "--at", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["best_generation"] == 2
    assert main(["summary", run, "--sustain", "4"]) == 0
    out = capsys.readouterr().out
    assert "first generation with best f2 >= 1 m for 4 generations |" in out
    assert "| 1.900 m (4) | never | 0.250 m |" in out
    for args, message in ((["--at", "6"], "has 5 generations"), (["--at", "0"], "--at must be >= 1"),
                          (["--sustain", "0"], "--sustain must be >= 1")):
        assert main(["summary", run] + args) == 2
        assert message in capsys.readouterr().err
    assert main(["summary", str(tmp_path)]) == 2
    assert "not a run directory" in capsys.readouterr().err

def test_summary_blocks(tmp_path, capsys):
    """--blocks B --from G: per run the means over each B generations from G
    (the last block may be shorter); --from alone, B < 1, G outside: exit 2."""
    from jaxtransport.io.summaries import run_blocks

    run = str(tmp_path / "run")
    _stats_run(run)
    t = run_blocks(run, 2, start=1)
    b0 = t["runs"][0]["blocks"]
    assert [(b["first"], b["last"]) for b in b0] == [(1, 2), (3, 4)]
    assert [b["best"] for b in b0] == pytest.approx([4.2, 5.25])
    assert [b["best_f2"] for b in b0] == pytest.approx([0.8, 1.85])
    assert [b["mean_f2"] for b in b0] == pytest.approx([0.15, 0.275])
    assert "best_contrast" not in b0[0]  # evolved without --table1-trials
    assert [(b["first"], b["last"]) for b in run_blocks(run, 2, generations=3)["runs"][1]["blocks"]] == [(0, 1), (2, 2)]
    assert main(["summary", run, "--blocks", "2", "--from", "1"]) == 0
    out = capsys.readouterr().out
    assert f"{run}: means per 2 generations" in out
    assert "| 0 | 3-4 | 5.25 | 0.00 | 1.85 m | 0.28 m |" in out and "| 1 | 1-2 | 3.15 |" in out
    assert main(["summary", run, "--blocks", "5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["blocks"][0]["best"] == pytest.approx(4.38)
    for args, message in ((["--from", "1"], "--from needs --blocks"), (["--blocks", "0"], "--blocks must be >= 1"),
                          (["--blocks", "2", "--from", "5"], "outside its first 5 generations"),
                          (["--blocks", "2", "--from", "-1"], "--from must be >= 0")):
        assert main(["summary", run] + args) == 2
        assert message in capsys.readouterr().err

def test_summary_of_a_run_without_fitness_components(tmp_path, capsys):
    """stats.csv written before the components existed: best fitness only."""
    run = str(tmp_path / "old")
    _stats_run(run, columns=3)
    assert main(["summary", run]) == 0
    row = next(r for r in capsys.readouterr().out.splitlines() if r.startswith(f"| {run} "))
    assert "5.400 (3: n/a, n/a m, n/a) | n/a m (n/a) | never |" in row
    # --blocks on it: fitness means, the missing f2 columns n/a (None in JSON), not 0 or NaN
    assert main(["summary", run, "--blocks", "5"]) == 0
    out = capsys.readouterr().out
    assert "| 0 | 0-4 | 4.38 |" in out and "| n/a m | n/a m |" in out and "nan" not in out
    assert main(["summary", run, "--blocks", "5", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)["runs"][0]["blocks"][0]
    assert b["best"] == pytest.approx(4.38) and b["best_f2"] is None and b["mean_f2"] is None
