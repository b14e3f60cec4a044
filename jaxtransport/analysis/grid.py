"""The Fig. 2a grid and the scalability study (MODEL.md section 5): group
size x object length x mass, trials started at the long and the short sides.

One group size is one compiled program: every condition of that size (object
lengths x masses) and both start sides run in one batch with per-trial
parameters (``run_batch(..., params_batched=True)``). Large batches are cut
into host-side chunks of a fixed size (``rollout.chunk_size``, one compile)
so that 1000 trials per condition, traces included, fit in memory.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import config, policies, rollout, scenarios
from jaxtransport.analysis import events
from jaxtransport.config import MASS_PER_ROBOT, OBJECT_LENGTHS, MAX_ROBOTS, ConfigError, SimConfig, default_params
from jaxtransport.analysis.stats import wilson_interval
from jaxtransport.struct import concat_trees
from jaxtransport.world import shapes

FIG2A_STEPS = 1384  # 180 s of 0.13 s control steps (S)
SUCCESS_DISTANCE = 1.0  # m (S)
#: a condition counts towards the target when its success rate reaches this
#: (the paper's simulated bars are "close to or largely above 80 %"; the
#: issue's target: 12 of 16 conditions at it)
TARGET_RATE = 0.8


@dataclasses.dataclass(frozen=True)
class Condition:
    """One cell of the Fig. 2a grid."""

    n_robots: int
    length: float  # m (another shape: its length along its principal axis)
    mass: float  # kg
    #: the object's shape spec (``jaxtransport.world.shapes``); "": the paper's cuboid
    object: str = ""

    @property
    def shape(self):
        from jaxtransport.world import shapes

        return shapes.from_spec(self.object) if self.object else None

    @property
    def label(self) -> str:
        what = f"{100 * self.length:.0f} cm" if not self.object else self.shape.name
        return f"{self.n_robots} robots / {what} / {1000 * self.mass:.0f} g"

    def as_dict(self) -> dict:
        d = {"n_robots": self.n_robots, "length": self.length, "mass": round(self.mass, 6), "label": self.label}
        return {**d, "object": self.object} if self.object else d


def fig2a_conditions(groups=(3, 4, 5, 6), lengths=OBJECT_LENGTHS, mass_per_robot=MASS_PER_ROBOT,
                     shape=None) -> list[Condition]:
    """Group size x object length x mass (N * 150 g and N * 163.3 g): 16
    conditions for the paper's groups 3-6. With a ``shape`` (another
    object, :mod:`jaxtransport.world.shapes`) that one object replaces the
    lengths: group size x mass."""
    bad = [n for n in groups if not 1 <= int(n) <= MAX_ROBOTS]
    if bad:
        raise ConfigError(f"group sizes must be in 1..{MAX_ROBOTS}, got {bad}")
    if shape is not None:
        from jaxtransport.world import shapes

        length = round(shapes.size(shape)[0], 6)
        return [Condition(int(n), length, float(n) * m, shape.spec) for n in groups for m in mass_per_robot]
    return [Condition(int(n), float(L), float(n) * m) for n in groups for L in lengths for m in mass_per_robot]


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
    #: failed trials that end with robots touching opposite faces
    #: (:func:`jaxtransport.analysis.events.opposite_faces`; another shape:
    #: opposed contact normals, ``events.opposed_normals``; None: not recorded)
    stalemates: int | None = None
    #: failed trials in which the object's centre travelled at least the
    #: success distance in all (:func:`jaxtransport.analysis.events.path_length`)
    #: and still ended closer than that to its start: the group pushed it
    #: round instead of away (None: not recorded)
    circling: int | None = None
    #: another shape: failed trials that end with a robot touching it from a
    #: concave corner (:func:`jaxtransport.analysis.events.in_concave_corner`;
    #: 0 for a convex shape; None: the cuboid, or not recorded)
    cornered: int | None = None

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
            "stalemates": self.stalemates,
            "circling": self.circling,
            **({} if self.cornered is None else {"cornered": self.cornered}),
        }

    @classmethod
    def from_dict(cls, d: dict) -> ConditionResult:
        c = Condition(int(d["n_robots"]), float(d["length"]), float(d["mass"]), d.get("object", ""))
        return cls(c, int(d["trials"]), int(d["successes"]), int(d["successes_long"]), int(d["trials_long"]),
                   d["mean_time_s"], float(d["mean_displacement"]), d["detachments_per_trial"],
                   d.get("stalemates"), d.get("circling"), d.get("cornered"))  # absent before 0.7, 0.8.2, 0.13


@dataclasses.dataclass(frozen=True)
class GridTotal:
    """A grid's results summed over its conditions (:func:`total`)."""

    successes: int
    trials: int
    conditions: int
    at_target: int  # conditions whose success rate reaches the threshold

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else 0.0

    @property
    def ci(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.trials)


def total(results, threshold: float = TARGET_RATE) -> GridTotal:
    """Successes and trials over all ``results`` (ConditionResults), and how
    many conditions reach ``threshold``: the one place a grid is summed."""
    results = list(results)
    return GridTotal(successes=sum(r.successes for r in results), trials=sum(r.trials for r in results),
                     conditions=len(results), at_target=sum(r.rate >= threshold for r in results))


def _take(tree, idx):
    return jax.tree_util.tree_map(lambda x: x[idx], tree)


def check_world(world: dict | None) -> dict:
    """:func:`jaxtransport.config.check_world` for an evaluation: the object
    and the success distance (``config.PROTOCOL_FIELDS``) are the
    condition's (or --length / --mass)."""
    return config.check_world(world, by="per trial by the protocol (the condition or --length / --mass)")


@partial(jax.jit, static_argnames=("cfg", "trials", "n_long"))
def _condition_starts(root, p, cfg: SimConfig, trials: int, n_long: int, length_mm, mass_mg):
    """Trial keys (trials,) and start poses of one condition: the first
    ``n_long`` trials at the long sides, the rest at the short sides (one
    compiled program per group size and trial count, not one per operation)."""
    ck = jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(root, cfg.n_robots), length_mm), mass_mg)
    tk = jax.vmap(lambda t: jax.random.fold_in(ck, t))(jnp.arange(trials))
    split = jax.vmap(lambda k: jax.random.split(k, 2))(tk)
    k_trial, k_pose = split[:, 0], split[:, 1]
    parts = [jax.vmap(lambda k, side=side: scenarios.side_start(k, p, cfg, side))(k_pose[sl])
             for side, sl in (("long", slice(0, n_long)), ("short", slice(n_long, trials))) if sl.stop > sl.start]
    return k_trial, concat_trees(parts)


def grid_batch(conditions: list[Condition], trials: int, seed: int, sim: SimConfig, world: dict | None = None):
    """Keys, start poses and per-trial parameters for the conditions of one
    group size: ``trials`` each, the first ``ceil(trials / 2)`` in front of the
    long sides, the rest in front of the short sides. Trial ``t`` of a
    condition always gets the same key (for the same seed), whatever else is
    evaluated with it. ``world`` overrides other SimParams fields (a
    sensitivity study: the calibrated model is the default)."""
    world = check_world(world)
    n = conditions[0].n_robots
    shape = conditions[0].shape
    if any(c.object != conditions[0].object for c in conditions):
        raise ConfigError("one batch of conditions takes one object shape")
    if shape is not None and "obj_width" in world:
        raise ConfigError("obj_width is set by the object's shape, not by a world override")
    size = {} if shape is None else {"obj_width": shapes.size(shape)[1]}
    cfg = sim.replace(n_robots=n, walls=True, shape=shape)
    n_long = (trials + 1) // 2
    keys, bodies, params, is_long = [], [], [], []
    for c in conditions:
        p = default_params(obj_length=c.length, obj_mass=c.mass, success_distance=SUCCESS_DISTANCE, **size, **world)
        k_trial, b = _condition_starts(jax.random.key(seed), p, cfg, trials, n_long, round(c.length * 1000),
                                       round(c.mass * 1e6))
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
    per_trial = rollout.trace_bytes(keys, bodies, theta, params, cfg, policy, steps, record, mask, True)
    size = rollout.chunk_size(n, 1, per_trial)
    if device is not None and size >= n:
        pending = rollout.run_batch(keys, bodies, theta, params, cfg, policy, steps, record=record, mask=mask,
                                    params_batched=True, device=device)

        def finish():
            final, trace = jax.tree_util.tree_map(np.asarray, pending)
            if on_chunk is not None:
                on_chunk(0, final, trace)
            return final

        return finish
    finals = []
    for start, idx, m in rollout.chunked(n, size):
        final, trace = rollout.run_batch(keys[idx], _take(bodies, idx), theta, _take(params, idx), cfg, policy,
                                         steps, record=record, mask=mask, params_batched=True)
        final = jax.tree_util.tree_map(lambda x, m=m: np.asarray(x[:m]), final)
        trace = None if trace is None else jax.tree_util.tree_map(lambda x, m=m: np.asarray(x[:m]), trace)
        if on_chunk is not None:
            on_chunk(start, final, trace)
        finals.append(final)
    out = jax.tree_util.tree_map(lambda *x: np.concatenate(x), *finals)
    return (lambda: out) if device is not None else out


def place_groups(sizes, n_devices: int) -> dict[int, int]:
    """Device index for each group size, balancing the work: largest first,
    each to the least loaded device, a trial of N robots costing ~N^2 + 8N
    (the robot pairs, then the robots). On 2 devices, 3-6 robots go as
    {6, 3} and {5, 4} (loads 117 and 113) rather than {3, 5} and {4, 6} (98
    and 132). Which device runs a batch does not change its result."""
    load = [0] * max(1, n_devices)
    out = {}
    for n in sorted(sizes, reverse=True):
        d = min(range(len(load)), key=lambda i: (load[i], i))
        out[n] = d
        load[d] += n * n + 8 * n
    return out


def evaluate_grid(
    genotype,
    groups=(3, 4, 5, 6),
    trials: int = 10,
    seed: int = 0,
    steps: int = FIG2A_STEPS,
    record_events: bool = True,
    sim: SimConfig | None = None,
    mask=None,
    lengths=OBJECT_LENGTHS,
    mass_per_robot=MASS_PER_ROBOT,
    progress=None,
    policy=policies.CTRNN,
    world: dict | None = None,
    shape=None,
) -> list[ConditionResult]:
    """The Fig. 2a protocol for one genotype: every condition of
    ``fig2a_conditions(groups)`` with ``trials`` trials (walled 2.2 m arena,
    ``steps`` control steps, success at 1 m). With ``record_events`` the
    detachment events per trial are counted too (traces are recorded chunk by
    chunk and dropped). ``progress(n_done_trials)`` is called after each chunk.
    ``genotype`` is any ``policy``'s parameters (default: a CTRNN genotype).
    ``world`` overrides SimParams fields other than the object's and the
    success distance (e.g. ``{"mu_contact": 0.3}``; :func:`check_world`).
    ``shape``: another object (:mod:`jaxtransport.world.shapes`) in place of
    the cuboids of ``lengths``; its stalemates are robots with opposed
    contact normals (``events.opposed_normals``) in place of opposite faces,
    and its failures with a robot in a concave corner are counted
    (``cornered``)."""
    if trials < 1:
        raise ConfigError(f"trials must be >= 1, got {trials}")
    if steps < 1:
        raise ConfigError(f"steps must be >= 1, got {steps}")
    genotype = jnp.asarray(policies.check_theta(policy, genotype))
    sim = sim or SimConfig()
    conds = fig2a_conditions(groups, lengths, mass_per_robot, shape)
    results = []
    # each group size is a small batch: rather than splitting each across the
    # devices, the group sizes run side by side, one device each
    sizes = list(dict.fromkeys(c.n_robots for c in conds))
    placed = place_groups(sizes, len(jax.local_devices()))
    pending = []
    for n in sizes:
        cs = [c for c in conds if c.n_robots == n]
        cfg, keys, bodies, params, is_long = grid_batch(cs, trials, seed, sim, world)
        det = np.zeros(keys.shape[0])
        opposed = np.zeros(keys.shape[0], bool)
        cornered = np.zeros(keys.shape[0], bool)
        path = np.zeros(keys.shape[0])
        lengths_n = np.asarray(params.obj_length)
        width = float(np.asarray(params.obj_width)[0])

        def on_chunk(start, final, trace, det=det, opposed=opposed, cornered=cornered, path=path, lengths_n=lengths_n,
                     width=width):
            if trace is not None:
                m = final.steps.shape[0]
                valid = np.concatenate([np.ones_like(trace.done[:, :1]), ~trace.done[:, :-1]], 1)
                det[start:start + m] = events.detachment_events(
                    trace.touch_object, trace.touch_robot, trace.obj_pos, valid)
                path[start:start + m] = events.path_length(trace.obj_pos, valid, final.obj_start)
                if shape is None:
                    opposed[start:start + m] = events.opposite_faces(
                        trace.touch_object[:, -1], trace.robot_pos[:, -1], trace.obj_pos[:, -1],
                        trace.obj_theta[:, -1], lengths_n[start:start + m], width)
                else:
                    end = (trace.touch_object[:, -1], trace.robot_pos[:, -1], trace.obj_pos[:, -1],
                           trace.obj_theta[:, -1], shape)
                    opposed[start:start + m] = events.opposed_normals(*end)
                    cornered[start:start + m] = events.in_concave_corner(*end)
            if progress is not None:
                progress(final.steps.shape[0])

        finish = run_chunked(keys, bodies, genotype, params, cfg, steps, "events" if record_events else False,
                             mask, on_chunk, policy, device=jax.local_devices()[placed[n]])
        pending.append((cs, is_long, det, opposed, cornered, path, finish, float(np.asarray(params.dt)[0])))
    for cs, is_long, det, opposed, cornered, path, finish, dt in pending:
        final = finish()
        done = np.asarray(final.done)
        disp = np.linalg.norm(np.asarray(final.bodies.obj_pos - final.obj_start), axis=-1)
        t = np.asarray(final.steps) * dt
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
                stalemates=int((opposed[sl] & ~d).sum()) if record_events else None,
                circling=int(((path[sl] >= SUCCESS_DISTANCE) & ~d).sum()) if record_events else None,
                cornered=int((cornered[sl] & ~d).sum()) if record_events and shape is not None else None,
            ))
    return results


