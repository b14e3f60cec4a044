"""Ship a run's champion, or one re-tested genotype, as a controller of the
package (a maintainer's tool; about a second).

Copies RUN_DIR/champion.json (genotype, run, generation, selection score and
provenance: the run directory, its evolution config, the package version) to
``jaxtransport/data/NAME.json`` (``--name``, default ``paper``), adding the
Fig. 2a success rate per condition when --evaluation names an evaluation of
it. ``jaxtransport evaluate packaged:NAME`` then runs it on a fresh install
and ``jaxtransport champion --info NAME`` prints its card.

A name never changes genes: writing other genes over an existing controller
file is refused (exit 2); a new controller gets a new name, and the old one
is kept or retired in CHANGELOG.md. The one exception is ``paper``, the
champion of the paper's protocol: a larger campaign of that protocol
replaces it with ``--retire-as OLD``, which first keeps the genes it held as
``jaxtransport/data/OLD.json`` (its card says what it was and until which
version), then writes the new champion:

    python scripts/research/ship_controller.py results/paper-20-runs --name paper --retire-as paper-2-runs \\
        --evaluation results/paper-20-runs/evaluation --purpose "what it is for"

    jaxtransport champion results/paper-r2-s0 --generations 1000-3000
    jaxtransport evaluate results/paper-r2-s0 --trials 100
    python scripts/research/ship_controller.py results/paper-r2-s0 --evaluation results/paper-r2-s0/evaluation \\
        --name NEW --purpose "what it is for"

``--genotype FILE`` ships one generation's best instead (a genotype .json
that ``retest_genotypes.py`` or ``export_genotype.py`` wrote) with every
Fig. 2a sample (--evaluation, repeated) and every Table 1 / Fig. 2b sample
(--behaviour, repeated) it was re-tested on, pooled per test; each must be a
result of that genotype (matched by the digest of its genes, older results by
the path of the file), in the world it was evolved in. The shipped file
states the digest of its genes and each sample's record of it
(``genotype_sha256``); loading it checks its genes against it:

    S=results/RUN/behaviour-screen-205-500
    python scripts/research/ship_controller.py --genotype $S/genotype-r1-g315.json --name NEW \\
        --evaluation $S/r1-g315-evaluation --evaluation $S/r1-g315-evaluation-seed1 \\
        --behaviour $S/r1-g315-seed1 --behaviour $S/r1-g315-seed2
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from jaxtransport.analysis import behaviour, grid
from jaxtransport.config import ConfigError
from jaxtransport.ctrnn import check_genotype
from jaxtransport.files import genotype_digest, read_genotype_file, read_json, write_json
from jaxtransport.io.controllers import PACKAGED_CHAMPION, PACKAGED_CHAMPIONS, _evolved_in, is_selected
from jaxtransport.io.evaluation import load_evaluation
from jaxtransport.io.sources import _provenance, load_run_history


def _same_genes(old, genes) -> bool:
    return old.shape == np.shape(genes) and np.array_equal(old, np.asarray(genes, np.float32))


def _check_same_genes(path: str, genes) -> None:
    """A controller's name never changes genes: refuse to write other genes
    over an existing controller file (a new controller gets a new name)."""
    if not os.path.exists(path):
        return
    try:
        old = np.asarray(read_json(path).get("genotype"), np.float32)
    except (OSError, ValueError, ConfigError):
        return
    if not _same_genes(old, genes):
        raise ConfigError(f"{path} already ships other genes: a new controller gets a new name "
                          f"(retire the old one in CHANGELOG.md)")


def retire(path: str, as_name: str, genes, replaced_by: str) -> str:
    """Keep the controller file ``path`` (which holds genes other than
    ``genes``) under the name ``as_name`` beside it, with ``was`` (its old
    name, the version until which it shipped under it, what replaced it), so
    that ``path`` can take ``genes``. Returns the new file's path. Refused
    when ``path`` holds no other genes (nothing to retire) or ``as_name``
    already ships other genes; after a crash between the two writes the
    same command completes it."""
    from jaxtransport import __version__

    new_path = os.path.join(os.path.dirname(path), f"{as_name}.json")
    if os.path.abspath(new_path) == os.path.abspath(path):
        raise ConfigError(f"--retire-as names the controller being replaced ({as_name})")
    if not os.path.exists(path):
        raise ConfigError(f"{path} does not exist: there is nothing to retire")
    d = read_json(path)
    old = np.asarray(d.get("genotype"), np.float32)
    if _same_genes(old, genes):
        raise ConfigError(f"{path} already ships these genes: there is nothing to retire")
    _check_same_genes(new_path, old)
    name = os.path.splitext(os.path.basename(path))[0]
    write_json(new_path, {**d, "name": as_name,
                          "was": {"name": name, "until": __version__, "replaced_by": replaced_by}})
    return new_path


def _make_room(path: str, genes, retire_as: str | None, new: dict) -> str | None:
    """Before ``new`` (a controller dict with ``genes``) is written to
    ``path``: with ``retire_as``, keep the genes ``path`` holds under that
    name (:func:`retire`; returns the kept file's path), else refuse other
    genes over it (returns None). Called after every other check, so a
    refused ship retires nothing."""
    genes = np.asarray(genes, np.float32)
    if not retire_as:
        _check_same_genes(path, genes)
        return None
    prov = new.get("provenance") or {}
    return retire(path, retire_as, genes,
                  f"run {new.get('run')}, generation {new.get('generation')} of {prov.get('run_dir')}")


def ship_champion(run_dir: str, evaluation_dir: str | None = None, path: str = PACKAGED_CHAMPION,
                  purpose: str = "", retire_as: str | None = None) -> dict:
    """Write ``run_dir``'s champion.json, with the Fig. 2a result of
    ``evaluation_dir`` (rate per condition) when given, to ``path`` (by
    default the package's own ``data/paper.json``), which must not hold
    other genes already, unless ``retire_as`` names where to keep them
    (:func:`retire`)."""
    src = os.path.join(run_dir, "champion.json")
    if not os.path.exists(src):
        raise ConfigError(f"{run_dir} has no champion.json; run `jaxtransport champion {run_dir}` first")
    d = read_json(src)
    check_genotype(d.get("genotype"))
    if "provenance" not in d:  # a champion file from before provenance was recorded
        d["provenance"] = _provenance(run_dir, load_run_history(run_dir)[0].shape[1])
    if evaluation_dir is not None:
        d["fig2a"] = _fig2a_entry(evaluation_dir)[0]
    retired = _make_room(path, d["genotype"], retire_as, d)
    d = {"name": os.path.splitext(os.path.basename(path))[0], "purpose": purpose, **d}
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    write_json(path, d)
    return {**d, "retired": retired} if retired else d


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
                  note: str = "", purpose: str = "", retire_as: str | None = None) -> dict:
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
    retired = _make_room(path, genes, retire_as, d)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    write_json(path, out)
    return {**out, "retired": retired} if retired else out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", nargs="?", default=None,
                   help="run directory with a champion.json (`jaxtransport champion RUN_DIR`)")
    p.add_argument("--genotype", default=None, metavar="FILE",
                   help="ship this genotype .json (run, generation, provenance) instead of a run's champion")
    p.add_argument("--evaluation", action="append", default=[],
                   help="evaluation directory of it (Fig. 2a rates); with --genotype repeatable, one per sample")
    p.add_argument("--behaviour", action="append", default=[],
                   help="with --genotype: a `jaxtransport behaviour` directory of it (Table 1 / Fig. 2b); repeatable")
    p.add_argument("--note", default="", help="with --genotype: why it is shipped (kept in the file)")
    p.add_argument("--name", default="paper",
                   help="the controller's name: jaxtransport/data/NAME.json, SOURCE packaged:NAME (shipped now: "
                        f"{', '.join(PACKAGED_CHAMPIONS)}; an existing name must keep its genes)")
    p.add_argument("--purpose", default="", help="what the controller is for (the first line of its card)")
    p.add_argument("--retire-as", default=None, metavar="OLD",
                   help="with --name paper: first keep the genes paper holds as OLD (a new name; its card says "
                        "what it was), then replace paper: a larger campaign of the paper's protocol")
    p.add_argument("--out", default=None, help="where to write (default: the package's file for --name)")
    a = p.parse_args(argv)
    if (a.run_dir is None) == (a.genotype is None):
        p.error("name either RUN_DIR or --genotype FILE")
    if a.run_dir is not None and (len(a.evaluation) > 1 or a.behaviour or a.note):
        p.error("a run's champion takes one --evaluation and no --behaviour or --note (those are for --genotype)")
    if not a.name.replace("-", "").replace("_", "").isalnum():
        p.error(f"--name must be a plain name (letters, digits, - and _), got {a.name!r}")
    a.out = a.out or PACKAGED_CHAMPIONS.get(a.name, os.path.join(os.path.dirname(PACKAGED_CHAMPION), f"{a.name}.json"))
    name = os.path.splitext(os.path.basename(a.out))[0]  # the name the file ships under
    if a.retire_as is not None and name != "paper":
        p.error(f"--retire-as replaces only `paper` (the champion of the paper's protocol); {name} keeps its genes")
    if a.retire_as is not None and not a.retire_as.replace("-", "").replace("_", "").isalnum():
        p.error(f"--retire-as must be a plain name (letters, digits, - and _), got {a.retire_as!r}")
    try:
        if a.genotype:
            d = ship_genotype(a.genotype, a.evaluation, a.behaviour, a.out, a.note, a.purpose, a.retire_as)
        else:
            d = ship_champion(a.run_dir, a.evaluation[0] if a.evaluation else None, a.out, a.purpose, a.retire_as)
    except ConfigError as e:
        print(f"ship_controller: error: {e}", file=sys.stderr)
        return 2
    fig = d.get("fig2a_samples") or ([d["fig2a"]] if d.get("fig2a") else [])
    extra = (", Fig. 2a " + " / ".join(f"{f['successes']}" for f in fig) + f" of {fig[0]['of']} successful trials"
             if fig else "")
    what = f"selection score {d['score']:.3f}" if is_selected(d) else "re-tested"
    if "table1" in d:
        pooled = d["table1"]["pooled"]
        if "static" in pooled and "non-static" in pooled:
            extra += (f", first long face static {pooled['static']['first_long_side_mean']:.2f} / non-static "
                      f"{pooled['non-static']['first_long_side_mean']:.2f} over {pooled['static']['trials']} trials")
    print(f"shipped run {d['run']}, generation {d['generation']} of {d['provenance']['run_dir']} "
          f"({what}{extra}) -> {os.path.relpath(a.out)}")
    if d.get("retired"):
        print(f"the genes {name} held before are kept as {os.path.relpath(d['retired'])} (say so in CHANGELOG.md)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
