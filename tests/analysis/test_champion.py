"""analysis/champion.py: the rounds of champion selection (the Fig. 2a round's count of conditions at
the threshold)."""

import dataclasses

import numpy as np

from jaxtransport import ctrnn
from jaxtransport.analysis import champion, grid


def test_grid_round_counts_conditions_at_the_threshold(monkeypatch):
    """The third round's count: a condition is met at >= threshold x trials
    successes (8 of 10 at 0.8 is met, 7 is not), summed per genotype."""
    conds = grid.fig2a_conditions((3,))
    table = {0: [8, 7, 10, 0], 1: [9, 9, 9, 2]}  # genotype -> successes per condition (10 trials)
    seen = []

    def fake_grid(g, groups, trials, seed, steps, record_events=True, sim=None, mask=None, world=None, progress=None,
                  policy=None):
        seen.append((groups, trials, seed, steps, record_events))
        k = int(np.asarray(g)[0])
        return [grid.ConditionResult(c, trials, s, 0, 5, None, 0.1 * s, None) for c, s in zip(conds, table[k])]

    monkeypatch.setattr(champion, "evaluate_grid", fake_grid)
    cc = champion.ChampionConfig(groups=(3,), steps=30, seed=4, grid_finalists=2, grid_finalist_trials=10)
    genos = np.zeros((2, ctrnn.N_GENES), np.float32)
    genos[1, 0] = 1
    met, succ, disp, per = champion.grid_round(genos, cc)
    assert met.tolist() == [2, 3] and succ.tolist() == [25, 29] and per.tolist() == [table[0], table[1]]
    np.testing.assert_allclose(disp, [0.625, 0.725])  # mean over conditions of 0.1 x successes
    assert seen[0] == ((3,), 10, 6, 30, False)  # seed + 2, the champion's steps, no events
    met, _, _, _ = champion.grid_round(genos, dataclasses.replace(cc, grid_threshold=0.9))
    assert met.tolist() == [1, 3]
    monkeypatch.undo()
    # the real round (4 conditions of 3 robots): no genotype moves the object 1 m in 10 steps
    done = []
    real = champion.grid_round(genos[:1], dataclasses.replace(cc, steps=10, grid_finalist_trials=2),
                               progress=done.append)
    assert real[0].tolist() == [0] and real[1].tolist() == [0] and real[3].shape == (1, 4)
    assert sum(done) == 4 * 2  # every trial of the round reported
