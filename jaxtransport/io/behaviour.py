"""Behaviour results (``jaxtransport behaviour``) written to a directory:
``behaviour.json`` (everything), ``table1.csv`` (the summary rows),
``fig2b.png`` and, with detachment counts, ``detachments.png``."""

from __future__ import annotations

import os

from jaxtransport.files import write_csv, write_json


def write_behaviour(out_dir: str, result: dict) -> list[str]:
    """Write ``result`` (meta, ``summary`` rows, ``tests``, ``detachments``
    as dicts) to ``out_dir``; returns the names written. A stale
    detachments.png (an earlier result with the counts) is removed when this
    one has none."""
    from jaxtransport.analysis.grid import ConditionResult
    from jaxtransport.viz import plots

    rows = result["summary"]
    write_json(os.path.join(out_dir, "behaviour.json"), result)
    write_csv(os.path.join(out_dir, "table1.csv"), list(rows[0]),
              [[("" if v is None else v) for v in r.values()] for r in rows])
    plots.fig2b(result["tests"], os.path.join(out_dir, "fig2b.png"))
    names = ["behaviour.json", "table1.csv", "fig2b.png"]
    stale = os.path.join(out_dir, "detachments.png")
    if result["detachments"]:
        plots.detachments([ConditionResult.from_dict(c) for c in result["detachments"]], stale)
        names.append("detachments.png")
    elif os.path.exists(stale):
        os.remove(stale)
    return names
