"""io/summaries.py: ``run_summary`` and ``run_blocks`` read the Table 1 term back from stats.csv
(recorded, or worked back for older runs)."""

import numpy as np
import pytest

from jaxtransport.evolution import engine as E


def _run_with_stats(tmp_path, stats, **table1):
    """A run directory whose stats.csv holds the hand-written ``stats``
    (runs x generations x 9: best, mean and std of fitness, best f1 f2 f3,
    mean f1 f2 f3) under a config with 2 Table 1 trials and ``table1``'s
    weight / gate / cap: what `jaxtransport summary` reads the contrast from."""
    from jaxtransport.ctrnn import N_GENES
    from jaxtransport.io.rundir import RunState, prepare_run_dir, write_outputs

    runs, generations = stats.shape[:2]
    run = str(tmp_path / "run")
    cfg = E.EvoConfig(runs=runs, generations=generations, population=4, n_elite=1, n_parents=2, trials=2, steps=10).replace(table1_trials=2, **table1)
    prepare_run_dir(run, cfg)
    state = RunState(np.zeros((runs, 4, N_GENES), np.float32), generations, stats,
                     np.zeros((runs, generations, N_GENES)))
    write_outputs(run, cfg, state, plot=False)
    return run

def test_summary_reads_the_contrast_back(tmp_path, capsys):
    """`jaxtransport summary` recovers W x contrast = fitness - (f1 + f2 - f3)
    from stats.csv: +0.5 for the best genotype, -0.25 for the mean."""
    from jaxtransport.cli import main
    from jaxtransport.io.summaries import run_summary

    stats = np.zeros((1, 3, 9), np.float32)
    stats[0, :, 3:6] = [4.0, 1.0, 0.5]  # best genotype's f1, f2, f3: 4.5 ...
    stats[0, :, 0] = [4.5, 4.7, 4.6]  # ... + 0.4 x 0.5 at generation 1
    stats[0, :, 6:9] = [3.0, 0.5, 1.0]  # mean f1, f2, f3: 2.5 ...
    stats[0, :, 1] = 2.5 - 0.4 * 0.25
    run = _run_with_stats(tmp_path, stats, table1_weight=0.4)
    r = run_summary(run)["runs"][0]
    assert r["best_generation"] == 1
    assert r["best_contrast"] == pytest.approx(0.5, abs=1e-5) and r["last_mean_contrast"] == pytest.approx(-0.25, abs=1e-5)
    assert main(["summary", run]) == 0
    assert "Table 1 contrast (--table1-trials 2) of the best genotype +0.50 (generation 1), population mean -0.25" \
        in capsys.readouterr().out

def test_summary_undoes_the_gate(tmp_path, capsys):
    """With --table1-gate D the best genotype's contrast is recovered by
    dividing by W x min(1, f2 / D); a best genotype that moved nothing has
    none to recover (n/a)."""
    from jaxtransport.cli import main
    from jaxtransport.io.summaries import run_summary

    stats = np.zeros((2, 2, 9), np.float32)
    stats[0, :, 3:6] = [4.0, 0.5, 0.5]  # f2 0.5 of D = 2: a quarter of the bonus
    stats[0, :, 0] = 4.0 + 0.4 * 0.25 * 0.5  # contrast 0.5
    stats[1, :, 3:6] = [3.0, 0.0, 1.0]  # moved nothing: no bonus, no contrast to read
    stats[1, :, 0] = 2.0
    stats[:, :, 6:9] = [3.0, 0.5, 1.0]
    stats[:, :, 1] = 2.5 + 0.4 * 0.1
    run = _run_with_stats(tmp_path, stats, table1_weight=0.4, table1_gate=2.0)
    r0, r1 = run_summary(run)["runs"]
    assert r0["best_contrast"] == pytest.approx(0.5, abs=1e-4) and r1["best_contrast"] is None
    assert r0["last_mean_contrast"] == pytest.approx(0.1, abs=1e-4)
    assert main(["summary", run]) == 0
    out = capsys.readouterr().out
    assert "of the best genotype +0.50" in out and "of the best genotype n/a (it moved nothing)" in out
    assert "mean (gated by min(1, f2 / 2 m)) +0.10" in out

def test_summary_says_the_contrast_is_capped(tmp_path, capsys):
    """With --table1-cap c stats.csv holds W x min(contrast, c): a best
    genotype at the cap is read as "at least" c, the mean as capped."""
    from jaxtransport.cli import main
    from jaxtransport.io.summaries import run_summary

    stats = np.zeros((1, 2, 9), np.float32)
    stats[0, :, 3:6] = [4.0, 1.0, 0.5]
    stats[0, :, 0] = 4.5 + 2.0 * 0.5  # at the cap
    stats[0, :, 6:9] = [3.0, 0.5, 1.0]
    stats[0, :, 1] = 2.5 + 2.0 * 0.125
    run = _run_with_stats(tmp_path, stats, table1_weight=2.0, table1_cap=0.5)
    sm = run_summary(run)
    assert sm["table1_cap"] == 0.5
    assert sm["runs"][0]["best_contrast"] == pytest.approx(0.5, abs=1e-5)
    assert sm["runs"][0]["best_at_cap"] is True
    assert main(["summary", run]) == 0
    out = capsys.readouterr().out
    assert "of the best genotype +0.50 (capped at 0.5: at least that)" in out
    assert "population mean (capped at 0.5) +0.12" in out

def test_summary_blocks_undo_the_gate_per_generation(tmp_path, capsys):
    """summary --blocks: each generation's contrast is recovered with its own
    gate min(1, f2 / D) before the block mean; a generation whose best
    genotype moved nothing is left out (n/a when a whole block is); the
    share at the cap counts the generations with the capped contrast."""
    from jaxtransport.cli import main
    from jaxtransport.io.summaries import run_blocks

    f2 = np.array([1.0, 0.5, 0.0, 2.0], np.float32)
    contrast = np.array([0.5, 0.2, 0.0, 0.1], np.float32)  # generation 0 at the cap
    stats = np.zeros((1, 4, 9), np.float32)
    stats[0, :, 3], stats[0, :, 4], stats[0, :, 5] = 4.0, f2, 0.5
    stats[0, :, 0] = 3.5 + f2 + 2.0 * np.minimum(1, f2 / 1.0) * contrast
    run = _run_with_stats(tmp_path, stats, table1_weight=2.0, table1_gate=1.0, table1_cap=0.5)
    b = run_blocks(run, 2)["runs"][0]["blocks"]
    assert b[0]["best_contrast"] == pytest.approx(0.35, abs=1e-4) and b[0]["best_at_cap"] == 0.5
    assert b[1]["best_contrast"] == pytest.approx(0.1, abs=1e-4) and b[1]["best_at_cap"] == 0.0
    assert run_blocks(run, 1, start=2)["runs"][0]["blocks"][0]["best_contrast"] is None
    assert main(["summary", run, "--blocks", "2"]) == 0
    out = capsys.readouterr().out
    assert "Table 1 contrast, gate min(1, f2 / 1 m) undone | at the cap 0.5 |" in out
    assert "| 0 | 0-1 | " in out and "| +0.35 | 50 % |" in out and "| +0.10 | 0 % |" in out
    assert main(["summary", run, "--blocks", "1", "--from", "2"]) == 0
    assert "| 0.00 m | n/a | 0 % |" in capsys.readouterr().out
