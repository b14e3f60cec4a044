"""Which lineage wins when an evolution starts from pooled populations
(``jaxtransport evolve --init-from A,B,C``).

Every genotype is attributed to the lineage (source run directory) of its
nearest row of the run's ``init_populations.npy`` (Euclidean distance over the
165 genes): the best genotype of every generation (``best_genotypes-runKK.npy``), the
last checkpointed population and, with ``--champion``, a selected champion.
Mutation moves a descendant away from its ancestor but, on average, no closer
to another lineage, so the nearest lineage stays the ancestor's; uniform
crossover between lineages makes hybrids, so a genotype whose two nearest
lineages are within ``--margin`` (ratio of the distances) is counted as
"mixed": a hybrid, or a descendant that has drifted (after some hundreds of
generations) about as far from its ancestors as from the other lineages;
the distances in lineage.csv tell the two apart (a hybrid comes closer to a
second lineage, drift only moves away from its own).

Writes lineage.csv (run, generation, lineage of the best genotype, its distance
to each lineage), lineage.json (the shares of the last population and the
champion's lineage) and lineage.png, and prints a summary.

    python scripts/research/lineage.py results/mixed46-mu035-pooled --champion results/mixed46-mu035-pooled/at-400 \\
        --out results/mixed46-mu035-pooled/lineage
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from jaxtransport.config import ConfigError
from jaxtransport.io.rundir import load_checkpoint, load_config, read_best
from jaxtransport.io.sources import init_sources, pool_shares
from jaxtransport.files import atomic_write, read_json, write_csv
from jaxtransport.viz import plots


def lineage_distances(genotypes: np.ndarray, init: np.ndarray, shares: list[int]) -> np.ndarray:
    """(..., k): the distance of every genotype (..., 165) to the nearest row
    of each of the k lineages of ``init`` (P, 165), whose rows come in blocks
    of ``shares`` (the order of ``--init-from``)."""
    d = np.linalg.norm(genotypes[..., None, :] - init, axis=-1)  # (..., P)
    edges = np.cumsum([0] + list(shares))
    return np.stack([d[..., a:b].min(-1) for a, b in zip(edges[:-1], edges[1:])], -1)


def attribute(dist: np.ndarray, margin: float) -> np.ndarray:
    """Lineage index of every genotype from its distances (..., k); -1
    (mixed) where the second nearest lineage is within ``margin`` x the
    nearest."""
    order = np.sort(dist, -1)
    lin = dist.argmin(-1)
    if dist.shape[-1] > 1:
        lin = np.where(order[..., 1] < margin * np.maximum(order[..., 0], 1e-12), -1, lin)
    return lin


def _names(sources: list[str]) -> list[str]:
    return [os.path.basename(s.rstrip("/")) for s in sources]


def _plot(path: str, lin: np.ndarray, dist: np.ndarray, names: list[str], title: str) -> None:
    plt = plots.pyplot()
    runs, gens = lin.shape
    fig, axes = plt.subplots(runs, 2, figsize=(11.0, 2.6 * runs), squeeze=False)
    g = np.arange(gens)
    for r in range(runs):
        ax = axes[r, 0]
        for i, n in enumerate(names):
            sel = lin[r] == i
            ax.scatter(g[sel], np.full(sel.sum(), i), s=6, color=f"C{i}", label=n)
        sel = lin[r] == -1
        ax.scatter(g[sel], np.full(sel.sum(), -1), s=6, color="grey", label="mixed")
        ax.set_yticks(range(-1, len(names)), ["mixed"] + names, fontsize=7)
        ax.set_ylabel(f"run {r}")
        ax.set_title("lineage of the best genotype" if r == 0 else "")
        ax = axes[r, 1]
        for i, n in enumerate(names):
            ax.plot(g, dist[r, :, i], color=f"C{i}", lw=1, label=n)
        ax.set_ylabel("distance to lineage")
        ax.set_title("distance of the best genotype to each lineage's nearest start row" if r == 0 else "")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("generation")
    axes[0, 1].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    plots.save_figure(fig, path)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", help="a run directory started with --init-from A,B,...")
    p.add_argument("--champion", default=None, help="a selection directory (champion.json) of this run")
    p.add_argument("--margin", type=float, default=1.1,
                   help="'mixed' when the second nearest lineage is within this ratio of the nearest (default 1.1)")
    p.add_argument("--out", required=True, help="directory for lineage.csv, lineage.json, lineage.png")
    a = p.parse_args(argv)
    try:
        if a.margin < 1.0:
            raise ConfigError(f"--margin must be >= 1 (a ratio of distances), got {a.margin}")
        cfg = load_config(a.run_dir)
        sources = init_sources(cfg.hooks.init_from)
        if cfg.hooks.init_islands:
            raise ConfigError(f"{a.run_dir} started each run from one source (--init-islands), not pooled")
        if len(sources) < 2:
            raise ConfigError(f"{a.run_dir} did not start from pooled populations (--init-from A,B,...)")
        init = np.load(os.path.join(a.run_dir, "init_populations.npy"))
        best = read_best(a.run_dir)
        st = load_checkpoint(a.run_dir, cfg)
        champ = read_json(os.path.join(a.champion, "champion.json")) if a.champion else None
        src = None if champ is None else champ.get("provenance", {}).get("run_dir")
        if champ is not None and (not src or os.path.normpath(src) != os.path.normpath(a.run_dir)):
            raise ConfigError(f"{a.champion}/champion.json was not selected from {a.run_dir}")
    except (ConfigError, OSError, ValueError) as e:
        print(f"lineage: error: {e}", file=sys.stderr)
        return 2
    shares = pool_shares(cfg.population, len(sources))
    names = _names(sources)
    dist = np.stack([lineage_distances(best[r], init[r], shares) for r in range(cfg.runs)])  # (R, G, k)
    lin = attribute(dist, a.margin)
    pop_lin = np.stack([attribute(lineage_distances(np.asarray(st.pops[r]), init[r], shares), a.margin)
                        for r in range(cfg.runs)])
    rows = [[r, g, names[lin[r, g]] if lin[r, g] >= 0 else "mixed"] + [float(x) for x in dist[r, g]]
            for r in range(cfg.runs) for g in range(best.shape[1])]
    os.makedirs(a.out, exist_ok=True)
    write_csv(os.path.join(a.out, "lineage.csv"), ["run", "generation", "lineage"] + [f"distance_{n}" for n in names],
              rows)

    def shares_of(x):
        return {n: int((x == i).sum()) for i, n in enumerate(names)} | {"mixed": int((x == -1).sum())}

    summary = {
        "run_dir": a.run_dir, "sources": sources, "rows_per_source": shares, "margin": a.margin,
        "generations": int(best.shape[1]),
        "best_genotype_lineage": [shares_of(lin[r]) for r in range(cfg.runs)],
        "last_population": {"generation": st.done, "lineage": [shares_of(pop_lin[r]) for r in range(cfg.runs)]},
    }
    if champ is not None:
        cd = lineage_distances(np.asarray(champ["genotype"], np.float32), init[champ["run"]], shares)
        cl = int(attribute(cd, a.margin))
        summary["champion"] = {"dir": a.champion, "run": champ["run"], "generation": champ["generation"],
                               "lineage": names[cl] if cl >= 0 else "mixed",
                               "distances": dict(zip(names, map(float, cd)))}
    atomic_write(os.path.join(a.out, "lineage.json"), (json.dumps(summary, indent=2) + "\n").encode())
    _plot(os.path.join(a.out, "lineage.png"), lin, dist, names, f"{a.run_dir}: pooled from {', '.join(names)}")
    for r in range(cfg.runs):
        print(f"run {r}: best genotype by lineage over {best.shape[1]} generations: {summary['best_genotype_lineage'][r]}"
              f"; population at {st.done}: {summary['last_population']['lineage'][r]}")
    if champ is not None:
        c = summary["champion"]
        print(f"champion (run {c['run']}, generation {c['generation']}): {c['lineage']}")
    print(f"wrote {a.out}/: lineage.csv lineage.json lineage.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
