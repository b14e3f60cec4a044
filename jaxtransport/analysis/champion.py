"""Champion selection (MODEL.md section 5): re-evaluate the best genotype of
every generation in a range on a varied trial set, rank, optionally
re-evaluate the finalists on new trials, optionally evaluate the best of
those on the Fig. 2a grid itself, pick the best.

Pure analysis over genotype arrays; reading run directories and writing
champion.json is :func:`jaxtransport.io.champion.select_champion`.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import policies, rollout, scenarios
from jaxtransport.analysis.grid import FIG2A_STEPS, SUCCESS_DISTANCE, evaluate_grid, fig2a_conditions
from jaxtransport.config import MASS_PER_ROBOT, OBJECT_LENGTHS, ConfigError, SimConfig, check_world, default_params
from jaxtransport.struct import stack_trees


GRID_RANKS = ("conditions", "successes")


@dataclasses.dataclass(frozen=True)
class ChampionConfig:
    """Re-evaluation of the best genotype of every generation in a range."""

    first: int = 1000  # first generation (0-based, as in stats.csv)
    last: int = 3000  # one past the last
    stride: int = 1
    groups: tuple[int, ...] = (3, 4, 5, 6)
    trials: int = 8  # per group size, cycling over lengths, masses and both sides
    steps: int = FIG2A_STEPS
    seed: int = 1
    #: (C) the best ``finalists`` of the ranking are re-evaluated on
    #: ``finalist_trials`` new trials per group size (seed + 1) and the best of
    #: that second round wins: with hundreds of candidates scored on 32 trials
    #: each, the top score is inflated by luck (the winner's curse). 0: the
    #: paper's single round.
    finalists: int = 0
    finalist_trials: int = 40
    #: (C) a third round on the Fig. 2a grid itself: the best
    #: ``grid_finalists`` of the ranking so far (the second round's order
    #: first) are evaluated on every Fig. 2a condition of ``groups`` with
    #: ``grid_finalist_trials`` trials each (seed + 2) and ranked by the number
    #: of conditions at >= ``grid_threshold`` success, then by successes. Why:
    #: the target counts conditions at 80 %, and a score summed over group sizes
    #: can rank a controller that is strong where it is easy above one that
    #: clears more conditions. 0: no third round.
    grid_finalists: int = 0
    grid_finalist_trials: int = 40
    grid_threshold: float = 0.8
    #: (C) what the third round ranks by: "conditions" (conditions met, then
    #: successes; the default, as before 0.8.12) or "successes" (successes,
    #: then conditions met). Why the second: at 40-80 trials per condition a
    #: condition near 80 % falls on either side of the mark by chance, so the
    #: count of conditions met is a noisy score (one champion's 11 of 16 in the
    #: third round became 9 and 10 on fresh trials) and the total is the
    #: steadier estimate of how good a controller is.
    grid_rank: str = "conditions"
    #: (C) evaluate each distinct genotype once: elitism keeps one best
    #: genotype for many generations (in one pooled run 880 candidates were
    #: 641 genotypes, and 7 of 10 third-round places went to one of them), so
    #: copies waste the first round and the finalists' places. A copy keeps its
    #: first occurrence's first-round score and follows it in the ranking.
    #: False (the default) keeps the selections made before 0.8.8 as they were.
    distinct: bool = False

    def validate(self) -> ChampionConfig:
        if (self.stride < 1 or self.trials < 1 or self.steps < 1 or self.finalist_trials < 1
                or self.grid_finalist_trials < 1):
            raise ConfigError("stride, trials, finalist_trials, grid_finalist_trials and steps must be >= 1")
        if self.finalists < 0:
            raise ConfigError(f"finalists must be >= 0, got {self.finalists}")
        if self.grid_finalists < 0:
            raise ConfigError(f"grid_finalists must be >= 0, got {self.grid_finalists}")
        if not 0.0 < self.grid_threshold <= 1.0:
            raise ConfigError(f"grid_threshold must be in (0, 1], got {self.grid_threshold}")
        if self.grid_rank not in GRID_RANKS:
            raise ConfigError(f"grid_rank must be one of {', '.join(GRID_RANKS)}, got {self.grid_rank!r}")
        if self.first < 0 or self.last <= self.first:
            raise ConfigError(f"empty generation range {self.first}-{self.last}")
        fig2a_conditions(self.groups)
        return self


def candidate_generations(n_generations: int, cc: ChampionConfig) -> tuple[list[int], str]:
    """Generations to re-evaluate; when the run is shorter than the range, all
    of its generations (with a note saying so)."""
    gens = list(range(cc.first, min(cc.last, n_generations), cc.stride))
    if gens:
        return gens, ""
    gens = list(range(0, n_generations, cc.stride))
    return gens, (f"the run has {n_generations} generations, none in {cc.first}-{cc.last}; "
                  f"re-evaluating generations 0-{n_generations - 1}")


@partial(jax.jit, static_argnames=("cfg", "side"))
def _trial_start(root, t, p, cfg: SimConfig, side: str):
    """Trial ``t``'s key and start poses (one compiled program per group size
    and side, rather than one small program per operation)."""
    k_trial, k_pose = jax.random.split(jax.random.fold_in(root, t))
    return k_trial, scenarios.side_start(k_pose, p, cfg, side)


def _champion_trials(n: int, cc: ChampionConfig, sim: SimConfig, world: dict | None = None):
    """The varied trial set of one group size: trial t uses length, mass and
    side number t modulo 2, (t // 2) mod 2, (t // 4) mod 2; ``world`` (checked
    here: the trial set sets the object and the success distance) changes the
    rest of the world."""
    world = check_world(world, "by the champion trials")
    cfg = sim.replace(n_robots=n, walls=True)
    root = jax.random.fold_in(jax.random.key(cc.seed), n)
    keys, bodies, params = [], [], []
    for t in range(cc.trials):
        L = OBJECT_LENGTHS[t % 2]
        m = n * MASS_PER_ROBOT[(t // 2) % 2]
        side = ("long", "short")[(t // 4) % 2]
        p = default_params(obj_length=L, obj_mass=m, success_distance=SUCCESS_DISTANCE, **world)
        k_trial, b = _trial_start(root, t, p, cfg, side)
        scenarios.validate_scene(b, p, cfg)
        keys.append(k_trial)
        bodies.append(b)
        params.append(p)
    return cfg, jnp.stack(keys), stack_trees(bodies), stack_trees(params)


def rank_candidates(genotypes: np.ndarray, cc: ChampionConfig, sim: SimConfig | None = None, progress=None,
                    mask=None, world: dict | None = None, policy=policies.CTRNN):
    """Successes (G,) and mean displacement (G,) of every genotype over the
    varied trial set (``cc.trials`` per group size); ``mask`` (15,) zeroes the
    inputs the genotypes were evolved without; ``world`` is the world they
    were evolved in (SimParams overrides, ``EvoConfig.world``);
    ``progress(n)`` is called with the trials of each chunk done; ``policy``:
    the controller the genotypes are for (the paper's CTRNN)."""
    sim = sim or SimConfig()
    g = genotypes.shape[0]
    succ = np.zeros(g)
    disp = np.zeros(g)
    size = rollout.chunk_size(g, cc.trials)
    for n in cc.groups:
        cfg, keys, bodies, params = _champion_trials(n, cc, sim, world)
        for start, idx, m in rollout.chunked(g, size):
            final = rollout.run_population(keys, bodies, jnp.asarray(genotypes[idx]), params, cfg, policy,
                                           cc.steps, mask=mask, params_batched=True)
            succ[start:start + m] += np.asarray(final.done)[:m].sum(1)
            d = np.linalg.norm(np.asarray(final.bodies.obj_pos - final.obj_start), axis=-1)
            disp[start:start + m] += d[:m].sum(1)
            if progress is not None:
                progress(m * cc.trials)
    total = cc.trials * len(cc.groups)
    return succ, disp / total


def selection_trials(candidates: int, cc: ChampionConfig) -> int:
    """The trials :func:`select` runs over ``candidates`` (distinct ones with
    ``cc.distinct``) in all its rounds: a progress bar's total."""
    n = len(cc.groups)
    total = candidates * n * cc.trials
    if cc.finalists:
        total += min(cc.finalists, candidates) * n * cc.finalist_trials
    if cc.grid_finalists:
        total += min(cc.grid_finalists, candidates) * len(fig2a_conditions(cc.groups)) * cc.grid_finalist_trials
    return total


def distinct_rows(genotypes: np.ndarray) -> np.ndarray:
    """For each row, the index of the first row equal to it (gene by gene)."""
    _, first, inverse = np.unique(genotypes, axis=0, return_index=True, return_inverse=True)
    return first[np.asarray(inverse).reshape(-1)]


def grid_round(genotypes: np.ndarray, cc: ChampionConfig, sim: SimConfig | None = None, mask=None,
               world: dict | None = None, progress=None, policy=policies.CTRNN):
    """The third round: every genotype on the Fig. 2a grid of ``cc.groups``
    (``cc.grid_finalist_trials`` trials per condition, seed ``cc.seed + 2``,
    no event recording). Returns conditions at >= ``cc.grid_threshold`` (G,),
    successes (G,), mean displacement per trial (G,) and successes per
    condition (G, C), the conditions in :func:`fig2a_conditions` order;
    ``progress(n)``: as for :func:`rank_candidates`."""
    per = []
    disp = []
    for g in genotypes:
        res = evaluate_grid(g, cc.groups, cc.grid_finalist_trials, cc.seed + 2, cc.steps, record_events=False,
                            sim=sim, mask=mask, world=world, progress=progress, policy=policy)
        per.append([r.successes for r in res])
        disp.append(np.mean([r.mean_displacement for r in res]))
    per = np.asarray(per, dtype=int).reshape(len(genotypes), -1)
    # an integer comparison: successes >= threshold x trials, without rounding at the boundary
    met = (per >= np.ceil(cc.grid_threshold * cc.grid_finalist_trials - 1e-9)).sum(1)
    return met, per.sum(1), np.asarray(disp, dtype=float), per


@dataclasses.dataclass(frozen=True)
class Selection:
    """The outcome of :func:`select`: candidates best first, with both rounds' scores."""

    order: list[int]  # candidate indices, the champion first
    successes: np.ndarray  # (K,) first round
    displacement: np.ndarray  # (K,) first round, mean per trial
    trials: int  # first-round trials per candidate
    final: dict  # finalist index -> (successes, mean displacement) of the second round
    final_trials: int
    #: grid finalist index -> (conditions met, successes, mean displacement, successes per condition)
    grid: dict = dataclasses.field(default_factory=dict)
    grid_trials: int = 0  # third-round trials per candidate (conditions x trials per condition)
    #: with ``distinct``: each candidate's first identical candidate (itself when it is the first)
    same_as: np.ndarray | None = None

    @property
    def champion(self) -> int:
        return self.order[0]

    def score(self, i: int) -> tuple[float, int, float]:
        """``(successes, trials, mean displacement)`` that decided candidate ``i``'s place."""
        if i in self.grid:
            return self.grid[i][1], self.grid_trials, self.grid[i][2]
        if i in self.final:
            return self.final[i][0], self.final_trials, self.final[i][1]
        return self.successes[i], self.trials, self.displacement[i]

    def table(self, labels: dict[str, list], extra: dict[str, list] | None = None) -> tuple[list[str], list[list]]:
        """``(header, rows)`` of the ranking, best first: the ``labels``
        columns (name -> one value per candidate, e.g. run, generation), the
        first round (successes, trials, rate, displacement), the ``extra``
        columns and, with finalists, the second round (empty for the others),
        with grid finalists the third (conditions met, successes, trials), with
        ``distinct`` the first identical candidate of a copy (its labels joined
        by "/", empty for a first occurrence)."""
        extra = extra or {}
        head = list(labels) + ["successes", "trials", "success_rate", "mean_displacement"] + list(extra)
        if self.final_trials:
            head += ["final_successes", "final_trials", "final_success_rate", "final_mean_displacement"]
        if self.grid_trials:
            head += ["grid_conditions_met", "grid_successes", "grid_trials"]
        if self.same_as is not None:
            head += ["same_as"]
        rows = []
        for i in self.order:
            row = [v[i] for v in labels.values()] + [int(self.successes[i]), self.trials,
                                                     self.successes[i] / self.trials, float(self.displacement[i])]
            row += [v[i] for v in extra.values()]
            if self.final_trials:
                s, d = self.final.get(i, (None, None))
                row += ["", "", "", ""] if s is None else [int(s), self.final_trials, s / self.final_trials, float(d)]
            if self.grid_trials:
                gr = self.grid.get(i)
                row += ["", "", ""] if gr is None else [int(gr[0]), int(gr[1]), self.grid_trials]
            if self.same_as is not None:
                r = int(self.same_as[i])
                row += ["" if r == i else "/".join(str(v[r]) for v in labels.values())]
            rows.append(row)
        return head, rows


def select(genotypes: np.ndarray, cc: ChampionConfig, sim: SimConfig | None = None, progress=None,
           mask=None, world: dict | None = None, policy=policies.CTRNN) -> Selection:
    """Rank the candidate ``genotypes`` (K, 165) by successes over the varied
    trial set, ties broken by mean displacement, then by index; with
    ``cc.finalists``, re-rank the best that many on ``cc.finalist_trials``
    new trials per group size (seed + 1); with ``cc.grid_finalists``, re-rank
    the best that many of that order by :func:`grid_round` (conditions met,
    then successes, then mean displacement; with ``cc.grid_rank`` "successes"
    successes first); with ``cc.distinct``, each
    distinct genotype is evaluated once (:func:`distinct_rows`; later rounds
    take first occurrences only). ``mask``, ``world``: as for
    :func:`rank_candidates`; ``progress(n)`` counts the trials of every
    round (:func:`selection_trials` in all)."""
    cc.validate()
    rep = distinct_rows(genotypes) if cc.distinct else np.arange(len(genotypes))
    uniq = np.flatnonzero(rep == np.arange(len(genotypes)))
    s_u, d_u = rank_candidates(genotypes[uniq], cc, sim, progress, mask, world, policy)
    pos = np.zeros(len(genotypes), int)
    pos[uniq] = np.arange(len(uniq))
    succ, disp = s_u[pos[rep]], d_u[pos[rep]]  # a copy: its first occurrence's score
    order = sorted(uniq.tolist(), key=lambda i: (-succ[i], -disp[i], i))
    final = {}
    if cc.finalists:
        top = order[: cc.finalists]
        second = dataclasses.replace(cc, trials=cc.finalist_trials, seed=cc.seed + 1)
        f_succ, f_disp = rank_candidates(genotypes[top], second, sim, progress, mask, world, policy)
        final = {i: (f_succ[k], f_disp[k]) for k, i in enumerate(top)}
        order = sorted(top, key=lambda i: (-final[i][0], -final[i][1], i)) + order[cc.finalists:]
    grid = {}
    if cc.grid_finalists:
        top = order[: cc.grid_finalists]
        met, g_succ, g_disp, per = grid_round(genotypes[top], cc, sim, mask, world, progress, policy)
        grid = {i: (int(met[k]), int(g_succ[k]), float(g_disp[k]), per[k].tolist()) for k, i in enumerate(top)}
        first, second = (0, 1) if cc.grid_rank == "conditions" else (1, 0)
        order = (sorted(top, key=lambda i: (-grid[i][first], -grid[i][second], -grid[i][2], i))
                 + order[cc.grid_finalists:])
    if len(uniq) < len(genotypes):  # each copy right after its first occurrence
        copies = {}
        for i in range(len(genotypes)):
            if rep[i] != i:
                copies.setdefault(int(rep[i]), []).append(i)
        order = [j for i in order for j in [i] + copies.get(i, [])]
    n_groups = len(cc.groups)
    n_conditions = len(fig2a_conditions(cc.groups))
    return Selection(order, succ, disp, cc.trials * n_groups, final,
                     cc.finalist_trials * n_groups if cc.finalists else 0, grid,
                     cc.grid_finalist_trials * n_conditions if cc.grid_finalists else 0,
                     rep if cc.distinct else None)
