"""Result files: where genotypes come from (run directories, champion
files, the champion shipped with the package), champion selection written to
a run directory, and evaluation results written and read back.

The output layer: it reads and writes files and draws (through
:mod:`jaxtransport.viz.plots`); the computations are in
:mod:`jaxtransport.analysis`.
"""

from __future__ import annotations

import dataclasses
import os
import re

import numpy as np

from jaxtransport import ctrnn
from jaxtransport.analysis import champion
from jaxtransport.analysis.champion import ChampionConfig, candidate_generations
from jaxtransport.analysis.events import episodes
from jaxtransport.analysis import behaviour, grid
from jaxtransport.analysis.grid import ConditionResult, fig2a_conditions
from jaxtransport.config import ConfigError, SimConfig, default_params, world_text
from jaxtransport.ctrnn import check_genotype
from jaxtransport.evolution.engine import STATS_COLUMNS
from jaxtransport.io.rundir import load_config, load_stats
from jaxtransport.files import (
    atomic_write,
    check_stated_digest,
    genotype_digest,
    load_npy,
    npy_bytes,
    read_genotype_file,
    read_json,
    write_csv,
    write_json,
)
from jaxtransport.sensors import SENSOR_SLICES, sensor_mask

_DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
#: the controllers shipped with the package (``jaxtransport/data/NAME.json``),
#: by the name a SOURCE gives as ``packaged:NAME``: genotype, provenance (run
#: directory, run, generation, evolution config, package version), its
#: scores and a card (``jaxtransport champion --info NAME``). A name never
#: changes genes: a new controller gets a new name (CHANGELOG.md).
#: "paper" (the default SOURCE) is the champion of the paper's own protocol
#: in the model's world; "best" the genotype that meets Fig. 2a, Fig. 2b and
#: Table 1 together, evolved with named deviations (commands run it in the
#: world it was evolved in).
PACKAGED_CHAMPIONS = {"paper": os.path.join(_DATA, "paper.json"),
                      "best": os.path.join(_DATA, "best.json")}
PACKAGED_CHAMPION = PACKAGED_CHAMPIONS["paper"]
#: names of earlier versions: an alias of a shipped controller with the same
#: genes, or None for a retired one (its message says where its genes are)
RENAMED = {"target": "best"}
RETIRED = {
    "table1": "retired in 0.9.0 (it was stage G's run 1, generation 495); load it as "
              "results/mixed46-mu035-worst75-t48-table1cap05w2gate-from-f1#1@495",
}


def _packaged_path(name: str) -> str:
    name = RENAMED.get(name, name)
    if name in RETIRED:
        raise ConfigError(f"packaged:{name} is {RETIRED[name]}")
    if name not in PACKAGED_CHAMPIONS:
        raise ConfigError(f"unknown packaged controller {name!r} (packaged: {', '.join(PACKAGED_CHAMPIONS)})")
    return PACKAGED_CHAMPIONS[name]


def packaged_name(source: str | None) -> str | None:
    """The packaged controller a SOURCE names (``None``, ``champion`` where no
    such file exists, or ``packaged:NAME``), else ``None`` for a path."""
    if source is None or (source == "champion" and not os.path.exists(source)):
        return "paper"
    if source.startswith("packaged:"):
        name = source.split(":", 1)[1]
        _packaged_path(name)
        return RENAMED.get(name, name)
    return None


def packaged_champion(name: str = "paper") -> dict:
    """A shipped controller as a dict (``genotype``, ``provenance``, ``fig2a``, ...)."""
    path = _packaged_path(name)
    if not os.path.exists(path):
        raise ConfigError(f"this installation has no packaged controller {name!r} (jaxtransport/data/"
                          f"{os.path.basename(path)})")
    d = read_json(path)
    check_stated_digest(d, check_genotype(d.get("genotype")), f"the packaged controller {name!r}")
    return d


#: EvoConfig fields that are named deviations from the paper's protocol when
#: they differ from the paper preset (a controller's card lists them)
_DEVIATION_FIELDS = ("trials", "trial_set", "group_sizes", "paper_trials", "paper_groups", "init_from", "world",
                     "fitness_worst", "fitness_mean_share", "migrate_every", "table1_trials", "table1_weight",
                     "table1_gate", "table1_cap", "disable_sensors", "algorithm")


def evolution_deviations(evo: dict) -> list[str]:
    """The named deviations of an evolution config (config.json's ``config``
    or a provenance's ``evolution``) from the paper's protocol, one
    ``NAME = VALUE`` line each (fields a run of that version did not record
    are taken as the paper's)."""
    import json

    from jaxtransport.evolution.engine import PRESETS

    ref = json.loads(json.dumps(dataclasses.asdict(PRESETS["paper"])))
    ref["world"] = dict(ref["world"])
    out = []
    for k in _DEVIATION_FIELDS:
        if k not in evo or evo[k] == ref[k] or (k == "world" and not evo[k]):
            continue
        if k.startswith("table1_") and k != "table1_trials" and not evo.get("table1_trials"):
            continue
        if k in ("group_sizes", "paper_trials", "paper_groups") and evo.get("trial_set", "paper") == "paper":
            continue
        v = world_text(evo[k]) if k == "world" else evo[k]
        out.append(f"{k} = {v}")
    return out


def controller_card(name: str) -> str:
    """The card of a shipped controller (``jaxtransport champion --info NAME``):
    what it is for, the world and named deviations it was evolved with, how
    it was selected, its Fig. 2a and Table 1 figures, and where it comes from."""
    name = RENAMED.get(name, name)
    d = packaged_champion(name)
    prov = d.get("provenance") or {}
    evo = prov.get("evolution") or {}
    disabled, world = _evolved_in(d)
    lines = [f"packaged:{name}", f"  purpose:    {d.get('purpose', '')}",
             f"  source:     {prov.get('run_dir')}, run {d['run']}, generation {d['generation']} "
             f"(of {prov.get('generations_run')} run; SOURCE {prov.get('run_dir')}#{d['run']}@{d['generation']})",
             f"  world:      {world_text(world) if world else 'the calibrated model (docs/MODEL.md)'}"
             + (f", without {'+'.join(disabled)}" if disabled else "")]
    devs = evolution_deviations(evo)
    lines.append("  deviations: " + ("; ".join(devs) if devs else "none (the paper's protocol)"))
    if is_selected(d):
        cc = d.get("config") or {}
        how = (f"champion selection over generations {cc.get('first')}-{cc.get('last')} (every {cc.get('stride', 1)}"
               f"), {d.get('candidates')} candidates, {cc.get('trials')} trials per group size")
        if cc.get("finalists"):
            how += f"; {cc['finalists']} finalists on {cc.get('finalist_trials')} new trials per group size"
        if cc.get("grid_finalists"):
            how += f"; {cc['grid_finalists']} on the Fig. 2a grid ({cc.get('grid_rank', 'conditions')})"
    else:
        how = "re-tested on fresh trials (not a champion selection): " + (d.get("note") or "")
    lines.append(f"  selected:   {how}")
    for f in d.get("fig2a_samples") or ([d["fig2a"]] if d.get("fig2a") else []):
        met = sum(v >= 0.8 for v in f["conditions"].values())
        n = f.get("successes", round(sum(f["conditions"].values()) * (f.get("trials") or 0)))
        of = f.get("of", (f.get("trials") or 0) * len(f["conditions"]))
        lines.append(f"  Fig. 2a:    {n}/{of} trials, {met} of {len(f['conditions'])} conditions at >= 80 % "
                     f"({f.get('trials')} per condition, seed {f.get('seed')})")
    t1 = (d.get("table1") or {}).get("pooled")
    if t1:
        n = t1["static"]["trials"]
        lines.append(f"  Table 1:    first long face, repositioning events per trial: static "
                     f"{t1['static']['first_long_side_mean']:.2f}, non-static {t1['non-static']['first_long_side_mean']:.2f} "
                     f"({n} trials each)")
        lines.append(f"  Fig. 2b:    first long face: H {t1['H']['first_long_side_mean']:.2f}, L "
                     f"{t1['L']['first_long_side_mean']:.2f}, R {t1['R']['first_long_side_mean']:.2f}; all faces: H "
                     f"{t1['H']['repositioning_mean']:.2f}, L {t1['L']['repositioning_mean']:.2f}, R "
                     f"{t1['R']['repositioning_mean']:.2f}")
    lines.append(f"  try:        jaxtransport evaluate packaged:{name} --trials 100")
    return "\n".join(lines)


def is_selected(d: dict) -> bool:
    """Whether a champion file is a selection's champion (``champion``,
    ``jaxtransport reproduce``: it has the selection score) rather than a
    re-tested genotype shipped by :func:`ship_genotype`."""
    return "score" in d


def describe_champion(d: dict, where: str) -> str:
    prov = d.get("provenance", {})
    src = prov.get("run_dir", where)
    if is_selected(d):
        return (f"champion of {src} (run {d['run']}, generation {d['generation']}, "
                f"selection score {d['score']:.3f})" + ("" if where == src else f" from {where}"))
    # a shipped genotype that was re-tested, not selected (ship_genotype)
    return f"genotype of {src} (run {d['run']}, generation {d['generation']}) from {where}"


def _evolved_in(d: dict) -> tuple[tuple[str, ...], dict]:
    """The sensors a champion file's genotype was evolved without and the
    world it was evolved in (its own entries, else its provenance's config)."""
    evo = (d.get("provenance") or {}).get("evolution") or {}
    disabled = tuple(d.get("disable_sensors") or evo.get("disable_sensors") or ())
    world = d.get("world") if d.get("world") is not None else evo.get("world")
    return disabled, _world_dict(world, "its champion file")


def _world_dict(world, where: str) -> dict:
    if world is not None and not isinstance(world, dict):
        raise ConfigError(f"the world recorded in {where} is not a NAME: VALUE mapping: {world!r}")
    return dict(world or {})


#: ``RUN_DIR#R@G``: the best genotype of run R in generation G of a run directory
_RUN_GENERATION = re.compile(r"^(.+)#(\d+)@(\d+)$")


def _read_source(source: str | None) -> tuple[np.ndarray, str, tuple[str, ...], dict]:
    """``(genotype, description, sensors it was evolved without, world it was
    evolved in)`` of any genotype source (see :func:`load_genotype`); each
    file is read once."""
    name = packaged_name(source)
    if name is not None:
        d = packaged_champion(name)
        kind = "champion" if is_selected(d) else "genotype"  # best: re-tested, not selected
        where = f"the packaged {kind}" + ("" if name == "paper" else f" {name!r}")
        return check_genotype(d["genotype"]), describe_champion(d, where), *_evolved_in(d)
    m = _RUN_GENERATION.match(source)
    if m and not os.path.exists(source):
        run_dir, r, g = m.group(1), int(m.group(2)), int(m.group(3))
        best, stats = load_run_history(run_dir)
        if not (0 <= r < best.shape[0] and 0 <= g < best.shape[1]):
            raise ConfigError(f"{source}: {run_dir} has runs 0-{best.shape[0] - 1} and generations "
                              f"0-{best.shape[1] - 1}")
        return check_genotype(best[r, g]), (f"best genotype of {run_dir} run {r}, generation {g} "
                                            f"(fitness {stats[r, g, 0]:.3f})"), \
            run_disabled_sensors(run_dir), run_world(run_dir)
    if os.path.isdir(source):
        champ = os.path.join(source, "champion.json")
        if os.path.exists(champ):
            d = read_json(champ)
            return check_genotype(d["genotype"]), describe_champion(d, source), *_evolved_in(d)
        best, stats = load_run_history(source)
        r = int(np.argmax(stats[:, -1, 0]))
        g = best.shape[1] - 1
        return check_genotype(best[r, g]), (f"best genotype of {source} run {r}, generation {g} "
                                            f"(fitness {stats[r, g, 0]:.3f}; no champion selected)"), \
            run_disabled_sensors(source), run_world(source)
    if not os.path.exists(source):
        raise ConfigError(f"{source} does not exist")
    if source.endswith((".json", ".npy")):
        genes, d = read_genotype_file(source)
        return check_genotype(genes), source, *_evolved_in(d)
    raise ConfigError(f"{source}: expected a run directory, a .npy or a .json genotype file")


def load_genotype(source: str | None = None) -> tuple[np.ndarray, str]:
    """A genotype from a run directory (its champion if selected, else the best
    genotype of the last generation of the run with the best final fitness),
    a ``.npy`` file (165 genes), or a ``.json`` file with a ``genotype`` list
    (e.g. champion.json), or ``RUN_DIR#R@G`` (the best genotype of run R in
    generation G). ``None`` or ``"champion"`` (when no such file exists):
    the controller shipped as "paper"; ``"packaged:NAME"`` one of
    :data:`PACKAGED_CHAMPIONS`. Returns
    ``(genotype, description)``."""
    genotype, desc, _, _ = _read_source(source)
    return genotype, desc


def _run_config(run_dir: str) -> dict:
    path = os.path.join(run_dir, "config.json")
    return read_json(path).get("config", {}) if os.path.exists(path) else {}


def run_disabled_sensors(run_dir: str) -> tuple[str, ...]:
    """The sensors a run directory's evolution ran without (its config.json)."""
    return tuple(_run_config(run_dir).get("disable_sensors", ()))


def run_world(run_dir: str) -> dict:
    """The world a run directory's evolution ran in (its config.json's
    ``world``: the SimParams fields changed from the calibrated model; {}
    for the calibrated model and for runs from before 0.8.3)."""
    return _world_dict(_run_config(run_dir).get("world"), os.path.join(run_dir, "config.json"))


def load_controller(source: str | None = None, disable: tuple[str, ...] = (),
                    world: dict | None = None) -> tuple[np.ndarray, str, tuple, dict]:
    """:func:`load_genotype`, the sensors the genotype was evolved without
    (from a champion's ``disable_sensors``, its provenance, or the run's
    config) together with ``disable``, and the world it was evolved in
    (likewise) changed further by ``world``: ``(genotype, description,
    disabled sensors, world)``. Evaluate an ablated controller with the same
    inputs zeroed, or it reads inputs it never saw in evolution; one evolved
    in a changed world in that world, unless ``world`` says otherwise."""
    from jaxtransport.analysis.grid import check_world

    genotype, desc, found, evolved = _read_source(source)
    disabled = tuple(sorted(set(found) | set(disable)))
    for name in disabled:
        if name not in SENSOR_SLICES:
            raise ConfigError(f"unknown sensor {name!r}; choose from {', '.join(SENSOR_SLICES)}")
    if disabled:
        desc += f", without {'+'.join(disabled)}"
    evolved = check_world(evolved)
    if evolved:
        desc += f", evolved in a changed world ({world_text(evolved)})"
    return genotype, desc, disabled, check_world({**evolved, **(world or {})})


def load_run_history(run_dir: str) -> tuple[np.ndarray, np.ndarray]:
    """``(best genotypes (R, G, 165), stats (R, G, 3))`` of a run directory, checked against each other."""
    path = os.path.join(run_dir, "best_genotypes.npy")
    if not os.path.exists(path):
        raise ConfigError(f"{run_dir} is not a run directory (no best_genotypes.npy)")
    best = load_npy(path)
    try:
        stats = load_stats(run_dir)
    except (OSError, ValueError) as e:
        raise ConfigError(f"{run_dir}: cannot read stats.csv ({e})") from None
    if best.ndim != 3 or best.shape[:2] != stats.shape[:2] or best.shape[2] != ctrnn.N_GENES:
        raise ConfigError(f"{path} does not match stats.csv ({best.shape} vs {stats.shape})")
    return best, stats


#: stats.csv's column index by name (engine.STATS_COLUMNS)
_STATS_INDEX = {name: i for i, name in enumerate(STATS_COLUMNS)}


def _stats_contrast(row: np.ndarray, who: str, weight: float) -> np.ndarray:
    """The Table 1 term of stats.csv rows (the last axis: the columns), for ``who`` ("best" or
    "mean"): evolution/engine.py's table1_bonus adds weight x min(contrast, cap) (x gate)
    to f1 + f2 - f3, so (fitness - (f1 + f2 - f3)) / weight."""
    c = _STATS_INDEX
    group = row[..., c[f"{who}_f1"]] + row[..., c[f"{who}_f2"]] - row[..., c[f"{who}_f3"]]
    return (row[..., c[who]] - group) / weight


def _best_contrast(rows: np.ndarray, cfg) -> tuple[np.ndarray, np.ndarray]:
    """The best genotype's Table 1 contrast in stats.csv rows, with its own
    gate min(1, f2 / D) undone per row (NaN where it moved nothing: no gate
    to undo), and whether it is at ``table1_cap`` (at least that much;
    float32 stats: within 1e-3; False where NaN)."""
    con = _stats_contrast(rows, "best", cfg.table1_weight)
    if cfg.table1_gate:
        gate = np.minimum(1.0, rows[..., _STATS_INDEX["best_f2"]] / cfg.table1_gate)
        con = np.where(gate > 0, con / np.where(gate > 0, gate, 1.0), np.nan)
    return con, np.nan_to_num(con, nan=-np.inf) >= cfg.table1_cap - 1e-3


def _first_sustained(above: np.ndarray, sustain: int) -> int | None:
    """The first index from which ``above`` (bools, one per generation) holds
    for ``sustain`` consecutive generations (the maximal runs of True are
    analysis/events.py's ``episodes``); None when it never does."""
    return next((s for s, e in episodes(above) if e - s + 1 >= sustain), None)


def _summarised(run_dir: str, generations: int | None):
    """``(config, every stats.csv column (R, G, C), the G to summarise)`` of a
    run directory, G checked against what it has (default: all)."""
    cfg = load_config(run_dir)
    try:
        stats = load_stats(run_dir, components=True)
    except (OSError, ValueError) as e:
        raise ConfigError(f"{run_dir}: cannot read stats.csv ({e})") from None
    have = stats.shape[1]
    at = have if generations is None else generations
    if not 1 <= at <= have:
        raise ConfigError(f"{run_dir} has {have} generations; cannot summarise the first {at}")
    return cfg, stats, at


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
    cfg, stats, at = _summarised(run_dir, generations)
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
        if cfg.table1_trials:
            con, at_cap = _best_contrast(st[g], cfg)
            best_c = None if np.isnan(con) else float(con)
            runs[-1].update(best_contrast=best_c, last_mean_contrast=float(_stats_contrast(st[-1], "mean", cfg.table1_weight)))
            if cfg.table1_cap:
                runs[-1]["best_at_cap"] = bool(at_cap)
    return {"run_dir": os.path.normpath(run_dir), "trial_set": cfg.trial_set, "algorithm": cfg.algorithm,
            "disable_sensors": list(cfg.disable_sensors), "world": dict(cfg.world), "generations": at, "generations_run": have,
            "generations_planned": cfg.generations, "moved": moved, "sustain": sustain, "table1_trials": cfg.table1_trials,
            "table1_gate": cfg.table1_gate, "table1_cap": cfg.table1_cap, "runs": runs}



def _provenance(run_dir: str, n_generations: int) -> dict:
    """Where a champion comes from: the run directory as given, its evolution
    config, how many generations it had, and the package version."""
    from jaxtransport import __version__
    cfg_path = os.path.join(run_dir, "config.json")
    evo = read_json(cfg_path).get("config") if os.path.exists(cfg_path) else None
    return {"run_dir": os.path.normpath(run_dir), "generations_run": int(n_generations), "evolution": evo,
            "jaxtransport": __version__}


def export_genotype(run_dir: str, run: int, generation: int, path: str, overwrite: bool = False) -> dict:
    """Write the best genotype of ``run_dir``'s run ``run`` at ``generation``
    to ``path`` (.json): ``genotype``, ``run``, ``generation``, its
    ``fitness`` and components, and the provenance a champion file has (so
    commands run it in the world it was evolved in, without the sensors it
    was evolved without). A genotype SOURCE for every command, and a start
    for ``evolve --init-from`` where the run kept no populations. Refuses to
    replace an existing file unless ``overwrite``."""
    if not path.endswith(".json"):
        raise ConfigError(f"{path}: a genotype file is written as .json")
    best, stats = load_run_history(run_dir)
    if not 0 <= run < best.shape[0]:
        raise ConfigError(f"{run_dir} has {best.shape[0]} run(s); it has no run {run}")
    if not 0 <= generation < best.shape[1]:
        raise ConfigError(f"{run_dir} has generations 0-{best.shape[1] - 1}; it has no generation {generation}")
    if os.path.exists(path) and not overwrite:
        raise ConfigError(f"{path} exists; pass --overwrite to replace it")
    row = stats[run, generation]
    d = {"genotype": [float(x) for x in check_genotype(best[run, generation])], "run": int(run),
         "generation": int(generation),
         "fitness": {k: float(v) for k, v in zip(STATS_COLUMNS, row) if (k == "best" or k.startswith("best_")) and np.isfinite(v)},
         "provenance": _provenance(run_dir, best.shape[1])}
    write_json(path, d)
    return d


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
    sel = champion.select(genos, cc, sim, progress, sensor_mask(disabled) if disabled else None, world)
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


def _check_same_genes(path: str, genes) -> None:
    """A controller's name never changes genes: refuse to write other genes
    over an existing controller file (a new controller gets a new name)."""
    if not os.path.exists(path):
        return
    try:
        old = np.asarray(read_json(path).get("genotype"), np.float32)
    except (OSError, ValueError, ConfigError):
        return
    if old.shape != np.shape(genes) or not np.array_equal(old, np.asarray(genes, np.float32)):
        raise ConfigError(f"{path} already ships other genes: a new controller gets a new name "
                          f"(retire the old one in CHANGELOG.md)")


def ship_champion(run_dir: str, evaluation_dir: str | None = None, path: str = PACKAGED_CHAMPION,
                  purpose: str = "") -> dict:
    """Write ``run_dir``'s champion.json, with the Fig. 2a result of
    ``evaluation_dir`` (rate per condition) when given, to ``path`` (by
    default the package's own ``data/paper.json``), which must not hold
    other genes already."""
    src = os.path.join(run_dir, "champion.json")
    if not os.path.exists(src):
        raise ConfigError(f"{run_dir} has no champion.json; run `jaxtransport champion {run_dir}` first")
    d = read_json(src)
    check_genotype(d.get("genotype"))
    if "provenance" not in d:  # a champion file from before provenance was recorded
        d["provenance"] = _provenance(run_dir, load_run_history(run_dir)[0].shape[1])
    if evaluation_dir is not None:
        d["fig2a"] = _fig2a_entry(evaluation_dir)[0]
    _check_same_genes(path, d["genotype"])
    d = {"name": os.path.splitext(os.path.basename(path))[0], "purpose": purpose, **d}
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    write_json(path, d)
    return d


def _fig2a_entry(evaluation_dir: str) -> tuple[dict, dict]:
    meta, results = load_evaluation(evaluation_dir)
    overall = grid.total(results)
    return {"source": os.path.normpath(evaluation_dir), "trials": meta.get("trials"), "steps": meta.get("steps"),
            "seed": meta.get("seed"), "conditions": {r.condition.label: r.rate for r in results},
            "successes": overall.successes, "of": overall.trials}, meta


def _behaviour_entry(behaviour_dir: str) -> tuple[dict, dict]:
    path = os.path.join(behaviour_dir, "behaviour.json") if os.path.isdir(behaviour_dir) else behaviour_dir
    d = read_json(path)
    try:  # from the per-trial lists, as reproduce and retest_genotypes read it: older files' summaries differ
        tests = {t["test"]: {k: t[k] for k in ("trials", "repositioning_mean", "first_long_side_mean",
                                               "trials_none_on_first_long_side")}
                 for t in behaviour.summarize(d["tests"])}
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{path} is not a behaviour result: {e}") from None
    return {"source": os.path.normpath(behaviour_dir), "seed": d.get("seed"), "hand": d.get("hand"),
            "tests": tests}, d


def pooled_behaviour(samples: list[dict]) -> dict:
    """Per test, the trial-weighted means of several behaviour samples
    (``ship_genotype``'s ``table1`` entries): what RESULTS.md reads Table 1
    on ("pooled over 100 trials")."""
    pooled = {}
    for name in samples[0]["tests"]:
        rows = [s["tests"][name] for s in samples if name in s["tests"]]
        n = sum(r["trials"] for r in rows)
        pooled[name] = {"trials": n,
                        "repositioning_mean": sum(r["repositioning_mean"] * r["trials"] for r in rows) / n,
                        "first_long_side_mean": sum(r["first_long_side_mean"] * r["trials"] for r in rows) / n,
                        "trials_none_on_first_long_side": sum(r["trials_none_on_first_long_side"] for r in rows)}
    return pooled


def ship_genotype(genotype_file: str, evaluation_dirs=(), behaviour_dirs=(), path: str | None = None,
                  note: str = "", purpose: str = "") -> dict:
    """Ship a genotype file of one generation's best (``retest_genotypes.py``,
    ``behaviour_screen.py``, ``export_genotype.py``: genotype, run,
    generation, provenance) to ``path`` (a controller file that holds no
    other genes yet) with what it was re-tested on: each
    evaluation as a Fig. 2a sample (``fig2a`` the first, ``fig2a_samples``
    all), each behaviour result as a Table 1 / Fig. 2b sample (``table1``,
    with the samples pooled per test). Every sample must be of this genotype
    (the digest of its genes, ``genotype_sha256``; for results written
    before 0.8.23, the path of this file) and in the world the genotype was
    evolved in, with its sensors (a check, so that a result of another
    genotype, of the model's world or of an ablation is never shipped as
    its own)."""
    genes, d = read_genotype_file(genotype_file)
    check_genotype(genes)
    missing = [k for k in ("run", "generation", "provenance") if k not in d]
    if not genotype_file.endswith(".json") or missing:
        raise ConfigError(f"{genotype_file}: a genotype to ship needs a .json with run, generation and provenance "
                          f"(missing: {', '.join(missing) or 'all'}); `python scripts/research/export_genotype.py` writes one")
    disabled, world = _evolved_in(d)
    me, digest = os.path.abspath(genotype_file), genotype_digest(genes)

    def check(meta: dict, where: str):
        # by the genes' digest (results from 0.8.23 on: the file may have moved), else by the path
        src, theirs = meta.get("source"), meta.get("genotype_sha256")
        if theirs is not None and theirs != digest:
            raise ConfigError(f"{where} is a result of another genotype ({src}), not of {genotype_file}")
        if theirs is None and (src is None or os.path.abspath(src) != me):
            raise ConfigError(f"{where} is a result of {src}, not of {genotype_file}")
        if dict(meta.get("world") or {}) != world:
            raise ConfigError(f"{where} ran in the world {meta.get('world') or {}}, not in the one "
                              f"{genotype_file} was evolved in ({world or 'the model'})")
        if tuple(meta.get("disable_sensors") or ()) != disabled:
            ran = ", ".join(meta.get("disable_sensors") or ()) or "none"
            evolved = ", ".join(disabled) or "none"
            raise ConfigError(f"{where} ran with its sensors disabled: {ran}, not as {genotype_file} was evolved "
                              f"({evolved}): an ablation's result")

    def samples(dirs, read) -> list[dict]:
        entries = []
        for where in dirs:
            entry, meta = read(where)
            check(meta, where)
            # the sample's own record of its genes (None for results before 0.8.23, matched by the path)
            entries.append({**entry, "genotype_sha256": meta.get("genotype_sha256")})
        return entries

    if path is None:
        raise ConfigError("ship_genotype needs the path of the controller file to write")
    _check_same_genes(path, np.asarray(genes, np.float32))
    out = {"name": os.path.splitext(os.path.basename(path))[0], "purpose": purpose}
    out.update({k: v for k, v in d.items() if k != "genotype"})
    out["genotype"] = [float(x) for x in np.asarray(genes, np.float32)]
    out["genotype_sha256"] = digest  # read_genotype_file checks the genes against it
    out["note"] = note
    if evaluation_dirs:
        fig2a = samples(evaluation_dirs, _fig2a_entry)
        out["fig2a"], out["fig2a_samples"] = fig2a[0], fig2a
    if behaviour_dirs:
        tests = samples(behaviour_dirs, _behaviour_entry)
        out["table1"] = {"samples": tests, "pooled": pooled_behaviour(tests)}
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    write_json(path, out)
    return out




# --- evaluation results ---------------------------------------------------------------


def write_evaluation(out_dir: str, results: list[ConditionResult], meta: dict) -> list[str]:
    """evaluation.json, evaluation.csv, fig2a.png, (events recorded)
    outcomes.png and (more than one group size) scalability.png in
    ``out_dir``. Returns the file names."""
    from jaxtransport.viz import plots

    rows = [r.as_dict() for r in results]
    write_json(os.path.join(out_dir, "evaluation.json"), {**meta, "conditions": rows})
    header = list(rows[0].keys())
    write_csv(os.path.join(out_dir, "evaluation.csv"), header, [[("" if r[h] is None else r[h]) for h in header]
                                                                 for r in rows])
    names = ["evaluation.json", "evaluation.csv", "fig2a.png"]
    plots.fig2a(results, os.path.join(out_dir, "fig2a.png"), title=meta.get("title", ""))
    if plots.has_outcomes(results):
        plots.outcomes(results, os.path.join(out_dir, "outcomes.png"))
        names.append("outcomes.png")
    if len({r.condition.n_robots for r in results}) > 1:
        radius = float(default_params().robot_radius)
        plots.scalability(results, os.path.join(out_dir, "scalability.png"), radius=radius)
        names.append("scalability.png")
    return names


def load_evaluation(path: str) -> tuple[dict, list[ConditionResult]]:
    """Load an evaluation.json (or the directory holding it) back."""
    if os.path.isdir(path):
        path = os.path.join(path, "evaluation.json")
    d = read_json(path)
    try:
        results = [ConditionResult.from_dict(c) for c in d["conditions"]]
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{path} is not an evaluation result: {e}") from None
    return d, results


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
    cfg, stats, at = _summarised(run_dir, generations)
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
            if cfg.table1_trials:
                con, at_cap = _best_contrast(x, cfg)
                row["best_contrast"] = mean(con)
                if cfg.table1_cap:
                    row["best_at_cap"] = float(np.mean(at_cap))
            blocks.append(row)
        runs.append({"run": r, "blocks": blocks})
    return {"run_dir": os.path.normpath(run_dir), "block": block, "start": start, "generations": at,
            "table1_trials": cfg.table1_trials, "table1_weight": cfg.table1_weight, "table1_gate": cfg.table1_gate,
            "table1_cap": cfg.table1_cap, "runs": runs}
