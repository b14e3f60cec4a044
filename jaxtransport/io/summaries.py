"""What a run directory's stats.csv says, summarised: per run (``run_summary``)
and per block of generations (``run_blocks``), with the Table 1 bonus term
where the objective had one (``jaxtransport summary``)."""

from __future__ import annotations

import os

import numpy as np

from jaxtransport.analysis.events import episodes
from jaxtransport.config import ConfigError
from jaxtransport.evolution.engine import STATS_COLUMNS
from jaxtransport.io.rundir import load_config, load_stats, stats_header


#: stats.csv's column index by name (engine.STATS_COLUMNS)
_STATS_INDEX = {name: i for i, name in enumerate(STATS_COLUMNS)}


def _stats_contrast(row: np.ndarray, who: str, t1, header: tuple[str, ...]) -> np.ndarray:
    """The Table 1 contrast term of stats.csv rows (the last axis: the
    columns ``header``) for ``who`` ("best" or "mean"), as gated and capped in
    the fitness: the ``best_table1`` / ``mean_table1`` column over the
    weight; where a run made before 0.10 lacks it, worked back from the
    fitness (the bonus is what it adds to f1 + f2 - f3)."""
    c = _STATS_INDEX
    group = row[..., c[f"{who}_f1"]] + row[..., c[f"{who}_f2"]] - row[..., c[f"{who}_f3"]]
    inferred = (row[..., c[who]] - group) / t1.weight
    name = f"{who}_{t1.name}"
    if name not in header:
        return inferred
    recorded = row[..., header.index(name)] / t1.weight
    return np.where(np.isnan(recorded), inferred, recorded)


def _best_contrast(rows: np.ndarray, t1, header) -> tuple[np.ndarray, np.ndarray]:
    """The best genotype's Table 1 contrast in stats.csv rows, with its own
    gate min(1, f2 / D) undone per row (NaN where it moved nothing: no gate
    to undo), and whether it is at the bonus's cap (at least that much;
    float32 stats: within 1e-3; False where NaN)."""
    con = _stats_contrast(rows, "best", t1, header)
    if t1.gate:
        gate = np.minimum(1.0, rows[..., _STATS_INDEX["best_f2"]] / t1.gate)
        con = np.where(gate > 0, con / np.where(gate > 0, gate, 1.0), np.nan)
    return con, np.nan_to_num(con, nan=-np.inf) >= t1.cap - 1e-3


def _table1_fields(t1) -> dict:
    """A summary's Table 1 fields (zeros without the bonus term)."""
    if t1 is None:
        return {"table1_trials": 0, "table1_weight": 0.5, "table1_gate": 0.0, "table1_cap": 0.0}
    return {"table1_trials": t1.trials, "table1_weight": t1.weight, "table1_gate": t1.gate, "table1_cap": t1.cap}


def _first_sustained(above: np.ndarray, sustain: int) -> int | None:
    """The first index from which ``above`` (bools, one per generation) holds
    for ``sustain`` consecutive generations (the maximal runs of True are
    analysis/events.py's ``episodes``); None when it never does."""
    return next((s for s, e in episodes(above) if e - s + 1 >= sustain), None)


def _summarised(run_dir: str, generations: int | None):
    """``(config, every stats.csv column (R, G, C), their names, the G to
    summarise)`` of a run directory, G checked against what it has (default: all)."""
    cfg = load_config(run_dir)
    try:
        stats = load_stats(run_dir, components=True)
        header = stats_header(run_dir)
    except (OSError, ValueError) as e:
        raise ConfigError(f"{run_dir}: cannot read stats.csv ({e})") from None
    have = stats.shape[1]
    at = have if generations is None else generations
    if not 1 <= at <= have:
        raise ConfigError(f"{run_dir} has {have} generations; cannot summarise the first {at}")
    return cfg, stats, header, at


def run_summary(run_dir: str, generations: int | None = None, moved: float = 1.0, sustain: int = 1) -> dict:
    """What RESULTS.md reads off a run directory's stats.csv, per run, over
    its first ``generations`` generations (default: all it has): the best
    fitness and its generation's f1, f2, f3; the largest f2 of the best
    genotype and where; the first generation whose best genotype moved the
    object ``moved`` m on average (None: never), or with ``sustain`` W > 1 the
    first from which it did so in W consecutive generations (a noisy run's
    best genotype can clear the bar once by a lucky draw of trials: a
    24-trial run's best f2 is the top of 100 noisy means); the population's mean f2 in
    the last generation. Also the run's trial set and how far it is from the
    generations its config asks for. A run evolved with ``table1_trials``
    also gets the Table 1 contrast (evolution/contrast.py, in [-1, 1]) of
    its best genotype (``best_contrast``; with ``table1_gate``, its gate
    undone, None when it moved nothing) and the population's mean in the
    last generation (``last_mean_contrast``; gated: the mean of each
    genotype's gated contrast, which stats.csv cannot undo). With
    ``table1_cap`` c both are of the capped contrast min(contrast, c), and
    ``best_at_cap`` says whether the best genotype is at c (has at least c)."""
    cfg, stats, header, at = _summarised(run_dir, generations)
    t1 = cfg.objective.bonus("table1")
    have = stats.shape[1]
    if sustain < 1:
        raise ConfigError(f"sustain must be >= 1 generation, got {sustain}")
    def num(x):  # None where a run older than the fitness components lacks them
        return None if np.isnan(x) else float(x)

    c = _STATS_INDEX
    runs = []
    for r, st in enumerate(stats[:, :at]):
        g = int(np.argmax(st[:, c["best"]]))
        f2 = st[:, c["best_f2"]]
        top = None if np.all(np.isnan(f2)) else int(np.nanargmax(f2))
        runs.append({
            "run": r, "best": float(st[g, c["best"]]), "best_generation": g,
            **{f"best_{k}": num(st[g, c[f"best_{k}"]]) for k in ("f1", "f2", "f3")},
            "max_f2": None if top is None else float(f2[top]), "max_f2_generation": top,
            "first_moved": _first_sustained(f2 >= moved, sustain),
            "last_mean_f2": num(st[-1, c["mean_f2"]]),
        })
        if t1 is not None:
            con, at_cap = _best_contrast(st[g], t1, header)
            best_c = None if np.isnan(con) else float(con)
            runs[-1].update(best_contrast=best_c,
                            last_mean_contrast=float(_stats_contrast(st[-1], "mean", t1, header)))
            if t1.cap:
                runs[-1]["best_at_cap"] = bool(at_cap)
    t1f = _table1_fields(t1)
    return {"run_dir": os.path.normpath(run_dir), "trial_set": cfg.trial_set, "algorithm": cfg.algorithm,
            "disable_sensors": list(cfg.disable_sensors), "world": dict(cfg.world), "generations": at, "generations_run": have,
            "generations_planned": cfg.generations, "moved": moved, "sustain": sustain,
            "table1_trials": t1f["table1_trials"], "table1_gate": t1f["table1_gate"], "table1_cap": t1f["table1_cap"],
            "runs": runs}


def run_blocks(run_dir: str, block: int, start: int = 0, generations: int | None = None) -> dict:
    """stats.csv per ``block`` generations, from generation ``start`` to the
    first ``generations`` (default: all): per run and block the means of the
    best and the population's mean fitness, of the best genotype's f2 and of
    the population's mean f2. A run evolved with ``table1_trials`` also gets
    the best genotype's Table 1 contrast (as ``run_summary`` reads it: the
    gate undone, generations whose best genotype moved nothing left out;
    None when all of a block's did) and, with ``table1_cap`` c, the share of
    the block's generations whose best genotype is at c. What RESULTS.md
    quotes when it watches a run "per 25 generations"."""
    cfg, stats, header, at = _summarised(run_dir, generations)
    t1 = cfg.objective.bonus("table1")
    if block < 1:
        raise ConfigError(f"block must be >= 1 generation, got {block}")
    if not 0 <= start < at:
        raise ConfigError(f"{run_dir}: blocks from generation {start} outside its first {at} generations")
    c = _STATS_INDEX

    def mean(x):  # None where a run older than the fitness components lacks them
        return None if x.size == 0 or np.all(np.isnan(x)) else float(np.nanmean(x))

    runs = []
    for r, st in enumerate(stats[:, :at]):
        blocks = []
        for b in range(start, at, block):
            x = st[b:b + block]
            row = {"first": b, "last": b + len(x) - 1, "best": mean(x[:, c["best"]]), "mean": mean(x[:, c["mean"]]),
                   "best_f2": mean(x[:, c["best_f2"]]), "mean_f2": mean(x[:, c["mean_f2"]])}
            if t1 is not None:
                con, at_cap = _best_contrast(x, t1, header)
                row["best_contrast"] = mean(con)
                if t1.cap:
                    row["best_at_cap"] = float(np.mean(at_cap))
            blocks.append(row)
        runs.append({"run": r, "blocks": blocks})
    return {"run_dir": os.path.normpath(run_dir), "block": block, "start": start, "generations": at,
            **_table1_fields(t1), "runs": runs}

