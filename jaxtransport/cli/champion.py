"""``jaxtransport champion``: select the champion of one or several run
directories (re-evaluate each generation's best genotype), or print a shipped
controller's card (``--info``). The selection is
:mod:`jaxtransport.analysis.champion`; its files :mod:`jaxtransport.io.champion`."""

from __future__ import annotations

import argparse
import json
import os

from jaxtransport.config import ConfigError
from jaxtransport.cli.args import gen_range, int_list, progress_bar


def add(sub) -> None:
    """The ``champion`` command's parser."""
    from jaxtransport.analysis.champion import GRID_RANKS
    from jaxtransport.analysis.grid import FIG2A_STEPS

    c = sub.add_parser("champion", help="select the champion: re-evaluate each generation's best genotype",
                       description="Re-evaluate the best genotype of every generation in a range, of every run, on "
                       "varied group sizes, object lengths, masses and start sides (Fig. 2a protocol); write "
                       "champion.json, champion.npy and champion_ranking.csv into the run directory. Several run "
                       "directories (e.g. other seeds) are pooled into one selection, as the paper pools its runs; "
                       "--out is then required.")
    c.add_argument("run_dir", nargs="*", help="run directory (several: pooled); DIR:FIRST-LAST gives that "
                   "directory its own generation range instead of --generations")
    c.add_argument("--info", metavar="NAME", default=None,
                   help="print the card of a shipped controller (paper, best; 'all' for every one) and exit: "
                        "world, deviations, selection, Fig. 2a and Table 1, run directory and generation")
    c.add_argument("--generations", type=gen_range, default=(1000, 3000),
                   help="FIRST-LAST generations (0-based, LAST excluded; default 1000-3000; a shorter run: all)")
    c.add_argument("--stride", type=int, default=1, help="every K-th generation")
    c.add_argument("--groups", type=int_list, default=(3, 4, 5, 6), help="group sizes (1-64)")
    c.add_argument("--trials", type=int, default=8, help="trials per group size per genotype")
    c.add_argument("--steps", type=int, default=FIG2A_STEPS, help=f"control steps per trial ({FIG2A_STEPS} = 180 s)")
    c.add_argument("--seed", type=int, default=1)
    c.add_argument("--finalists", type=int, default=0,
                   help="re-evaluate the best K of the ranking on new trials and pick the best of those "
                        "(against the winner's curse; default 0: the paper's single round)")
    c.add_argument("--finalist-trials", type=int, default=40, help="trials per group size in the second round")
    c.add_argument("--grid-finalists", type=int, default=0,
                   help="a third round: evaluate the best K so far on the Fig. 2a grid (seed + 2) and rank them by "
                        "conditions at >= --grid-threshold, then successes (--grid-rank: the other way round; "
                        "default 0: none)")
    c.add_argument("--grid-finalist-trials", type=int, default=40, help="trials per condition in the third round")
    c.add_argument("--grid-threshold", type=float, default=0.8, help="success rate a condition must reach there")
    c.add_argument("--grid-rank", choices=GRID_RANKS, default="conditions",
                   help="what the third round ranks by first: conditions met (default) or successes (the steadier "
                        "score at a few dozen trials per condition)")
    c.add_argument("--distinct", action="store_true",
                   help="evaluate each distinct genotype once (elitism repeats the best for generations; copies "
                        "follow their first occurrence in the ranking and take no finalist's place)")
    c.add_argument("--out", default=None, help="write the champion files here instead of into RUN_DIR")
    c.add_argument("--overwrite", action="store_true", help="replace an existing champion.json")
    c.add_argument("--no-progress", action="store_true")
    c.add_argument("--json", action="store_true", help="print the champion as one JSON line")
    c.set_defaults(func=run)


def run(a) -> int:
    from jaxtransport.analysis.champion import ChampionConfig, selection_trials
    from jaxtransport.io.champion import candidate_count, select_champion
    from jaxtransport.io.controllers import PACKAGED_CHAMPIONS, controller_card

    if a.info is not None:
        if a.run_dir:
            raise ConfigError("--info NAME prints a shipped controller's card; it takes no RUN_DIR")
        names = list(PACKAGED_CHAMPIONS) if a.info == "all" else [a.info]
        print("\n\n".join(controller_card(n) for n in names))
        return 0
    if not a.run_dir:
        raise ConfigError("name a RUN_DIR to select its champion (or --info NAME for a shipped controller's card)")

    first, last = a.generations
    cc = ChampionConfig(first=first, last=last, stride=a.stride, groups=a.groups, trials=a.trials, steps=a.steps,
                        seed=a.seed, finalists=a.finalists, finalist_trials=a.finalist_trials,
                        grid_finalists=a.grid_finalists, grid_finalist_trials=a.grid_finalist_trials,
                        grid_threshold=a.grid_threshold, grid_rank=a.grid_rank, distinct=a.distinct).validate()
    dirs, ranges = [], []
    for arg in a.run_dir:
        d, r = arg, None
        if not os.path.isdir(arg) and ":" in arg:  # DIR:FIRST-LAST, this directory's own range
            d, text = arg.rsplit(":", 1)
            try:
                r = gen_range(text)
            except argparse.ArgumentTypeError as e:
                raise ConfigError(f"{arg}: {e}") from None
        if not os.path.isdir(d):
            raise ConfigError(f"{d} is not a directory")
        dirs.append(d)
        ranges.append(r)
    if len(dirs) > 1 and not a.out:
        raise ConfigError("pooling several run directories needs --out DIR for the champion files")
    # every round's trials (the first round's alone would leave the bar at 100 % through the later ones)
    total = selection_trials(candidate_count(dirs, cc, ranges), cc)
    bar = progress_bar(total, "trial", not a.no_progress and not a.json)
    log = (lambda m: None) if a.json else print
    champ = select_champion(dirs, cc, overwrite=a.overwrite, progress=bar.update if bar else None, log=log,
                            out_dir=a.out, ranges=ranges)
    if bar:
        bar.close()
    if a.json:
        print(json.dumps({k: v for k, v in champ.items() if k != "genotype"}))
    else:
        gr = champ.get("grid_round")
        rnd = (f" in the Fig. 2a round (ranked by {gr.get('ranked_by', 'conditions')})" if gr
               else " in the second round" if a.finalists else "")
        met = (f", {gr['conditions_met']} of {gr['conditions']} conditions at >= {100 * gr['threshold']:.0f} %"
               if gr else "")
        where = f"{champ['run_dir']} " if "run_dir" in champ else ""
        print(f"champion: {where}run {champ['run']}, generation {champ['generation']}: {champ['successes']}/"
              f"{champ['trials']} successful trials{rnd} ({100 * champ['score']:.0f} %{met}), mean displacement "
              f"{champ['mean_displacement']:.3f} m, of {champ['candidates']} candidates")
        print(f"wrote {a.out or dirs[0]}/: champion.json champion.npy champion_ranking.csv")
    return 0
