"""cli/reproduce.py: the tables of paper_summary.md."""

from __future__ import annotations

import json

from jaxtransport.cli import reproduce


def test_paper_summary_names_the_world_and_sensors_of_the_evolution():
    evolved_in = reproduce.evolved_in
    assert evolved_in({"disable_sensors": [], "world": {}}) == []
    assert evolved_in({}) == []  # a champion.json from before 0.8.3
    lines = evolved_in({"disable_sensors": ["optic_flow"], "world": {"flow_noise": 0.1, "mu_contact": 0.35}})
    assert lines == ["Evolved without optic_flow: those inputs are zeroed in every stage.",
                     "Evolved in a changed world (flow_noise = 0.1, mu_contact = 0.35): every stage runs in it.", ""]
    text = reproduce.grid_round_text
    assert text({"successes": 3}) == ""  # no third round
    gr = {"trials_per_condition": 40, "seed": 3, "conditions_met": 11, "conditions": 16, "threshold": 0.8}
    assert text({"grid_round": gr}) == " on the Fig. 2a grid, 40 per condition, seed 3: 11 of 16 conditions at >= 80 %"
    assert text({"grid_round": {**gr, "ranked_by": "successes"}}).endswith("at >= 80 %, ranked by successes")

def test_paper_summary_behaviour_table_reads_files_of_older_versions(tmp_path):
    """The single-robot table is recomputed from the per-trial lists: a
    behaviour.json saved before the summary's field was renamed (0.8.11)
    gives the same table, counted by hand."""
    table = reproduce.behaviour_table
    test = {"length": 0.3, "mass": 0.6, "counter_push": False, "dt": 0.13, "repositioning": [0, 2, 1],
            "first_long_side": [0, 1, 0], "other_side_step": [-1, 10, -1], "contact_s": [50.0, 40.0, 30.0],
            "displacement": [0.1, 0.2, 0.3]}
    old = {"command": "jaxtransport behaviour g.npy", "tests": {"H": test},
           "summary": [{"test": "H", "trials_without_repositioning": 2}]}  # the old name, incomplete
    d = tmp_path / "b"
    d.mkdir()
    (d / "behaviour.json").write_text(json.dumps(old))
    lines = table(str(d))
    # 3 events in 3 trials; 1 on the first long side; 2 trials with none there
    assert lines[2] == "| H | 30 cm / 600 g | 1.00 | 0.33 | 2/3 | 40.0 | - | 0.200 |"  # no head-on times before 0.8.13
    test["head_on_s"] = [30.0, 0.0, 6.0]
    (d / "behaviour.json").write_text(json.dumps({**old, "tests": {"H": test}}))
    assert table(str(d))[2] == "| H | 30 cm / 600 g | 1.00 | 0.33 | 2/3 | 40.0 | 30 % | 0.200 |"  # 36 of 120 s
    assert lines[-2] == "Non-static hand: touching (`behaviour --hand`)."  # the rule of the files before 0.8.13
    assert lines[-1] == "Command: `jaxtransport behaviour g.npy`"
