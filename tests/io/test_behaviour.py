"""io/behaviour.py: a behaviour result written to its directory, a stale
detachment figure removed."""

import json
import os

from jaxtransport.io.behaviour import write_behaviour


def _tests():
    one = {"length": 0.3, "mass": 0.6, "contact_s": [10.0, 12.0], "repositioning": [1, 2], "first_long_side": [1, 0]}
    return {k: dict(one) for k in ("L", "H", "R", "static", "non-static")}


def test_write_behaviour_writes_every_file_and_drops_a_stale_figure(tmp_path):
    rows = [{"test": "static", "object": "30 cm / 600 g", "trials": 2, "time_to_other_side_s": None}]
    out = str(tmp_path)
    open(os.path.join(out, "detachments.png"), "wb").write(b"old")
    result = {"seed": 0, "summary": rows, "tests": _tests(), "detachments": []}
    names = write_behaviour(out, result)
    assert names == ["behaviour.json", "table1.csv", "fig2b.png"]
    assert not os.path.exists(os.path.join(out, "detachments.png"))  # an earlier result's, not this one's
    assert json.load(open(os.path.join(out, "behaviour.json")))["summary"] == rows
    csv = open(os.path.join(out, "table1.csv")).read().splitlines()
    assert csv[0] == "test,object,trials,time_to_other_side_s" and csv[1] == "static,30 cm / 600 g,2,"
    assert open(os.path.join(out, "fig2b.png"), "rb").read(8) == b"\x89PNG\r\n\x1a\n"
