"""A named deviation (C): selection for Table 1's contrast during evolution.

The paper's Table 1 says a single robot at the 30 cm / 600 g object
repositions when the object stays where it is and hardly ever when a hand
pushes it back; the paper's evolution never scores this, it emerges. Here
(the bonus term ``objectives.Table1Contrast`` with K trials) every generation also runs K "static"
and K "non-static" single-robot trials, shared by all genotypes, exactly as
``jaxtransport behaviour`` does (one robot 0.2 m from the middle of a long
face, facing it, 60 s, the unbounded plane, the non-static hand of
``SimConfig.counter_rule`` "pushing" with ``behaviour.COUNTER_FACTOR`` times
the force that just moves robot and object), and a genotype's fitness gains

    W x (share of static trials with >= 1 Table 1 event
         - share of non-static trials with >= 1 Table 1 event),

W = its ``weight``: a bonus in [-W, W] (with its ``gate`` D > 0, times min(1, f2 / D), the genotype's own
object displacement: no bonus for moving nothing). The Table 1 event count
is :func:`jaxtransport.analysis.events.first_long_side_count` (repositioning
events on the first long face touched, until the opposite long face is),
computed here in jax over the recorded trials (:func:`first_long_side_events`,
tested against the NumPy one). Counting trials with an event rather than
events keeps a robot that shuttles along a static face from earning more
than one that repositions once. The group trials and their f1, f2, f3 are
unchanged (their keys too); ``stats.csv`` records the bonus of the best
genotype and the population's mean bonus (``best_table1``, ``mean_table1``).

Why a deviation at all: in 2590 generations of the lineage that had the
mechanism (research log, "The middle-world arm") selection for transport alone
kept transport and lost the contrast; this option asks whether the two are
compatible in this model when the contrast is paid for, and reports it as
such, never as the paper's emergent result.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxtransport import parallel, scenarios
from jaxtransport.config import REPOSITION_GAP_S, REPOSITION_SHIFT, SimConfig, SimParams
from jaxtransport.scenarios import COUNTER_FACTOR, STEPS_60S, TABLE1_OBJECT
from jaxtransport.rollout import population_inputs, simulate

#: fold_in tag of the contrast trials' keys (apart from the group trials')
KEY_TAG = 0x7AB1E1


def faces(rx, ry, ox, oy, oth, length, width):
    """Face index (int32) and coordinate along it (m) of robot centres
    (``rx``, ``ry``) against the box at (``ox``, ``oy``, ``oth``) of
    ``length`` x ``width`` m; all arrays broadcast. Faces as
    :func:`jaxtransport.analysis.events.faces` (0: long face y < 0, 1: short
    face x > 0, 2: long face y > 0, 3: short face x < 0), whose NumPy
    version this mirrors."""
    c, s = jnp.cos(oth), jnp.sin(oth)
    dx, dy = rx - ox, ry - oy
    x, y = c * dx + s * dy, -s * dx + c * dy
    hx, hy = length / 2, width / 2
    x_face = jnp.abs(x) - hx > jnp.abs(y) - hy
    face = jnp.where(x_face, jnp.where(x > 0, 1, 3), jnp.where(y > 0, 2, 0)).astype(jnp.int32)
    along = jnp.where(x_face, jnp.clip(y, -hy, hy), jnp.clip(x, -hx, hx))
    return face, along


def first_long_side_events(touch, face, along, dt, gap_s: float = REPOSITION_GAP_S,
                           min_shift: float = REPOSITION_SHIFT) -> jnp.ndarray:
    """The Table 1 count per trial (:func:`events.first_long_side_count`'s
    ``events``) from per-step ``touch`` (T, *B) bool, ``face`` (T, *B) int,
    ``along`` (T, *B) m and the control step ``dt`` s (scalar or (*B,)):
    (*B,) int32.

    One pass over the steps: an episode ends at the last touching step
    before a gap; the next episode's first step counts as an event when it
    follows within ``gap_s``, on the same face, at least ``min_shift`` m
    along it, that face is the first long face touched, and the robot has
    not yet touched the opposite long face."""
    bshape = touch.shape[1:]
    i32 = lambda v: jnp.full(bshape, v, jnp.int32)  # noqa: E731
    carry0 = dict(prev=jnp.zeros(bshape, bool), prev_face=i32(-1), prev_along=jnp.zeros(bshape, along.dtype),
                  end=i32(-1), end_face=i32(-1), end_along=jnp.zeros(bshape, along.dtype),
                  first=i32(-1), other=jnp.zeros(bshape, bool), count=i32(0))

    def step(c, xs):
        t, on, f, a = xs
        start = on & ~c["prev"]
        stop = ~on & c["prev"]  # the episode ended at t - 1
        event = (start & (c["end"] >= 0) & ((t - c["end"]) * dt <= gap_s + 1e-9) & (f == c["end_face"])
                 & (jnp.abs(a - c["end_along"]) >= min_shift) & (c["end_face"] == c["first"]) & ~c["other"])
        # the opposite long face, touched after the first long one (its first step ends the count)
        other = c["other"] | ((c["first"] >= 0) & on & (f == 2 - c["first"]))
        first = jnp.where((c["first"] < 0) & on & ((f == 0) | (f == 2)), f, c["first"])
        return dict(prev=on, prev_face=f, prev_along=a,
                    end=jnp.where(stop, t - 1, c["end"]),
                    end_face=jnp.where(stop, c["prev_face"], c["end_face"]),
                    end_along=jnp.where(stop, c["prev_along"], c["end_along"]),
                    first=first, other=other, count=c["count"] + event.astype(jnp.int32)), None

    steps = jnp.arange(touch.shape[0], dtype=jnp.int32).reshape((-1,) + (1,) * len(bshape))
    steps = jnp.broadcast_to(steps, touch.shape)
    final, _ = jax.lax.scan(step, carry0, (steps, touch, face, along))
    return final["count"]


def sim_config(cfg) -> SimConfig:
    """The single-robot trials' SimConfig: the EvoConfig ``cfg``'s solver
    (substeps, iterations, friction grid, ground; the unbounded plane), one
    robot, the non-static hand of ``counter_rule`` "pushing" (off where a
    trial's ``counter_force`` is 0)."""
    return cfg.sim_config().replace(n_robots=1, counter_push=True, counter_rule="pushing").validate()


def trials(key: jax.Array, params: SimParams, k: int, sim: SimConfig):
    """The generation's 2K single-robot trials: K static, then K non-static
    (the hand on). Returns ``(keys (2K,), bodies, params with leading axis
    2K, sim)``; ``params`` supplies the world (friction, noise...), the
    object is Table 1's; ``sim``: :func:`sim_config` of the evolution."""
    length, mass = TABLE1_OBJECT
    p = params.replace(obj_length=jnp.float32(length), obj_mass=jnp.float32(mass),
                       success_distance=jnp.float32(100.0))
    force = COUNTER_FACTOR * (p.push_force + p.mu_object * p.obj_mass * p.gravity)
    per = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (2 * k,) + jnp.shape(x)), p)
    per = per.replace(counter_force=jnp.where(jnp.arange(2 * k) >= k, force, 0.0).astype(jnp.float32))
    one = scenarios.single_start(p, sim)
    bodies = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (2 * k,) + x.shape), one)
    keys = jax.random.split(jax.random.fold_in(key, KEY_TAG), 2 * k)
    return keys, bodies, per, sim


def traces(key: jax.Array, pop: jnp.ndarray, params: SimParams, cfg, k: int, mask=None):
    """Every genotype of ``pop`` (P, 165) on the generation's :func:`trials`
    (``k`` of each kind; ``cfg`` the EvoConfig, for its solver settings;
    ``mask``: ablated inputs), as one batch-minor batch (trial ``g * 2K +
    e``). Returns ``(touch (T, P*2K) bool, face, along m, dt s (P*2K,))`` per
    control step, the robot's contact with the object."""
    keys, bodies, per, sim = trials(key, params, k, sim_config(cfg))
    sim = parallel.resolve_unroll(sim, pop.shape[0] * 2 * k * cfg.runs)  # the runs are vmapped copies of this call
    seeds, world, pm, th = population_inputs(keys, bodies, pop, per, sim, cfg.policy(), params_batched=True)
    _, _, _, _, tr = simulate(seeds, world, th, pm, sim, cfg.policy(), STEPS_60S, "events", mask)
    face, along = faces(tr["rx"][:, 0], tr["ry"][:, 0], tr["ox"], tr["oy"], tr["oth"], pm.obj_length, pm.obj_width)
    return tr["touch_object"][:, 0], face, along, pm.dt


def scores(key: jax.Array, pop: jnp.ndarray, params: SimParams, cfg, k: int, mask=None) -> jnp.ndarray:
    """(P,) contrast of every genotype of ``pop`` (P, 165) on the
    generation's :func:`trials` (:func:`traces`, ``k`` of each kind): the
    share of its static trials with a Table 1 event minus the share of its
    non-static ones."""
    count = first_long_side_events(*traces(key, pop, params, cfg, k, mask)).reshape(pop.shape[0], 2 * k)
    hit = (count >= 1).astype(jnp.float32)
    return jnp.mean(hit[:, :k], 1) - jnp.mean(hit[:, k:], 1)
