"""Post-evaluation of evolved controllers (MODEL.md section 5): the Fig. 2a
grid, the scalability study, champion selection, and loading genotypes.

One group size is one compiled program: every condition of that size (object
lengths x masses) and both start sides run in one batch with per-trial
parameters (``run_batch(..., params_batched=True)``). Large batches are cut
into chunks of a fixed size (one compile) so that 1000 trials per condition,
traces included, fit in memory.
"""

from __future__ import annotations

import dataclasses
import math
import os

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import ctrnn, events, policies, scenarios
from jaxtransport.config import MASS_PER_ROBOT, ConfigError, SimConfig, default_params
from jaxtransport.rollout import run_batch, run_population
from jaxtransport.sensors import SENSOR_SLICES, sensor_mask
from jaxtransport.struct import concat_trees, stack_trees

FIG2A_STEPS = 1384  # 180 s of 0.13 s control steps (S)
SUCCESS_DISTANCE = 1.0  # m (S)
LENGTHS = (0.30, 0.40)  # m (S)
#: bytes of recorded trace allowed per chunk (C); sets the chunk size
TRACE_BUDGET = 256 * 2**20
MAX_CHUNK = 2048  # trials per compiled call (C)


@dataclasses.dataclass(frozen=True)
class Condition:
    """One cell of the Fig. 2a grid."""

    n_robots: int
    length: float  # m
    mass: float  # kg

    @property
    def label(self) -> str:
        return f"{self.n_robots} robots / {100 * self.length:.0f} cm / {1000 * self.mass:.0f} g"

    def as_dict(self) -> dict:
        return {"n_robots": self.n_robots, "length": self.length, "mass": round(self.mass, 6), "label": self.label}


def fig2a_conditions(groups=(3, 4, 5, 6), lengths=LENGTHS, mass_per_robot=MASS_PER_ROBOT) -> list[Condition]:
    """Group size x object length x mass (N * 150 g and N * 163.3 g): 16
    conditions for the paper's groups 3-6."""
    bad = [n for n in groups if not 1 <= int(n) <= 16]
    if bad:
        raise ConfigError(f"group sizes must be in 1..16, got {bad}")
    return [Condition(int(n), float(L), float(n) * m) for n in groups for L in lengths for m in mass_per_robot]


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate k / n (well behaved at 0 and n)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


@dataclasses.dataclass
class ConditionResult:
    condition: Condition
    trials: int
    successes: int
    successes_long: int  # of the trials started at the long sides
    trials_long: int
    mean_time_s: float | None  # mean time to success over successful trials
    mean_displacement: float  # m, over all trials (capped at the success distance by termination)
    detachments: float | None  # mean detachment events per trial (None: not recorded)

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else 0.0

    @property
    def ci(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.trials)

    def as_dict(self) -> dict:
        lo, hi = self.ci
        return {
            **self.condition.as_dict(),
            "trials": self.trials,
            "successes": self.successes,
            "success_rate": self.rate,
            "ci_low": lo,
            "ci_high": hi,
            "successes_long": self.successes_long,
            "trials_long": self.trials_long,
            "successes_short": self.successes - self.successes_long,
            "trials_short": self.trials - self.trials_long,
            "mean_time_s": self.mean_time_s,
            "mean_displacement": self.mean_displacement,
            "detachments_per_trial": self.detachments,
        }

    @classmethod
    def from_dict(cls, d: dict) -> ConditionResult:
        c = Condition(int(d["n_robots"]), float(d["length"]), float(d["mass"]))
        return cls(c, int(d["trials"]), int(d["successes"]), int(d["successes_long"]), int(d["trials_long"]),
                   d["mean_time_s"], float(d["mean_displacement"]), d["detachments_per_trial"])


def _trial_bytes(n: int, steps: int) -> int:
    return steps * (n * 2 * 4 + n * 4 + n + n * n + 2 * 4 + 4 + 1)


def chunk_size(n: int, steps: int, n_trials: int, record: bool) -> int:
    """Trials per compiled call: all of them if they fit, else a fixed chunk."""
    limit = MAX_CHUNK if not record else min(MAX_CHUNK, max(8, TRACE_BUDGET // _trial_bytes(n, steps)))
    return min(n_trials, limit)


def _take(tree, idx):
    return jax.tree_util.tree_map(lambda x: x[idx], tree)


def grid_batch(conditions: list[Condition], trials: int, seed: int, sim: SimConfig):
    """Keys, start poses and per-trial parameters for the conditions of one
    group size: ``trials`` each, the first ``ceil(trials / 2)`` in front of the
    long sides, the rest in front of the short sides. Trial ``t`` of a
    condition always gets the same key (for the same seed), whatever else is
    evaluated with it."""
    n = conditions[0].n_robots
    cfg = sim.replace(n_robots=n, walls=True)
    n_long = (trials + 1) // 2
    keys, bodies, params, is_long = [], [], [], []
    root = jax.random.key(seed)
    for c in conditions:
        p = default_params(obj_length=c.length, obj_mass=c.mass, success_distance=SUCCESS_DISTANCE)
        ck = jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(root, n), round(c.length * 1000)),
                                round(c.mass * 1e6))
        tk = jax.vmap(lambda t, ck=ck: jax.random.fold_in(ck, t))(jnp.arange(trials))
        split = jax.vmap(lambda k: jax.random.split(k, 2))(tk)
        k_trial, k_pose = split[:, 0], split[:, 1]
        for side, sl in (("long", slice(0, n_long)), ("short", slice(n_long, trials))):
            if sl.stop - sl.start <= 0:
                continue
            b = jax.vmap(lambda k, p=p, side=side: scenarios.side_start(k, p, cfg, side))(k_pose[sl])
            scenarios.validate_scene(b, p, cfg)
            bodies.append(b)
        keys.append(k_trial)
        params.append(jax.tree_util.tree_map(lambda x, p=p: jnp.broadcast_to(x, (trials,) + x.shape), p))
        is_long.append(np.arange(trials) < n_long)
    return cfg, jnp.concatenate(keys), concat_trees(bodies), concat_trees(params), np.concatenate(is_long)


def run_chunked(keys, bodies, theta, params, cfg: SimConfig, steps: int, record, mask=None, on_chunk=None,
                policy=policies.CTRNN, device=None):
    """``run_batch`` over fixed-size chunks (the last one padded), with
    ``on_chunk(start, final, trace)`` called on each chunk's unpadded result.
    Returns the final states of all trials (numpy pytree). With ``device``,
    a batch of one chunk is dispatched to that device and a function is
    returned that finishes the work when called (so several batches can run
    side by side on different devices)."""
    n = keys.shape[0]
    size = chunk_size(cfg.n_robots, steps, n, bool(record))
    if device is not None and size >= n:
        idx = np.arange(n)
        pending = run_batch(keys, bodies, theta, params, cfg, policy, steps, record=record, mask=mask,
                            params_batched=True, device=device)

        def finish():
            final, trace = jax.tree_util.tree_map(np.asarray, pending)
            if on_chunk is not None:
                on_chunk(0, final, trace)
            return final

        return finish
    finals = []
    for start in range(0, n, size):
        idx = np.arange(start, start + size) % n  # pad the last chunk by wrapping
        final, trace = run_batch(keys[idx], _take(bodies, idx), theta, _take(params, idx), cfg, policy, steps,
                                 record=record, mask=mask, params_batched=True)
        m = min(size, n - start)
        final = jax.tree_util.tree_map(lambda x, m=m: np.asarray(x[:m]), final)
        trace = None if trace is None else jax.tree_util.tree_map(lambda x, m=m: np.asarray(x[:m]), trace)
        if on_chunk is not None:
            on_chunk(start, final, trace)
        finals.append(final)
    out = jax.tree_util.tree_map(lambda *x: np.concatenate(x), *finals)
    return (lambda: out) if device is not None else out


def evaluate_grid(
    genotype,
    groups=(3, 4, 5, 6),
    trials: int = 10,
    seed: int = 0,
    steps: int = FIG2A_STEPS,
    record_events: bool = True,
    sim: SimConfig | None = None,
    mask=None,
    lengths=LENGTHS,
    mass_per_robot=MASS_PER_ROBOT,
    progress=None,
    policy=policies.CTRNN,
) -> list[ConditionResult]:
    """The Fig. 2a protocol for one genotype: every condition of
    ``fig2a_conditions(groups)`` with ``trials`` trials (walled 2.2 m arena,
    ``steps`` control steps, success at 1 m). With ``record_events`` the
    detachment events per trial are counted too (traces are recorded chunk by
    chunk and dropped). ``progress(n_done_trials)`` is called after each chunk.
    ``genotype`` is any ``policy``'s parameters (default: a CTRNN genotype)."""
    if trials < 1:
        raise ConfigError(f"trials must be >= 1, got {trials}")
    if steps < 1:
        raise ConfigError(f"steps must be >= 1, got {steps}")
    genotype = jnp.asarray(check_genotype(genotype) if policy is policies.CTRNN else genotype)
    sim = sim or SimConfig()
    conds = fig2a_conditions(groups, lengths, mass_per_robot)
    results = []
    # each group size is a small batch: rather than splitting each across the
    # devices, the group sizes run side by side, one device each in turn
    devices = jax.devices()
    pending = []
    for gi, n in enumerate(dict.fromkeys(c.n_robots for c in conds)):
        cs = [c for c in conds if c.n_robots == n]
        cfg, keys, bodies, params, is_long = grid_batch(cs, trials, seed, sim)
        det = np.zeros(keys.shape[0])

        def on_chunk(start, final, trace, det=det):
            if trace is not None:
                valid = np.concatenate([np.ones_like(trace.done[:, :1]), ~trace.done[:, :-1]], 1)
                det[start:start + final.steps.shape[0]] = events.detachment_events(
                    trace.touch_object, trace.touch_robot, trace.obj_pos, valid)
            if progress is not None:
                progress(final.steps.shape[0])

        finish = run_chunked(keys, bodies, genotype, params, cfg, steps, "events" if record_events else False,
                             mask, on_chunk, policy, device=devices[gi % len(devices)])
        pending.append((cs, is_long, det, finish))
    for cs, is_long, det, finish in pending:
        final = finish()
        done = np.asarray(final.done)
        disp = np.linalg.norm(np.asarray(final.bodies.obj_pos - final.obj_start), axis=-1)
        t = np.asarray(final.steps) * float(default_params().dt)
        for i, c in enumerate(cs):
            sl = slice(i * trials, (i + 1) * trials)
            d, lg = done[sl], is_long[sl]
            results.append(ConditionResult(
                condition=c,
                trials=trials,
                successes=int(d.sum()),
                successes_long=int((d & lg).sum()),
                trials_long=int(lg.sum()),
                mean_time_s=float(t[sl][d].mean()) if d.any() else None,
                mean_displacement=float(disp[sl].mean()),
                detachments=float(det[sl].mean()) if record_events else None,
            ))
    return results


# --- genotypes -------------------------------------------------------------------


def check_genotype(g) -> np.ndarray:
    """A genotype is 165 finite genes in [0, 1]."""
    g = np.asarray(g, np.float32)
    if g.ndim == 2 and g.shape[0] == 1:
        g = g[0]
    if g.shape != (ctrnn.N_GENES,):
        raise ConfigError(f"a genotype has {ctrnn.N_GENES} genes, got an array of shape {g.shape}")
    if not np.all(np.isfinite(g)) or g.min() < 0 or g.max() > 1:
        raise ConfigError("genes must be finite and in [0, 1]")
    return g


#: the champion shipped with the package (``jaxtransport/data/champion.json``):
#: genotype, provenance (run directory, run, generation, evolution config,
#: package version) and its scores; ``scripts/ship_champion.py`` writes it.
PACKAGED_CHAMPION = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "champion.json")


def packaged_champion() -> dict:
    """The shipped champion as a dict (``genotype``, ``provenance``, ``selection``, ...)."""
    from jaxtransport.files import read_json

    if not os.path.exists(PACKAGED_CHAMPION):
        raise ConfigError("this installation has no packaged champion (jaxtransport/data/champion.json)")
    d = read_json(PACKAGED_CHAMPION)
    check_genotype(d.get("genotype"))
    return d


def describe_champion(d: dict, where: str) -> str:
    prov = d.get("provenance", {})
    src = prov.get("run_dir", where)
    return (f"champion of {src} (run {d['run']}, generation {d['generation']}, "
            f"selection score {d['score']:.3f})" + ("" if where == src else f" from {where}"))


def _read_source(source: str | None) -> tuple[np.ndarray, str, tuple[str, ...]]:
    """``(genotype, description, sensors it was evolved without)`` of any
    genotype source (see :func:`load_genotype`); each file is read once."""
    from jaxtransport.files import read_json

    def evolved_without(d: dict) -> tuple[str, ...]:
        prov = d.get("provenance") or {}
        return tuple(d.get("disable_sensors") or (prov.get("evolution") or {}).get("disable_sensors") or ())

    if source is None or (source == "champion" and not os.path.exists(source)):
        d = packaged_champion()
        return check_genotype(d["genotype"]), describe_champion(d, "the packaged champion"), evolved_without(d)
    if os.path.isdir(source):
        champ = os.path.join(source, "champion.json")
        if os.path.exists(champ):
            d = read_json(champ)
            return check_genotype(d["genotype"]), describe_champion(d, source), evolved_without(d)
        best, stats = load_run_history(source)
        r = int(np.argmax(stats[:, -1, 0]))
        g = best.shape[1] - 1
        return check_genotype(best[r, g]), (f"best genotype of {source} run {r}, generation {g} "
                                            f"(fitness {stats[r, g, 0]:.3f}; no champion selected)"), \
            run_disabled_sensors(source)
    if not os.path.exists(source):
        raise ConfigError(f"{source} does not exist")
    if source.endswith(".json"):
        d = read_json(source)
        if not isinstance(d, dict) or "genotype" not in d:
            raise ConfigError(f"{source} has no 'genotype' entry")
        return check_genotype(d["genotype"]), source, evolved_without(d)
    if source.endswith(".npy"):
        return check_genotype(_load_npy(source)), source, ()
    raise ConfigError(f"{source}: expected a run directory, a .npy or a .json genotype file")


def load_genotype(source: str | None = None) -> tuple[np.ndarray, str]:
    """A genotype from a run directory (its champion if selected, else the best
    genotype of the last generation of the run with the best final fitness),
    a ``.npy`` file (165 genes), or a ``.json`` file with a ``genotype`` list
    (e.g. champion.json). ``None`` or ``"champion"`` (when no such file
    exists): the champion shipped with the package. Returns
    ``(genotype, description)``."""
    genotype, desc, _ = _read_source(source)
    return genotype, desc

def run_disabled_sensors(run_dir: str) -> tuple[str, ...]:
    """The sensors a run directory's evolution ran without (its config.json)."""
    from jaxtransport.files import read_json

    path = os.path.join(run_dir, "config.json")
    if not os.path.exists(path):
        return ()
    return tuple(read_json(path).get("config", {}).get("disable_sensors", ()))


def load_controller(source: str | None = None, disable: tuple[str, ...] = ()) -> tuple[np.ndarray, str, tuple]:
    """:func:`load_genotype` and the sensors the genotype was evolved without
    (from a champion's ``disable_sensors``, its provenance, or the run's
    config), together with ``disable``: ``(genotype, description,
    disabled sensors)``. Evaluate an ablated controller with the same inputs
    zeroed, or it reads inputs it never saw in evolution."""
    genotype, desc, found = _read_source(source)
    disabled = tuple(sorted(set(found) | set(disable)))
    for name in disabled:
        if name not in SENSOR_SLICES:
            raise ConfigError(f"unknown sensor {name!r}; choose from {', '.join(SENSOR_SLICES)}")
    if disabled:
        desc += f", without {'+'.join(disabled)}"
    return genotype, desc, disabled


def load_run_history(run_dir: str) -> tuple[np.ndarray, np.ndarray]:
    """``(best genotypes (R, G, 165), stats (R, G, 3))`` of a run directory, checked against each other."""
    from jaxtransport.evolution.run import load_stats

    path = os.path.join(run_dir, "best_genotypes.npy")
    if not os.path.exists(path):
        raise ConfigError(f"{run_dir} is not a run directory (no best_genotypes.npy)")
    best = _load_npy(path)
    try:
        stats = load_stats(run_dir)
    except (OSError, ValueError) as e:
        raise ConfigError(f"{run_dir}: cannot read stats.csv ({e})") from None
    if best.ndim != 3 or best.shape[:2] != stats.shape[:2] or best.shape[2] != ctrnn.N_GENES:
        raise ConfigError(f"{path} does not match stats.csv ({best.shape} vs {stats.shape})")
    return best, stats


def _load_npy(path: str) -> np.ndarray:
    try:
        return np.load(path, allow_pickle=False)
    except Exception as e:  # numpy raises several types for a bad file
        raise ConfigError(f"{path} is corrupt: {e}") from None


# --- champion selection ------------------------------------------------------------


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

    def validate(self) -> ChampionConfig:
        if self.stride < 1 or self.trials < 1 or self.steps < 1 or self.finalist_trials < 1:
            raise ConfigError("stride, trials, finalist_trials and steps must be >= 1")
        if self.finalists < 0:
            raise ConfigError(f"finalists must be >= 0, got {self.finalists}")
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


def _champion_trials(n: int, cc: ChampionConfig, sim: SimConfig):
    """The varied trial set of one group size: trial t uses length, mass and
    side number t modulo 2, (t // 2) mod 2, (t // 4) mod 2."""
    cfg = sim.replace(n_robots=n, walls=True)
    root = jax.random.fold_in(jax.random.key(cc.seed), n)
    keys, bodies, params = [], [], []
    for t in range(cc.trials):
        L = LENGTHS[t % 2]
        m = n * MASS_PER_ROBOT[(t // 2) % 2]
        side = ("long", "short")[(t // 4) % 2]
        p = default_params(obj_length=L, obj_mass=m, success_distance=SUCCESS_DISTANCE)
        k_trial, k_pose = jax.random.split(jax.random.fold_in(root, t))
        b = scenarios.side_start(k_pose, p, cfg, side)
        scenarios.validate_scene(b, p, cfg)
        keys.append(k_trial)
        bodies.append(b)
        params.append(p)
    return cfg, jnp.stack(keys), stack_trees(bodies), stack_trees(params)


def rank_candidates(genotypes: np.ndarray, cc: ChampionConfig, sim: SimConfig | None = None, progress=None,
                    mask=None):
    """Successes (G,) and mean displacement (G,) of every genotype over the
    varied trial set (``cc.trials`` per group size); ``mask`` (15,) zeroes the
    inputs the genotypes were evolved without."""
    sim = sim or SimConfig()
    g = genotypes.shape[0]
    succ = np.zeros(g)
    disp = np.zeros(g)
    for n in cc.groups:
        cfg, keys, bodies, params = _champion_trials(n, cc, sim)
        per_call = min(g, max(1, MAX_CHUNK // cc.trials))
        for start in range(0, g, per_call):
            idx = np.arange(start, start + per_call) % g
            final = run_population(keys, bodies, jnp.asarray(genotypes[idx]), params, cfg, policies.CTRNN,
                                   cc.steps, mask=mask, params_batched=True)
            m = min(per_call, g - start)
            succ[start:start + m] += np.asarray(final.done)[:m].sum(1)
            d = np.linalg.norm(np.asarray(final.bodies.obj_pos - final.obj_start), axis=-1)
            disp[start:start + m] += d[:m].sum(1)
            if progress is not None:
                progress(m)
    total = cc.trials * len(cc.groups)
    return succ, disp / total


def _provenance(run_dir: str, n_generations: int) -> dict:
    """Where a champion comes from: the run directory as given, its evolution
    config, how many generations it had, and the package version."""
    from jaxtransport import __version__
    from jaxtransport.files import read_json

    cfg_path = os.path.join(run_dir, "config.json")
    evo = read_json(cfg_path).get("config") if os.path.exists(cfg_path) else None
    return {"run_dir": os.path.normpath(run_dir), "generations_run": int(n_generations), "evolution": evo,
            "jaxtransport": __version__}


def select_champion(run_dir: str, cc: ChampionConfig, sim: SimConfig | None = None, overwrite: bool = False,
                    progress=None, log=print, out_dir: str | None = None) -> dict:
    """Re-evaluate the best genotype of every generation in the range, of every
    run in ``run_dir``; write champion.json (genotype, run, generation,
    score), champion.npy and champion_ranking.csv there. Score = success rate
    over the varied trial set, ties broken by mean displacement."""
    from jaxtransport.files import atomic_write, npy_bytes, write_csv, write_json

    cc.validate()
    best, stats = load_run_history(run_dir)
    out = out_dir or run_dir  # a champion of a part of the run (e.g. its first G generations) goes elsewhere
    if os.path.exists(os.path.join(out, "champion.json")) and not overwrite:
        raise ConfigError(f"{out} already has a champion.json; pass --overwrite to select again")
    os.makedirs(out, exist_ok=True)
    gens, note = candidate_generations(best.shape[1], cc)
    if note:
        log(note)
    cand = [(r, g) for r in range(best.shape[0]) for g in gens]
    genos = np.stack([best[r, g] for r, g in cand]).astype(np.float32)
    disabled = run_disabled_sensors(run_dir)
    mask = sensor_mask(disabled) if disabled else None
    succ, disp = rank_candidates(genos, cc, sim, progress, mask)
    total = cc.trials * len(cc.groups)
    order = sorted(range(len(cand)), key=lambda i: (-succ[i], -disp[i], i))
    final = {}  # candidate -> (successes, displacement) of the second round
    if cc.finalists:
        top = order[: cc.finalists]
        second = dataclasses.replace(cc, trials=cc.finalist_trials, seed=cc.seed + 1)
        f_succ, f_disp = rank_candidates(genos[top], second, sim, None, mask)
        final = {i: (f_succ[k], f_disp[k]) for k, i in enumerate(top)}
        order = sorted(top, key=lambda i: (-final[i][0], -final[i][1], i)) + order[cc.finalists:]
    f_total = cc.finalist_trials * len(cc.groups)
    rows = [[cand[i][0], cand[i][1], int(succ[i]), total, succ[i] / total, float(disp[i]),
             float(stats[cand[i][0], cand[i][1], 0])]
            + ([int(final[i][0]), f_total, final[i][0] / f_total, float(final[i][1])] if i in final else
               (["", "", "", ""] if cc.finalists else [])) for i in order]
    head = ["run", "generation", "successes", "trials", "success_rate", "mean_displacement", "fitness"]
    if cc.finalists:
        head += ["final_successes", "final_trials", "final_success_rate", "final_mean_displacement"]
    write_csv(os.path.join(out, "champion_ranking.csv"), head, rows)
    i = order[0]
    s_i, t_i, d_i = (final[i][0], f_total, final[i][1]) if final else (succ[i], total, disp[i])
    champ = {
        "run": int(cand[i][0]),
        "generation": int(cand[i][1]),
        "score": float(s_i / t_i),
        "successes": int(s_i),
        "trials": t_i,
        "mean_displacement": float(d_i),
        "first_round": {"successes": int(succ[i]), "trials": total, "mean_displacement": float(disp[i])},
        "fitness": float(stats[cand[i][0], cand[i][1], 0]),
        "candidates": len(cand),
        "config": dataclasses.asdict(cc),
        "note": note,
        "disable_sensors": list(disabled),
        "provenance": _provenance(run_dir, best.shape[1]),
        "genotype": [float(x) for x in genos[i]],
    }
    atomic_write(os.path.join(out, "champion.npy"), npy_bytes(genos[i]))
    write_json(os.path.join(out, "champion.json"), champ)
    return champ


def ship_champion(run_dir: str, evaluation_dir: str | None = None, path: str = PACKAGED_CHAMPION) -> dict:
    """Write ``run_dir``'s champion.json, with the Fig. 2a result of
    ``evaluation_dir`` (rate per condition) when given, to ``path`` (by
    default the package's own ``data/champion.json``)."""
    from jaxtransport.files import read_json, write_json

    src = os.path.join(run_dir, "champion.json")
    if not os.path.exists(src):
        raise ConfigError(f"{run_dir} has no champion.json; run `jaxtransport champion {run_dir}` first")
    d = read_json(src)
    check_genotype(d.get("genotype"))
    d.setdefault("provenance", _provenance(run_dir, load_run_history(run_dir)[0].shape[1]))
    if evaluation_dir is not None:
        meta, results = load_evaluation(evaluation_dir)
        d["fig2a"] = {"source": os.path.normpath(evaluation_dir), "trials": meta.get("trials"),
                      "steps": meta.get("steps"), "seed": meta.get("seed"),
                      "conditions": {r.condition.label: r.rate for r in results},
                      "successes": sum(r.successes for r in results), "of": sum(r.trials for r in results)}
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    write_json(path, d)
    return d


# --- results files -------------------------------------------------------------------


def write_evaluation(out_dir: str, results: list[ConditionResult], meta: dict) -> list[str]:
    """evaluation.json, evaluation.csv, fig2a.png and (more than one group
    size) scalability.png in ``out_dir``. Returns the file names."""
    from jaxtransport import plots
    from jaxtransport.files import write_csv, write_json

    rows = [r.as_dict() for r in results]
    write_json(os.path.join(out_dir, "evaluation.json"), {**meta, "conditions": rows})
    header = list(rows[0].keys())
    write_csv(os.path.join(out_dir, "evaluation.csv"), header, [[("" if r[h] is None else r[h]) for h in header]
                                                                 for r in rows])
    names = ["evaluation.json", "evaluation.csv", "fig2a.png"]
    plots.fig2a(results, os.path.join(out_dir, "fig2a.png"), title=meta.get("title", ""))
    if len({r.condition.n_robots for r in results}) > 1:
        radius = float(default_params().robot_radius)
        plots.scalability(results, os.path.join(out_dir, "scalability.png"), radius=radius)
        names.append("scalability.png")
    return names


def load_evaluation(path: str) -> tuple[dict, list[ConditionResult]]:
    """Load an evaluation.json (or the directory holding it) back."""
    from jaxtransport.files import read_json

    if os.path.isdir(path):
        path = os.path.join(path, "evaluation.json")
    d = read_json(path)
    try:
        results = [ConditionResult.from_dict(c) for c in d["conditions"]]
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{path} is not an evaluation result: {e}") from None
    return d, results
