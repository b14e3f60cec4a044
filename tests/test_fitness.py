"""F_e = f1 + f2 - f3 on hand-computed final states."""

import jax.numpy as jnp
import pytest

from jaxtransport.config import SimConfig
from jaxtransport.fitness import fitness_components, trial_fitness
from jaxtransport.rollout import TrialState
from jaxtransport.world.bodies import make_bodies


def _state(robots, obj, start, steps):
    cfg = SimConfig(n_robots=len(robots))
    b = make_bodies(robots, [0.0] * len(robots), obj, 0.0, cfg)
    return TrialState(bodies=b, flow=jnp.zeros((len(robots), 2)), obj_start=jnp.asarray(start, jnp.float32),
                      steps=jnp.int32(steps), done=jnp.bool_(False))


def test_components_by_hand():
    # object moved from (0, 0) to (0.3, 0.4): f2 = 0.5; robots at 0.1 m (counts as 0), 0.5 m and 1.5 m
    s = _state([[0.3, 0.5], [0.8, 0.4], [0.3, 1.9]], [0.3, 0.4], [0.0, 0.0], 450)
    f1, f2, f3 = (float(x) for x in fitness_components(s, 900))
    assert f1 == pytest.approx((1 - 0.0) + (1 - 0.5) + (1 - 1.5))  # a far robot costs fitness
    assert f2 == pytest.approx(0.5)
    assert f3 == pytest.approx(0.5)
    assert float(trial_fitness(s, 900)) == pytest.approx(f1 + f2 - f3)


def test_the_near_threshold():
    a = _state([[0.199, 0.0]], [0.0, 0.0], [0.0, 0.0], 900)
    b = _state([[0.201, 0.0]], [0.0, 0.0], [0.0, 0.0], 900)
    fa, fb = float(trial_fitness(a, 900)), float(trial_fitness(b, 900))
    assert fa == pytest.approx(1.0 - 1.0)  # d < 0.2 m counts as 0: f1 = 1, f3 = 1
    assert fb == pytest.approx(1.0 - 0.201 - 1.0, abs=1e-6)
