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
