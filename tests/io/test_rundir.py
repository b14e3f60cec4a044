"""io/rundir.py: the run directory's format: kept populations, checkpoints."""

import os

import numpy as np
import pytest

from jaxtransport.cli import main
from jaxtransport.config import ConfigError
from jaxtransport.evolution import engine as E
from jaxtransport.io import driver, rundir as R, sources


#: a tiny evolution of the paper's trial set (kept populations do not depend on the trials)
KEPT = E.EvoConfig(runs=1, generations=2, population=4, n_elite=1, n_parents=3, trials=1, steps=1, n_robots=2,
                   checkpoint_every=1)


def test_kept_populations_start_a_run_from_a_past_generation(tmp_path, capsys):
    """``keep_every``: the populations after every K-th generation stay in
    ``populations/``, equal to the checkpoint of a run stopped there; ``DIR@G``
    starts a run from them, and a generation not kept is refused by name."""
    src, short, dst = (str(tmp_path / x) for x in ("src", "short", "dst"))
    cfg = KEPT.replace(runs=2, generations=4, checkpoint_every=1, keep_every=2)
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
    driver.evolve(dst, KEPT.replace(init_from=f"{src}/@2", seed=3), progress=False)
    np.testing.assert_array_equal(np.load(os.path.join(dst, "init_populations.npy")), at2[:1])
    saved = R.load_config(dst)
    assert sources.init_sources(saved.hooks.init_from) == [f"{src}@2"] and saved.hooks.init_generations == 2
    # pooling two generations of one lineage
    both, done = sources.initial_populations(KEPT.replace(init_from=f"{src}@2,{src}"))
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


def test_config_diff_names_flat_fields_and_an_objective_part_without_them():
    from jaxtransport.evolution import objectives as O

    base = KEPT
    assert R.config_diff(base, base.replace(generations=9, keep_every=1)) == []  # resumable
    assert R.config_diff(base, base.replace(table1_trials=2)) == ["table1_trials"]
    assert R.config_diff(base, base.replace(init_from="x")) == ["init_from"]

    class Median(O.Mean):
        name = "median"

    assert R.config_diff(base, base.replace(objective=O.Objective(aggregate=Median()))) == ["objective"]


def test_the_checkpoint_does_not_repeat_the_best_genotypes(tmp_path):
    """The per-run best-genotype files hold the history once; the checkpoint
    reads it back (files written ahead of a checkpoint are cut to it; after a
    crash between two files, all are cut to the shortest), a directory of
    before 0.13 (one best_genotypes.npy) loads and is rewritten per run, and
    a checkpoint of before 0.12 with its own copy still loads."""
    cfg = E.EvoConfig(runs=2, generations=4, population=3, trials=1, steps=5, n_elite=1, n_parents=2).validate()
    d = str(tmp_path / "run")
    R.prepare_run_dir(d, cfg)
    rng = np.random.default_rng(0)
    best = rng.uniform(size=(2, 3, cfg.n_genes)).astype(np.float32)
    stats = rng.uniform(size=(2, 3, len(E.stats_columns(cfg)))).astype(np.float32)
    pops = rng.uniform(size=(2, 3, cfg.n_genes)).astype(np.float32)
    R.write_outputs(d, cfg, R.RunState(pops, 3, stats, best), plot=False)
    with np.load(os.path.join(d, "checkpoint.npz")) as z:
        assert "best" not in z.files and int(z["done"]) == 3
    assert sorted(f for f in os.listdir(d) if f.startswith("best")) == ["best_genotypes-run00.npy",
                                                                          "best_genotypes-run01.npy"]
    np.testing.assert_array_equal(np.load(R.best_path(d, 1)), best[1])
    st = R.load_checkpoint(d, cfg)
    np.testing.assert_array_equal(st.best, best)
    np.testing.assert_array_equal(st.stats, stats)
    # a crash after the best genotypes and before the checkpoint: one generation ahead
    ahead = np.concatenate([best, best[:, :1]], 1)
    R.write_best(d, ahead)
    np.testing.assert_array_equal(R.load_checkpoint(d, cfg).best, best)
    # a crash between run 0's file and run 1's: run 1 is a generation shorter, and both are cut to it
    np.save(R.best_path(d, 0), np.concatenate([ahead[0], ahead[0, :1]]))
    np.testing.assert_array_equal(R.read_best(d), ahead)
    R.write_best(d, best[:, :2])
    with pytest.raises(ConfigError, match="hold 2 generations, the checkpoint 3"):
        R.load_checkpoint(d, cfg)
    os.remove(R.best_path(d, 0))
    with pytest.raises(ConfigError, match=r"runs \[1\], not 0..0"):
        R.load_checkpoint(d, cfg)
    # a directory of before 0.13: one file for all runs; writing replaces it with the per-run files
    os.remove(R.best_path(d, 1))
    with pytest.raises(ConfigError, match="has a checkpoint but no best genotypes"):
        R.load_checkpoint(d, cfg)
    np.save(os.path.join(d, "best_genotypes.npy"), best)
    np.testing.assert_array_equal(R.load_checkpoint(d, cfg).best, best)
    R.write_outputs(d, cfg, R.RunState(pops, 3, stats, best), plot=False)
    assert not os.path.exists(os.path.join(d, "best_genotypes.npy"))
    np.testing.assert_array_equal(R.read_best(d), best)
    # the format of before 0.12: the checkpoint carries its own copy
    z = dict(np.load(os.path.join(d, "checkpoint.npz")))
    np.savez(os.path.join(d, "checkpoint.npz"), **z, best=best)
    np.testing.assert_array_equal(R.load_checkpoint(d, cfg).best, best)
