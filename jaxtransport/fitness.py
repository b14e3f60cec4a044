"""Trial fitness F_e = f1 + f2 - f3 (MODEL.md section 4).

* f1 = sum over robots of (1 - d_r), d_r the robot-object centroid distance
  (m) at the end of the trial, set to 0 when below 0.2 m;
* f2 = object displacement (m);
* f3 = t / T, t the steps used (fewer when the trial ended early at 2 m).
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxtransport.rollout import TrialState

NEAR = 0.2  # m: a robot this close to the object centre counts as d_r = 0


def components(robot_pos, obj_pos, obj_start, steps, max_steps: int) -> jnp.ndarray:
    """(f1, f2, f3) from the end of a trial: ``robot_pos`` (..., N, 2),
    ``obj_pos`` and ``obj_start`` (..., 2) in m, ``steps`` (...) control steps
    used. Shape (..., 3)."""
    d = jnp.linalg.norm(robot_pos - obj_pos[..., None, :], axis=-1)  # (..., N)
    d = jnp.where(d < NEAR, 0.0, d)
    f1 = jnp.sum(1.0 - d, -1)
    f2 = jnp.linalg.norm(obj_pos - obj_start, axis=-1)
    f3 = jnp.asarray(steps).astype(jnp.float32) / max_steps
    return jnp.stack([f1, f2, f3], -1)


def fitness_components(final: TrialState, max_steps: int) -> jnp.ndarray:
    """(f1, f2, f3) of final trial state(s): shape (..., 3), any leading batch axes."""
    b = final.bodies
    return components(b.robot_pos, b.obj_pos, final.obj_start, final.steps, max_steps)


def trial_fitness(final: TrialState, max_steps: int) -> jnp.ndarray:
    """Fitness F_e = f1 + f2 - f3 of final trial state(s); any leading batch axes."""
    f = fitness_components(final, max_steps)
    return f[..., 0] + f[..., 1] - f[..., 2]
