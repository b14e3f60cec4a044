"""Behavioural tests of one genotype (MODEL.md section 5): the single-robot
tests L, H, R (Fig. 2b), static vs non-static (Table 1), and detachment
events per Fig. 2a condition.

All single-robot trials (L, H, R, static, non-static) run as one batch with
per-trial parameters: one robot 0.2 m from the middle of a long face, facing
it, 60 s, on the unbounded plane (C: no walls, so a robot that transports the
L object is not stopped by a wall) and with no termination (the whole 60 s
are observed). In the non-static trials a hand pushes the object against the
robot's heading while the robot pushes it (``SimConfig.counter_push``;
``hand="touching"``: while it touches it, the rule before 0.8.13, see
``SimConfig.counter_rule``): with ``COUNTER_FACTOR`` times the force that
just moves robot and object (``F_r + mu_o m g``), while the object moves
slower than 5 cm/s that way.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import policies, scenarios
from jaxtransport.analysis import events
from jaxtransport.analysis.grid import check_world, evaluate_grid
from jaxtransport.config import SimConfig, default_params
from jaxtransport.rollout import run_batch
# the tests' settings live with the single-robot start so that evolution
# (evolution.contrast) shares them; importable from here as before
from jaxtransport.scenarios import COUNTER_FACTOR, SINGLE_TESTS, STEPS_60S, TABLE1_OBJECT  # noqa: F401
from jaxtransport.struct import stack_trees


def _conditions():
    out = [(name, L, m, False) for name, (L, m) in SINGLE_TESTS.items()]
    out += [("static", *TABLE1_OBJECT, False), ("non-static", *TABLE1_OBJECT, True)]
    return out


def single_robot_tests(genotype, trials: int = 10, seed: int = 0, steps: int = STEPS_60S,
                       sim: SimConfig | None = None, policy=policies.CTRNN, mask=None,
                       world: dict | None = None, hand: str = "pushing") -> dict:
    """Run L, H, R, static and non-static (``trials`` each). Returns, per test,
    per-trial lists: repositioning events (all faces), the Table 1 count
    (first long face, until the other long face is touched), the step at which
    the robot first touched the other long face (-1: never), time in contact
    with the object (s), of it head-on (s: pushing into the face,
    ``events.head_on``), object displacement (m) and rotation (deg).
    ``world``: SimParams overrides (the world the genotype was evolved in,
    or a changed one; :func:`jaxtransport.analysis.grid.check_world`);
    ``hand``: when the non-static test's hand pushes (``SimConfig.counter_rule``)."""
    world = check_world(world)
    theta = jnp.asarray(policies.check_theta(policy, genotype))
    sim = (sim or SimConfig()).replace(n_robots=1, walls=False, counter_push=True, counter_rule=hand)
    conds = _conditions()
    root = jax.random.key(seed)
    keys, params, bodies = [], [], []
    for ci, (_, L, m, push) in enumerate(conds):
        p = default_params(obj_length=L, obj_mass=m, success_distance=100.0, **world)
        if push:
            p = p.replace(counter_force=jnp.float32(COUNTER_FACTOR * float(p.push_force + p.mu_object * m * p.gravity)))
        b = scenarios.single_start(p, sim)
        for t in range(trials):
            keys.append(jax.random.fold_in(jax.random.fold_in(root, ci), t))
            params.append(p)
            bodies.append(b)
    final, tr = run_batch(jnp.stack(keys), stack_trees(bodies), theta, stack_trees(params), sim, policy, steps,
                          record="events", mask=mask, params_batched=True)
    tr = jax.tree_util.tree_map(np.asarray, tr)
    out = {}
    for ci, (name, L, m, push) in enumerate(conds):
        dt = float(params[ci * trials].dt)  # the control step of this test's trials
        rows = {"repositioning": [], "first_long_side": [], "other_side_step": [], "contact_s": [],
                "head_on_s": [], "displacement": [], "rotation_deg": []}
        for t in range(trials):
            i = ci * trials + t
            touch = tr.touch_object[i, :, 0]
            face, along = events.faces(tr.robot_pos[i, :, 0], tr.obj_pos[i], tr.obj_theta[i], L, float(params[i].obj_width))
            rows["repositioning"].append(len(events.repositioning_events(touch, face, along, dt)))
            c = events.first_long_side_count(touch, face, along, dt)
            rows["first_long_side"].append(c["events"])
            rows["other_side_step"].append(c["other_side"])
            rows["contact_s"].append(float(touch.sum() * dt))
            rows["head_on_s"].append(float(events.head_on(touch, face, tr.robot_theta[i, :, 0], tr.obj_theta[i]).sum() * dt))
            rows["displacement"].append(float(np.linalg.norm(tr.obj_pos[i, -1] - np.asarray(bodies[i].obj_pos))))
            rows["rotation_deg"].append(float(np.degrees(abs(tr.obj_theta[i, -1] - float(bodies[i].obj_theta)))))
        out[name] = {"length": L, "mass": m, "counter_push": push, "dt": dt, **rows}
    return out


def summarize(tests: dict, dt: float | None = None) -> list[dict]:
    """One row per test: means and counts of the per-trial lists; times in
    seconds from each test's ``dt`` (``dt``, else the default control step,
    for results saved without it)."""
    rows = []
    for name, d in tests.items():
        dt_s = d.get("dt", dt if dt is not None else float(default_params().dt))
        rep = np.asarray(d["repositioning"])
        contact = float(np.sum(d["contact_s"]))
        first = np.asarray(d["first_long_side"])
        other = np.asarray(d["other_side_step"])
        reached = other >= 0
        rows.append({
            "test": name,
            "object": f"{100 * d['length']:.0f} cm / {1000 * d['mass']:.0f} g",
            "trials": len(rep),
            "contact_s_mean": float(np.mean(d["contact_s"])),
            # the share of the contact time spent pushing into the face (None:
            # no contact, or a result saved before 0.8.13 without head_on_s)
            "head_on_share": float(np.sum(d["head_on_s"]) / contact) if "head_on_s" in d and contact > 0 else None,
            "repositioning_mean": float(rep.mean()),
            "repositioning_median": float(np.median(rep)),
            "first_long_side_mean": float(first.mean()),
            # trials with no repositioning event on the first long side (named
            # trials_without_repositioning before 0.8.11: saved files keep that)
            "trials_none_on_first_long_side": int((first == 0).sum()),
            "reached_other_side": int(reached.sum()),
            "time_to_other_side_s": float(other[reached].mean() * dt_s) if reached.any() else None,
            "displacement_mean": float(np.mean(d["displacement"])),
        })
    return rows


def detachments_per_condition(genotype, groups=(3, 4, 5, 6), trials: int = 10, seed: int = 0, **kw):
    """Detachment events per trial in every Fig. 2a condition (evaluate_grid
    with events recorded; ``kw`` as for it: ``mask``, ``world``, ...)."""
    return evaluate_grid(genotype, groups=groups, trials=trials, seed=seed, record_events=True, **kw)
