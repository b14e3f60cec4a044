"""Where genotypes come from: a SOURCE (a run directory and its champion,
``RUN_DIR#R@G``, a genotype file, ``packaged:NAME``) for evaluation, and the
starting populations of an evolution (``init_from``: run directories, kept
populations, genotype files)."""

from __future__ import annotations

import os
import re

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import ctrnn
from jaxtransport.config import ConfigError, world_text
from jaxtransport.ctrnn import check_genotype
from jaxtransport.evolution import engine, ga, strategy
from jaxtransport.evolution.engine import EvoConfig, STATS_COLUMNS
from jaxtransport.files import read_genotype_file, read_json, write_json
from jaxtransport.io.controllers import _controller_of, _evolved_in, _world_dict, describe_champion, is_selected, packaged_champion, packaged_name
from jaxtransport.io.rundir import load_checkpoint, load_config, load_kept, load_stats, read_best
from jaxtransport.sensors import SENSOR_SLICES


def split_source(source: str) -> tuple[str, int | None, int | None]:
    """``"DIR#R@G"`` -> (DIR, R, G): run R of DIR (None: every run r of this
    evolution takes DIR's run r), at generation G (None: its last
    checkpoint); ``#R`` and ``@G`` are optional."""
    d, at, g = source.rpartition("@")
    if not at:
        d, gen = source, None
    elif not g.isdigit():
        raise ConfigError(f"--init-from: {source!r}: after '@' comes a generation number")
    else:
        gen = int(g)
    base, hashed, r = d.rpartition("#")
    if not hashed:
        return d, None, gen
    if not r.isdigit():
        raise ConfigError(f"--init-from: {source!r}: after '#' comes a run number")
    return base, int(r), gen


def init_sources(init_from: str) -> list[str]:
    """The sources of ``init_from``: one run directory, or several separated
    by commas (a pooled start, or islands), each normalised ("a/" is "a"),
    each with its "#R" (one run of it) and "@G" (the populations kept at
    generation G) if it has them."""
    out = []
    for s in init_from.split(","):
        if s.strip():
            d, r, g = split_source(s.strip())
            out.append(os.path.normpath(d) + ("" if r is None else f"#{r}") + ("" if g is None else f"@{g}"))
    return out


def pool_shares(population: int, k: int) -> list[int]:
    """Rows of a pooled start taken from each of k populations: P/k each, the
    first P % k one more."""
    return [population // k + (i < population % k) for i in range(k)]


#: what ends a genotype file's name for ``init_from`` (the genotype sources
#: of ``results.load_genotype``: 165 genes, or K x 165, as .npy; a .json with
#: a "genotype" list, e.g. a champion.json or scripts/research/export_genotype.py's)
GENOTYPE_FILES = (".npy", ".json")


def is_genotype_file(source: str) -> bool:
    """Whether an ``init_from`` source names a genotype file, not a run directory."""
    return source.endswith(GENOTYPE_FILES) and not os.path.isdir(source)


#: stream of the mutation keys of a seeded start (apart from the runs' own keys)
_SEED_STREAM = 0x5EED


def read_genotypes(path: str, genes: int = ctrnn.N_GENES) -> tuple[np.ndarray, int]:
    """``(genotypes (K, G), generations done)`` of a genotype file of
    ``genes`` G genes each (the paper's CTRNN: 165): a .npy of one genotype
    or K of them, or a .json with a ``genotype`` list (or ``genotypes``, K
    lists) and, where it has one, the ``generation`` it was the best of (the
    generations done are that plus one; else 0)."""
    g, fields = read_genotype_file(path)
    gen = fields.get("generation")
    done = int(gen) + 1 if isinstance(gen, int) and gen >= 0 else 0
    g = g[None] if g.ndim == 1 else g
    if g.ndim != 2 or g.shape[0] < 1:
        raise ConfigError(f"{path}: expected {genes} genes or K x {genes}, got shape {g.shape}")
    for row in g:
        ctrnn.check_genotype(row, genes)
    return g, done


def seeded_populations(cfg: EvoConfig, path: str) -> tuple[np.ndarray, int]:
    """The populations (R, P, 165) a genotype file seeds, and the generations
    it had done: every run begins with the file's K genotypes unchanged (rows
    0..K-1, so its best is kept until a child beats it) and P - K mutants of
    them in turn (row i mutates genotype i mod K with the GA's
    ``mutation_rate`` and ``mutation_sigma``), each run's from its own key
    (``cfg.seed``): a lineage continued from one genotype, where the source
    kept no populations."""
    try:
        g, done = read_genotypes(path, cfg.n_genes)
    except ConfigError as e:
        raise ConfigError(f"--init-from: {e}") from None
    if g.shape[0] > cfg.population:
        raise ConfigError(f"--init-from: {path} holds {g.shape[0]} genotypes, more than the "
                          f"{cfg.population} of a population")
    parents = jnp.asarray(g[np.arange(cfg.population - g.shape[0]) % g.shape[0]])
    pops = []
    for r in range(cfg.runs):
        key = jax.random.fold_in(engine.run_key(cfg.seed, r), _SEED_STREAM)
        children = ga.mutate(key, parents, cfg.mutation_rate, cfg.mutation_sigma)
        pops.append(np.concatenate([g, np.asarray(children, np.float32)], 0))
    return np.stack(pops), done


def initial_populations(cfg: EvoConfig) -> tuple[np.ndarray, int]:
    """The populations (R, P, 165) that ``cfg.hooks.init_from`` holds and the most
    generations any of its sources had done.

    One directory: the last checkpoint of its first ``cfg.runs`` runs
    (``DIR@G``: the populations it kept at generation G, which is then the
    generations it had done; ``DIR#R``: its run R for every run). Several
    (``A,B,C``): run r starts from run r of every directory (or the run
    ``#R`` names), pooled: the first P/k rows of each of the k populations
    (the first holding one more while P is not a multiple of k), in the
    order given. The rows of a saved GA population begin with its elites,
    best first (``ga.next_generation``), so each lineage brings its elites
    and then its newest children. With ``cfg.init_islands``: one source per
    run, run r starting from the whole population of the r-th (each naming
    its run, ``DIR#R``, unless its directory holds one run). A genotype
    file (.npy or .json) instead: :func:`seeded_populations`."""
    srcs = init_sources(cfg.hooks.init_from)
    islands = cfg.hooks.init_islands
    files = [s for s in srcs if is_genotype_file(s)]
    if files:
        if len(srcs) > 1 or islands:
            raise ConfigError(f"--init-from: a genotype file ({files[0]}) starts every run alone; "
                              "it pools with no other source")
        return seeded_populations(cfg, files[0])
    if not srcs:
        raise ConfigError(f"--init-from: no run directory in {cfg.hooks.init_from!r}")
    if len(set(srcs)) != len(srcs):
        raise ConfigError(f"--init-from: a run directory is named twice in {cfg.hooks.init_from}")
    if islands and len(srcs) != cfg.runs:
        raise ConfigError(f"--init-islands: {len(srcs)} source(s) for {cfg.runs} runs; name one per run")
    if not islands and len(srcs) > cfg.population:
        raise ConfigError(f"--init-from: {len(srcs)} run directories to pool into {cfg.population} genotypes")
    pops, done = [], 0
    for src in srcs:
        src, run, at = split_source(src)
        try:
            src_cfg = load_config(src)
        except ConfigError as e:
            raise ConfigError(f"--init-from: {e}") from None
        if not strategy.get(src_cfg.algorithm).has_population:
            raise ConfigError(f"--init-from: {src} is a run of {src_cfg.algorithm}, not of the GA")
        if src_cfg.policy() is not cfg.policy():
            raise ConfigError(f"--init-from: {src} evolved the controller {src_cfg.policy().name}, this run "
                              f"{cfg.policy().name}")
        if src_cfg.population != cfg.population:
            raise ConfigError(f"--init-from: {src} has {src_cfg.population} genotypes per run, this run "
                              f"{cfg.population}")
        if run is not None and run >= src_cfg.runs:
            raise ConfigError(f"--init-from: {src} has {src_cfg.runs} run(s); it has no run {run}")
        if islands and run is None:
            if src_cfg.runs > 1:
                raise ConfigError(f"--init-islands: name the run of {src} (it has {src_cfg.runs}): "
                                  f"{src}#0 to {src}#{src_cfg.runs - 1}")
            run = 0
        if run is None and src_cfg.runs < cfg.runs:
            raise ConfigError(f"--init-from: {src} has {src_cfg.runs} run(s), fewer than the {cfg.runs} asked for")
        if at is None:
            st = load_checkpoint(src, src_cfg)
            state, src_done = st.state, st.done
        else:
            state, src_done = load_kept(src, src_cfg, at), at
        state = np.asarray(state, np.float32)
        if islands:
            pops.append(state[run][None])
        else:
            pops.append(state[: cfg.runs] if run is None else np.repeat(state[run][None], cfg.runs, 0))
        done = max(done, src_done)
    if islands:
        return np.concatenate(pops, 0), done
    shares = pool_shares(cfg.population, len(pops))
    return np.concatenate([p[:, :n] for p, n in zip(pops, shares)], 1), done


#: ``RUN_DIR#R@G``: the best genotype of run R in generation G of a run directory
_RUN_GENERATION = re.compile(r"^(.+)#(\d+)@(\d+)$")


def _from_file(genes, desc: str, d: dict):
    """A genotype source's tuple from a file's genes and fields (its controller checked)."""
    policy = _controller_of(d)
    return (check_genotype(genes, policy.n_genes), desc, *_evolved_in(d), policy)


def _read_source(source: str | None) -> tuple[np.ndarray, str, tuple[str, ...], dict, object]:
    """``(genotype, description, sensors it was evolved without, world it was
    evolved in, controller)`` of any genotype source (see
    :func:`load_genotype`); each file is read once."""
    name = packaged_name(source)
    if name is not None:
        d = packaged_champion(name)
        kind = "champion" if is_selected(d) else "genotype"  # best: re-tested, not selected
        where = f"the packaged {kind}" + ("" if name == "paper" else f" {name!r}")
        return _from_file(d["genotype"], describe_champion(d, where), d)
    m = _RUN_GENERATION.match(source)
    if m and not os.path.exists(source):
        run_dir, r, g = m.group(1), int(m.group(2)), int(m.group(3))
        best, stats = load_run_history(run_dir)
        if not (0 <= r < best.shape[0] and 0 <= g < best.shape[1]):
            raise ConfigError(f"{source}: {run_dir} has runs 0-{best.shape[0] - 1} and generations "
                              f"0-{best.shape[1] - 1}")
        policy = run_policy(run_dir)
        return check_genotype(best[r, g], policy.n_genes), (f"best genotype of {run_dir} run {r}, generation {g} "
                                                            f"(fitness {stats[r, g, 0]:.3f})"), \
            run_disabled_sensors(run_dir), run_world(run_dir), policy
    if os.path.isdir(source):
        champ = os.path.join(source, "champion.json")
        if os.path.exists(champ):
            d = read_json(champ)
            return _from_file(d["genotype"], describe_champion(d, source), d)
        best, stats = load_run_history(source)
        r = int(np.argmax(stats[:, -1, 0]))
        g = best.shape[1] - 1
        policy = run_policy(source)
        return check_genotype(best[r, g], policy.n_genes), (f"best genotype of {source} run {r}, generation {g} "
                                                            f"(fitness {stats[r, g, 0]:.3f}; no champion "
                                                            "selected)"), \
            run_disabled_sensors(source), run_world(source), policy
    if not os.path.exists(source):
        raise ConfigError(f"{source} does not exist")
    if source.endswith((".json", ".npy")):
        genes, d = read_genotype_file(source)
        return _from_file(genes, source, d)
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
    genotype, desc, _, _, _ = _read_source(source)
    return genotype, desc


def _run_config(run_dir: str) -> dict:
    path = os.path.join(run_dir, "config.json")
    return read_json(path).get("config", {}) if os.path.exists(path) else {}


def run_disabled_sensors(run_dir: str) -> tuple[str, ...]:
    """The sensors a run directory's evolution ran without (its config.json)."""
    return tuple(_run_config(run_dir).get("disable_sensors", ()))


def run_policy(run_dir: str):
    """The controller a run directory evolved (its config.json; the paper's
    CTRNN for runs from before 0.10)."""
    cfg = _run_config(run_dir)
    from jaxtransport import policies

    return policies.controller(cfg.get("controller") or "ctrnn", cfg.get("hidden"))


def run_world(run_dir: str) -> dict:
    """The world a run directory's evolution ran in (its config.json's
    ``world``: the SimParams fields changed from the calibrated model; {}
    for the calibrated model and for runs from before 0.8.3)."""
    return _world_dict(_run_config(run_dir).get("world"), os.path.join(run_dir, "config.json"))


def load_controller(source: str | None = None, disable: tuple[str, ...] = (),
                    world: dict | None = None) -> tuple[np.ndarray, str, tuple, dict, object]:
    """:func:`load_genotype`, the sensors the genotype was evolved without
    (from a champion's ``disable_sensors``, its provenance, or the run's
    config) together with ``disable``, the world it was evolved in
    (likewise) changed further by ``world``, and the controller (a
    :class:`jaxtransport.policies.Policy`) its genes are for: ``(genotype,
    description, disabled sensors, world, policy)``. Evaluate an ablated controller with the same
    inputs zeroed, or it reads inputs it never saw in evolution; one evolved
    in a changed world in that world, unless ``world`` says otherwise."""
    from jaxtransport.analysis.grid import check_world

    genotype, desc, found, evolved, policy = _read_source(source)
    disabled = tuple(sorted(set(found) | set(disable)))
    for name in disabled:
        if name not in SENSOR_SLICES:
            raise ConfigError(f"unknown sensor {name!r}; choose from {', '.join(SENSOR_SLICES)}")
    if disabled:
        desc += f", without {'+'.join(disabled)}"
    evolved = check_world(evolved)
    if evolved:
        desc += f", evolved in a changed world ({world_text(evolved)})"
    if policy.name != "ctrnn":
        desc += f", controller {policy.name}"
    return genotype, desc, disabled, check_world({**evolved, **(world or {})}), policy


def load_run_history(run_dir: str) -> tuple[np.ndarray, np.ndarray]:
    """``(best genotypes (R, G, genes), stats (R, G, 3))`` of a run directory, checked against each other
    and against its controller's gene count."""
    best = read_best(run_dir)  # a ConfigError naming the directory when it holds none
    try:
        stats = load_stats(run_dir)
    except (OSError, ValueError) as e:
        raise ConfigError(f"{run_dir}: cannot read stats.csv ({e})") from None
    if best.shape[:2] != stats.shape[:2] or best.shape[2] != run_policy(run_dir).n_genes:
        raise ConfigError(f"the best genotypes of {run_dir} do not match stats.csv ({best.shape} vs {stats.shape})")
    return best, stats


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
    policy = run_policy(run_dir)
    d = {"genotype": [float(x) for x in check_genotype(best[run, generation], policy.n_genes)], "run": int(run),
         "generation": int(generation),
         "fitness": {k: float(v) for k, v in zip(STATS_COLUMNS, row) if (k == "best" or k.startswith("best_")) and np.isfinite(v)},
         "provenance": _provenance(run_dir, best.shape[1])}
    write_json(path, d)
    return d

