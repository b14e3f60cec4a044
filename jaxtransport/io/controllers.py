"""The controllers shipped with the package (``jaxtransport/data/NAME.json``,
the SOURCE ``packaged:NAME``) and their cards: what each is for, the world and
named deviations it was evolved with, how it was selected, its figures."""

from __future__ import annotations

import os

from jaxtransport.config import ConfigError, world_text
from jaxtransport.ctrnn import check_genotype
from jaxtransport.files import check_stated_digest, read_json


_DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")


def _shipped_files(data_dir: str = _DATA) -> dict:
    """``{NAME: path}`` of the controller files in ``data_dir``, ``paper``
    first, then by name."""
    names = sorted(os.path.splitext(f)[0] for f in os.listdir(data_dir) if f.endswith(".json")) \
        if os.path.isdir(data_dir) else []
    names.sort(key=lambda n: n != "paper")
    return {n: os.path.join(data_dir, f"{n}.json") for n in names}


#: the controllers shipped with the package (every ``jaxtransport/data/NAME.json``),
#: by the name a SOURCE gives as ``packaged:NAME``: genotype, provenance (run
#: directory, run, generation, evolution config, package version), its
#: scores and a card (``jaxtransport champion --info NAME``). A name never
#: changes genes, with one exception: ``paper`` is the champion of the
#: paper's protocol, and when a larger campaign of that protocol replaces
#: it, the genes it held stay shipped under another name (``was`` in that
#: file; ``ship_controller.py --retire-as``, a CHANGELOG line).
#: "paper" (the default SOURCE) is the champion of the paper's own protocol
#: in the model's world; "best" the genotype that meets Fig. 2a, Fig. 2b and
#: Table 1 together, evolved with named deviations (commands run it in the
#: world it was evolved in).
PACKAGED_CHAMPIONS = _shipped_files()
PACKAGED_CHAMPIONS.setdefault("paper", os.path.join(_DATA, "paper.json"))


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
    check_stated_digest(d, check_genotype(d.get("genotype"), _controller_of(d).n_genes),
                        f"the packaged controller {name!r}")
    return d


#: EvoConfig fields that are named deviations from the paper's protocol when
#: they differ from the paper preset (a controller's card lists them)
_DEVIATION_FIELDS = ("trials", "trial_set", "group_sizes", "paper_trials", "paper_groups", "init_from", "world",
                     "fitness_worst", "fitness_mean_share", "migrate_every", "table1_trials", "table1_weight",
                     "table1_gate", "table1_cap", "disable_sensors", "algorithm", "controller", "hidden")


def evolution_deviations(evo: dict) -> list[str]:
    """The named deviations of an evolution config (config.json's ``config``
    or a provenance's ``evolution``, of any version) from the paper's
    protocol, one ``NAME = VALUE`` line each in the flat names
    (:meth:`EvoConfig.flat`; fields a run of that version did not record
    are taken as the paper's)."""
    from jaxtransport.evolution.engine import PRESETS, EvoConfig

    got, ref = EvoConfig.from_json(evo).flat(), PRESETS["paper"].flat()
    out = []
    for k in _DEVIATION_FIELDS:
        if got[k] == ref[k] or (k == "world" and not got[k]):
            continue
        v = world_text(got[k]) if k == "world" else got[k]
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
    was = d.get("was")
    if was:
        lines.append(f"  was:        packaged:{was.get('name')} until {was.get('until')}, replaced by "
                     f"{was.get('replaced_by')}")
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


def _controller_of(d: dict):
    """The controller a genotype file's genes are for: its own ``controller``
    and ``hidden`` entries, else its provenance's evolution config, else the
    paper's CTRNN (files from before 0.10 are all CTRNN genotypes)."""
    from jaxtransport import policies

    evo = (d.get("provenance") or {}).get("evolution") or {}
    name = d.get("controller") or evo.get("controller") or "ctrnn"
    hidden = d.get("hidden", evo.get("hidden"))
    return policies.controller(name, hidden)


def _world_dict(world, where: str) -> dict:
    if world is not None and not isinstance(world, dict):
        raise ConfigError(f"the world recorded in {where} is not a NAME: VALUE mapping: {world!r}")
    return dict(world or {})

