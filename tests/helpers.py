"""Small fixtures several test modules share: scripted pushers on the grid,
the physics tests' robot radius, tiny evolution configs."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxtransport import policies
from jaxtransport.analysis import grid
from jaxtransport.evolution import engine as E
from jaxtransport.evolution import objectives as O

PUSH = jnp.ones(2)  # scripted pushers: both wheels at full speed


def _grid(**kw):
    kw.setdefault("steps", 150)
    return grid.evaluate_grid(PUSH, policy=policies.CONSTANT, **kw)


R = 0.037  # the e-puck's radius (m)


def _stack(*b):
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *b)


SMALL = E.EvoConfig(
    runs=2, generations=4, population=8, n_elite=2, n_parents=6, trials=2, steps=20, n_robots=2, checkpoint_every=2
)


FIG2A = E.EvoConfig(runs=1, generations=2, population=4, n_elite=1, n_parents=3, trials=8, steps=1,
                    checkpoint_every=1).replace(trial_set="fig2a", group_sizes=(3, 6))


def fig2a_trials(key, params, cfg):
    """The grid trials of ``cfg``'s trial set."""
    t = cfg.objective.trials
    return O.grid_trials(key, params, cfg, t.grid_trials(cfg), t.groups(cfg))


def _one_generation(cfg):
    """The world, trial key, a random population and its fitness components
    (P, 3) under ``cfg``: one generation's evaluation."""
    params = cfg.sim_params()
    key = jax.random.key(11)
    pop = jax.random.uniform(jax.random.key(0), (cfg.population, 165))
    return params, key, pop, np.asarray(E.evaluate_generation(key, pop, params, cfg))
