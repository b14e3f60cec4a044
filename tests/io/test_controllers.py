"""io/controllers.py: the shipped controllers are the best genotypes of committed runs."""

import os

import numpy as np
import pytest

from jaxtransport.config import ConfigError
from jaxtransport.files import genotype_digest

from tests._scripts import ROOT as ROOT_DIR


def _check_shipped(name: str, root: str):
    """A shipped controller: loaded under its name, its genes those of the
    run directory, run and generation it names (committed under results/),
    its stated digest its genes', run in the world it was evolved in."""
    from jaxtransport.io.controllers import packaged_champion
    from jaxtransport.io.sources import load_controller, load_run_history

    d = packaged_champion(name)
    assert d["name"] == name and d["purpose"]
    g, desc, sensors, world, _ = load_controller(f"packaged:{name}")
    assert np.array_equal(g, np.asarray(d["genotype"], np.float32)) and sensors == ()
    best, _ = load_run_history(os.path.join(root, d["provenance"]["run_dir"]))
    assert np.array_equal(best[d["run"], d["generation"]], g)
    assert world == (d["provenance"]["evolution"].get("world") or {})
    if "genotype_sha256" in d:
        assert d["genotype_sha256"] == genotype_digest(g)
    # the same genes as the source RUN_DIR#R@G the card names
    run_gen = os.path.join(root, d["provenance"]["run_dir"]) + f"#{d['run']}@{d['generation']}"
    g2, _, _, world2, _ = load_controller(run_gen)
    assert np.array_equal(g, g2) and world2 == world
    return d, g, desc

def test_shipped_controllers_are_committed_runs_best_genotypes():
    """`paper` (the default SOURCE) and `best`, each with its card; `best`
    meets the whole target on its own samples; old names are aliases or
    retired with a message saying where the genes are."""
    from jaxtransport.io.controllers import PACKAGED_CHAMPIONS, controller_card
    from jaxtransport.io.sources import load_genotype

    root = ROOT_DIR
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


def test_deviations_name_every_choice_the_paper_did_not_make():
    from jaxtransport.evolution.engine import PRESETS
    from jaxtransport.io.controllers import evolution_deviations

    paper = PRESETS["paper"]
    assert evolution_deviations(paper.to_json()) == [] and evolution_deviations(paper.flat()) == []
    mine = paper.replace(controller="mlp", hidden=8, trials=48, fitness_worst=0.75, init_from="x", table1_trials=8)
    got = evolution_deviations(mine.to_json())
    assert got == ["trials = 48", "init_from = x", "fitness_worst = 0.75", "table1_trials = 8", "controller = mlp",
                   "hidden = 8"]
    assert evolution_deviations(mine.flat()) == got  # a provenance of 0.9 and before reads the same


def test_every_data_file_is_a_shipped_controller(tmp_path):
    """Each jaxtransport/data/NAME.json ships as packaged:NAME (a retired
    `paper` kept under its new name too), `paper` first, then by name."""
    from jaxtransport.io import controllers

    for f in ("best.json", "paper.json", "paper-2-runs.json", "notes.txt"):
        (tmp_path / f).write_text("{}")
    found = controllers._shipped_files(str(tmp_path))
    assert list(found) == ["paper", "best", "paper-2-runs"]
    assert found["paper-2-runs"] == str(tmp_path / "paper-2-runs.json")
    data = os.path.dirname(controllers.PACKAGED_CHAMPION)
    assert sorted(controllers.PACKAGED_CHAMPIONS) == sorted(f[:-5] for f in os.listdir(data) if f.endswith(".json"))
