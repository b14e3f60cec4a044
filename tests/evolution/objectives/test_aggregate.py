"""evolution/objectives/aggregate.py: the worst-trials mean by hand and in a generation."""

import numpy as np
import pytest

from jaxtransport.config import ConfigError
from jaxtransport.evolution import engine as E, objectives as O

from tests.helpers import FIG2A, _one_generation, fig2a_trials


def test_worst_trials_mean_by_hand():
    """The mean components over the worst k trials by F = f1 + f2 - f3
    (F = 1, 3, 2, 0.5 here: the worst two are trials 3 and 0)."""
    comps = np.array([[[1, 0, 0], [3, 0, 0], [2, 0, 0], [0, 1, 0.5]]], np.float32)
    np.testing.assert_allclose(O.worst_trials_mean(comps, 2), [[0.5, 0.5, 0.25]])
    np.testing.assert_allclose(O.worst_trials_mean(comps, 1), [[0, 1, 0.5]])
    np.testing.assert_allclose(O.worst_trials_mean(comps, 4), comps.mean(1))
    assert [O.WorstTrials(q).count(FIG2A) for q in (1.0, 0.5, 0.3, 0.01)] == [8, 4, 3, 1]

def test_fitness_worst_averages_the_worst_trials():
    """fitness_worst 0.25 on 8 one-step grid trials: the components are the
    mean over each genotype's two worst trials, each trial run on its own
    here (f1 scaled as the engine does), not over all eight; at 1 they are
    the paper's mean, bit for bit."""
    from jaxtransport import policies
    from jaxtransport.fitness import fitness_components
    from jaxtransport.rollout import run_population

    cfg = FIG2A.replace(fitness_worst=0.25).validate()
    params, key, pop, comp = _one_generation(cfg)
    per_trial = []
    for n, (keys, bodies, tp) in fig2a_trials(key, params, cfg).items():
        final = run_population(keys, bodies, pop, tp, cfg.sim_config().replace(n_robots=n), policies.CTRNN,
                               cfg.steps, None, share=cfg.runs, params_batched=True)
        per_trial.append(np.asarray(fitness_components(final, cfg.steps)) * np.array([4 / n, 1.0, 1.0]))
    per_trial = np.concatenate(per_trial, 1)  # (P, 8, 3)
    f = per_trial[..., 0] + per_trial[..., 1] - per_trial[..., 2]
    worst2 = np.take_along_axis(per_trial, np.argsort(f, 1, kind="stable")[:, :2, None], 1).mean(1)
    np.testing.assert_allclose(comp, worst2, rtol=1e-5, atol=1e-6)
    mean = np.asarray(E.evaluate_generation(key, pop, params, FIG2A))
    np.testing.assert_allclose(mean, per_trial.mean(1), rtol=1e-5, atol=1e-6)
    assert np.all(mean[:, 0] - comp[:, 0] > 0.02)  # the two differ far beyond float rounding
    np.testing.assert_array_equal(mean, np.asarray(E.evaluate_generation(key, pop, params,
                                                                          FIG2A.replace(fitness_worst=1.0))))
    # fitness_mean_share 0.25: a quarter of the mean over all eight, three quarters the worst two
    mixed = np.asarray(E.evaluate_generation(key, pop, params, cfg.replace(fitness_mean_share=0.25).validate()))
    np.testing.assert_allclose(mixed, 0.75 * worst2 + 0.25 * per_trial.mean(1), rtol=1e-5, atol=1e-6)
    for bad in (0.0, 1.5, -0.5):
        with pytest.raises(ConfigError, match="fitness_worst must be in"):
            FIG2A.replace(fitness_worst=bad).validate()
    for bad in (-0.1, 1.0):
        with pytest.raises(ConfigError, match="fitness_mean_share must be in"):
            cfg.replace(fitness_mean_share=bad).validate()
    with pytest.raises(ConfigError, match="it needs fitness_worst < 1"):
        FIG2A.replace(fitness_mean_share=0.2).validate()
