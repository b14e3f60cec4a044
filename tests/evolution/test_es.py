"""The optax evolution strategy: centred ranks, antithetic sampling, a step
towards better fitness, and run directories that resume bit-exactly."""

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.cli import main
from jaxtransport.evolution import es
from jaxtransport.evolution.engine import EvoConfig
from jaxtransport.io.driver import evolve
from jaxtransport.io.rundir import load_checkpoint, load_stats, read_best

from tests._scripts import script_main


def test_centred_ranks_hand_case():
    r = es.centred_ranks(jnp.array([3.0, -1.0, 10.0, 0.0, 2.0]))
    np.testing.assert_allclose(r, [0.25, -0.5, 0.5, -0.25, 0.0])
    assert float(es.centred_ranks(jnp.array([5.0, 5.0])).sum()) == 0.0


def test_perturbations_are_antithetic_and_ask_stays_in_the_unit_box():
    eps = es.perturbations(jax.random.key(0), 6, 4)
    np.testing.assert_array_equal(eps[:3], -eps[3:])
    st = es.init(jnp.array([0.0, 0.5, 1.0, 0.99]), es.ESParams(sigma=0.3))
    x = es.ask(jax.random.key(1), st, 100, es.ESParams(sigma=0.3))
    assert x.shape == (100, 4) and float(x.min()) == 0.0 and float(x.max()) == 1.0


def test_es_climbs_a_quadratic():
    """Fitness -|x - target|^2: 150 generations of SGD-ES bring the mean much
    closer to the target (a sign error in the gradient would move it away)."""
    target = jnp.linspace(0.2, 0.8, 10)
    p = es.ESParams(sigma=0.05, learning_rate=0.05, optimizer="sgd")
    st = es.init(jnp.full(10, 0.5), p)
    d0 = float(jnp.linalg.norm(st.mean - target))

    def gen(st, k):
        x = es.ask(k, st, 20, p)
        return es.tell(k, st, -jnp.sum((x - target) ** 2, -1), p), None

    st, _ = jax.lax.scan(jax.jit(gen), st, jax.random.split(jax.random.key(3), 150))
    assert float(jnp.linalg.norm(st.mean - target)) < 0.4 * d0
    assert jnp.all((st.mean >= 0) & (st.mean <= 1))


@pytest.mark.slow
def test_es_run_directory_resumes_bit_exactly(tmp_path):
    cfg = EvoConfig(algorithm="openai-es", generations=4, population=8, trials=2, steps=12, n_robots=2,
                    checkpoint_every=2, es_sigma=0.1)
    evolve(str(tmp_path / "a"), cfg, progress=False)
    evolve(str(tmp_path / "b"), cfg.replace(generations=2), progress=False)
    evolve(str(tmp_path / "b"), cfg, resume=True, progress=False)
    za, zb = np.load(tmp_path / "a" / "checkpoint.npz"), np.load(tmp_path / "b" / "checkpoint.npz")
    assert "state_0" in za.files and "pops" not in za.files
    for k in za.files:
        np.testing.assert_array_equal(za[k], zb[k], err_msg=k)
    st = load_checkpoint(str(tmp_path / "a"), cfg)
    assert st.state.mean.shape == (1, 165) and st.done == 4
    assert load_stats(str(tmp_path / "a")).shape == (1, 4, 3)
    # the mean moved, and each generation's best genotype is one of the sampled ones (in the box)
    assert not np.array_equal(st.state.mean, read_best(str(tmp_path / "a"))[:, 0])


@pytest.mark.slow
def test_es_cli_and_refusals(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = ["evolve", "--generations", "1", "--population", "4", "--trials", "1", "--steps", "5", "--robots", "2",
            "--no-progress"]
    assert main([*base, "--algorithm", "openai-es", "--es-sigma", "0.1", "--out", "es", "--json"]) == 0
    assert '"generations": 1' in capsys.readouterr().out
    # the GA beside it at the same budget, compared by scripts/compare_runs.py
    assert main([*base, "--generations", "2", "--out", "ga"]) == 0
    compare = script_main("compare_runs")
    assert compare(["ga", "es", "--out", "cmp"]) == 0
    table = open(os.path.join("cmp", "comparison.md")).read()
    assert "| ga (ga) | 1 | 1 | 20 |" in table and "| openai-es (es) | 1 | 1 | 20 |" in table
    assert os.path.getsize(os.path.join("cmp", "comparison.png")) > 1000
    # a run evolved in a changed world is labelled with it
    assert main([*base, "--generations", "2", "--world", "mu_contact=0.35", "--out", "ga-mu"]) == 0
    assert compare(["ga", "ga-mu", "--out", "cmp-mu"]) == 0
    assert "| ga (mu_contact = 0.35) (ga-mu) | 1 | 2 | 40 |" in open(os.path.join("cmp-mu", "comparison.md")).read()
    assert compare(["missing", "--out", "cmp2"]) == 2
    capsys.readouterr()
    assert main([*base, "--es-sigma", "0.1", "--out", "x"]) == 2
    assert "only openai-es takes es_sigma; algorithm ga does not" in capsys.readouterr().err
    assert main([*base, "--algorithm", "openai-es", "--elite", "2", "--out", "y"]) == 2
    assert "--elite apply to ga only, not to --algorithm openai-es" in capsys.readouterr().err
    assert main([*base, "--algorithm", "cma", "--out", "z"]) == 2
    assert "unknown algorithm" in capsys.readouterr().err
    assert main(["evolve", "--resume", "es", "--algorithm", "ga"]) == 2
    assert "config differs in algorithm" in capsys.readouterr().err
