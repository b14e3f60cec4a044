"""Champion selection over run directories, written to them
(``champion.json``, ``champion.csv``): the computation is
:mod:`jaxtransport.analysis.champion`, this module reads the candidates and
writes the result (``jaxtransport champion``)."""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from jaxtransport.analysis import champion
from jaxtransport.analysis.champion import ChampionConfig, candidate_generations
from jaxtransport.analysis.grid import fig2a_conditions
from jaxtransport.config import ConfigError, SimConfig, world_text
from jaxtransport.files import atomic_write, npy_bytes, write_csv, write_json
from jaxtransport.io.sources import _provenance, load_run_history, run_disabled_sensors, run_policy, run_world
from jaxtransport.sensors import sensor_mask


def directory_configs(cc: ChampionConfig, ranges: list[tuple[int, int] | None]) -> list[ChampionConfig]:
    """One ChampionConfig per run directory: ``cc`` with that directory's
    (first, last) generation range, or ``cc`` itself where the range is None."""
    return [cc if r is None else dataclasses.replace(cc, first=r[0], last=r[1]).validate() for r in ranges]


def candidate_count(dirs: list[str], cc: ChampionConfig, ranges: list[tuple[int, int] | None]) -> int:
    """How many candidates (genotypes) the first round of
    :func:`select_champion` evaluates over ``dirs`` (with ``cc.distinct``,
    the distinct ones): champion.json's ``candidates``, and with
    :func:`champion.selection_trials` a progress bar's total."""
    total, rows = 0, []
    for d, c in zip(dirs, directory_configs(cc, ranges)):
        best, stats = load_run_history(d)
        runs, n_gen = stats.shape[:2]
        gens = candidate_generations(n_gen, c)[0]
        total += runs * len(gens)
        if cc.distinct:
            rows += [best[r, g] for r in range(runs) for g in gens]
    if cc.distinct and rows:  # the first occurrences, as champion.select evaluates them
        first = champion.distinct_rows(np.stack(rows).astype(np.float32))
        return int((first == np.arange(len(first))).sum())
    return total


def _later_rounds(sel, i: int, cc: ChampionConfig) -> dict:
    """champion.json's record of the second and third rounds candidate ``i`` took part in."""
    out = {}
    if i in sel.final and i in sel.grid:  # the second round did not decide: keep its score too
        out["second_round"] = {"successes": int(sel.final[i][0]), "trials": sel.final_trials,
                               "mean_displacement": float(sel.final[i][1])}
    if i in sel.grid:
        met, succ, _, per = sel.grid[i]
        labels = [c.label for c in fig2a_conditions(cc.groups)]
        out["grid_round"] = {"conditions_met": met, "conditions": len(labels), "threshold": cc.grid_threshold,
                             "trials_per_condition": cc.grid_finalist_trials, "seed": cc.seed + 2,
                             "ranked_by": cc.grid_rank,
                             "successes": succ, "per_condition": dict(zip(labels, per))}
    return out


#: what pooled run directories may differ in (their protocol is the rest of config.json)
POOLABLE = ("runs", "seed", "generations", "checkpoint_every", "keep_every", "init_from", "init_generations")


def check_one_protocol(dirs: list[str]) -> None:
    """Refuse to pool run directories evolved with different protocols: every
    field of their config.json but :data:`POOLABLE` (how many runs, their
    seed and length, checkpoints, where they started) must agree; a
    directory without config.json (a bare history) is not checked."""
    from jaxtransport.io.rundir import config_diff, load_config

    cfgs = [(d, load_config(d)) for d in dirs if os.path.exists(os.path.join(d, "config.json"))]
    for d, cfg in cfgs[1:]:
        diff = config_diff(cfgs[0][1], cfg, ignore=POOLABLE)
        if diff:
            a, b = cfgs[0][1].flat(), cfg.flat()
            what = ", ".join(f"{k} {a.get(k, '?')} vs {b.get(k, '?')}" for k in diff[:3])
            raise ConfigError(f"{d} was evolved with another protocol than {cfgs[0][0]} ({what}): pool runs of one "
                              "protocol")


def select_champion(run_dir: str | list[str], cc: ChampionConfig, sim: SimConfig | None = None,
                    overwrite: bool = False, progress=None, log=print, out_dir: str | None = None,
                    ranges: list[tuple[int, int] | None] | None = None) -> dict:
    """Re-evaluate the best genotype of every generation in the range, of every
    run in ``run_dir`` (:func:`jaxtransport.analysis.champion.select`); write
    champion.json (genotype, run, generation, score), champion.npy and
    champion_ranking.csv there (or in ``out_dir``). Score = success rate over
    the varied trial set (the second round's with finalists), ties broken by
    mean displacement.

    ``run_dir`` may be a list of run directories (e.g. evolutions with other
    seeds): their runs are pooled into one selection, as the paper pools its
    20 runs; ``out_dir`` is then required, the ranking gets a ``run_dir``
    column and the champion's ``run_dir`` / provenance name the directory it
    came from. The directories must have been evolved with the same sensors.

    ``ranges``: one (first, last) generation range per directory, or None
    for ``cc``'s (runs of different lengths: e.g. the last two thirds of
    each, as the paper's 1000-3000 of 3000)."""
    cc.validate()
    dirs = [run_dir] if isinstance(run_dir, str) else list(run_dir)
    if not dirs:
        raise ConfigError("no run directory given")
    ranges = [None] * len(dirs) if ranges is None else list(ranges)
    if len(ranges) != len(dirs):
        raise ConfigError(f"{len(ranges)} generation ranges for {len(dirs)} run directories")
    ccs = directory_configs(cc, ranges)
    if len(set(map(os.path.normpath, dirs))) < len(dirs):
        raise ConfigError("a run directory is given twice")
    if len(dirs) > 1 and out_dir is None:
        raise ConfigError("pooling several run directories needs an output directory (--out)")
    out = out_dir or dirs[0]  # a champion of a part of the run (e.g. its first G generations) goes elsewhere
    if os.path.exists(os.path.join(out, "champion.json")) and not overwrite:
        raise ConfigError(f"{out} already has a champion.json; pass --overwrite to select again")
    histories = [load_run_history(d) for d in dirs]
    disabled = run_disabled_sensors(dirs[0])
    for d in dirs[1:]:
        if run_disabled_sensors(d) != disabled:
            raise ConfigError(f"{d} was evolved without {list(run_disabled_sensors(d))}, {dirs[0]} without "
                              f"{list(disabled)}: pool runs of one sensor set")
    world = run_world(dirs[0])
    for d in dirs[1:]:
        if run_world(d) != world:
            raise ConfigError(f"{d} was evolved in the world {run_world(d)}, {dirs[0]} in {world}: pool runs of "
                              f"one world")
    policy = run_policy(dirs[0])
    for d in dirs[1:]:
        if run_policy(d) is not policy:
            raise ConfigError(f"{d} evolved the controller {run_policy(d).name}, {dirs[0]} {policy.name}: pool runs "
                              "of one controller")
    check_one_protocol(dirs)  # the rest of the protocol (after the sensors, world and controller, named above)
    if world:
        log(f"evolved in a changed world: {world_text(world)} (the candidates are evaluated in it)")
    cand, genos, fitness = [], [], []  # cand: (directory index, run, generation)
    note = ""
    for k, (best, stats) in enumerate(histories):
        gens, n = candidate_generations(best.shape[1], ccs[k])
        if n:
            note = f"{dirs[k]}: {n}" if len(dirs) > 1 else n
            log(note)
        for r in range(best.shape[0]):
            for g in gens:
                cand.append((k, r, g))
                genos.append(best[r, g])
                fitness.append(float(stats[r, g, 0]))
    genos = np.stack(genos).astype(np.float32)
    os.makedirs(out, exist_ok=True)
    sel = champion.select(genos, cc, sim, progress, sensor_mask(disabled) if disabled else None, world, policy)
    labels = {"run": [r for _, r, _ in cand], "generation": [g for _, _, g in cand]}
    if len(dirs) > 1:
        labels = {"run_dir": [os.path.normpath(dirs[k]) for k, _, _ in cand], **labels}
    head, rows = sel.table(labels, {"fitness": fitness})
    write_csv(os.path.join(out, "champion_ranking.csv"), head, rows)
    i = sel.champion
    k, run, gen = cand[i]
    s_i, t_i, d_i = sel.score(i)
    champ = {
        "run": int(run),
        "generation": int(gen),
        "score": float(s_i / t_i),
        "successes": int(s_i),
        "trials": t_i,
        "mean_displacement": float(d_i),
        "first_round": {"successes": int(sel.successes[i]), "trials": sel.trials,
                        "mean_displacement": float(sel.displacement[i])},
        "fitness": fitness[i],
        **_later_rounds(sel, i, cc),
        "candidates": len(cand),
        "config": dataclasses.asdict(cc),
        "note": note,
        "disable_sensors": list(disabled),
        "world": world,
        "provenance": _provenance(dirs[k], histories[k][0].shape[1]),
        "genotype": [float(x) for x in genos[i]],
    }
    if len(dirs) > 1:
        champ["run_dir"] = os.path.normpath(dirs[k])
        champ["pooled"] = [{"run_dir": os.path.normpath(d), "runs": int(h[0].shape[0]),
                            "generations_run": int(h[0].shape[1]), "generations": [c.first, c.last]}
                           for d, h, c in zip(dirs, histories, ccs)]
    atomic_write(os.path.join(out, "champion.npy"), npy_bytes(genos[i]))
    write_json(os.path.join(out, "champion.json"), champ)
    return champ

