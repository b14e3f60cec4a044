"""io/sources.py: genotype sources (files, run directories, RUN_DIR#R@G) and the starting populations
of ``init_from``."""

import json
import os

import numpy as np
import pytest

from jaxtransport import ctrnn
from jaxtransport.cli import main
from jaxtransport.config import ConfigError
from jaxtransport.io import driver, rundir as R, sources

from tests._scripts import ROOT as ROOT_DIR, script_main
from tests.helpers import FIG2A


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

def test_run_generation_source_names_one_best_genotype(tmp_path):
    """RUN_DIR#R@G: run R's best genotype of generation G, in the run's world;
    a run or generation outside the run is refused."""
    from jaxtransport.io.sources import load_controller, load_run_history

    run = os.path.join(ROOT_DIR, "tests", "data", "run-mu035")
    best, _ = load_run_history(run)
    g, desc, sensors, world, _ = load_controller(f"{run}#1@37")
    assert np.array_equal(g, best[1, 37]) and "run 1, generation 37" in desc and world == {"mu_contact": 0.35}
    for bad in ("#2@0", "#0@120"):
        with pytest.raises(ConfigError, match="has runs 0-1 and generations 0-119"):
            load_controller(run + bad)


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
    best0 = np.load(R.best_path(dst, 0))[0]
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
    best = R.read_best(src)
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
