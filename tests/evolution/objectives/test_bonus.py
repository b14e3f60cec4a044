"""evolution/objectives/bonus.py: the Table 1 bonus term's gate, cap and refusals, by hand."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport.config import ConfigError
from jaxtransport.evolution import engine as E


@pytest.mark.parametrize("changes,msg", [
    (dict(table1_trials=-1), "table1_trials must be >= 0"),
    (dict(table1_trials=2, table1_weight=0.0), "table1_weight must be > 0"),
    (dict(table1_weight=1.0), "needs table1_trials > 0"),
    (dict(table1_trials=2, table1_gate=-0.5), "table1_gate must be >= 0 m"),
    (dict(table1_gate=1.0), "table1_gate gates the Table 1 bonus: it needs table1_trials > 0"),
    (dict(table1_trials=2, table1_cap=-0.25), r"table1_cap must be in \[0, 1\]"),
    (dict(table1_trials=2, table1_cap=1.5), r"table1_cap must be in \[0, 1\]"),
    (dict(table1_cap=0.5), "table1_cap caps the Table 1 contrast: it needs table1_trials > 0"),
])
def test_config_errors(changes, msg):
    with pytest.raises(ConfigError, match=msg):
        E.EvoConfig().replace(**changes).validate()

def test_gate_scales_the_bonus_by_displacement():
    """Hand-computed: W = 0.5, D = 1 m; contrast 1 with f2 0 earns nothing,
    0.5 with f2 0.5 m a quarter, -1 with f2 2 m the whole (negative) bonus."""
    c = jnp.array([1.0, 0.5, -1.0, 1.0])
    comp = jnp.array([[4.0, 0.0, 1.0], [4.0, 0.5, 1.0], [4.0, 2.0, 0.5], [4.0, 1.0, 1.0]])
    gated = E.EvoConfig().replace(table1_trials=2, table1_weight=0.5, table1_gate=1.0).validate()
    np.testing.assert_allclose(np.asarray(gated.objective.bonus("table1").bonus(c, comp)), [0.0, 0.125, -0.5, 0.5], atol=1e-7)
    plain = gated.replace(table1_gate=0.0)
    np.testing.assert_allclose(np.asarray(plain.objective.bonus("table1").bonus(c, comp)), [0.5, 0.25, -0.5, 0.5], atol=1e-7)

def test_cap_pays_up_to_the_cap_only():
    """Hand-computed: W = 2, cap 0.5; contrasts 1 and 0.5 both earn the cap's
    1.0, 0.25 earns 0.5, -0.5 costs 1.0; with the gate D = 1 m as well, the
    capped bonus is then scaled by min(1, f2 / D)."""
    c = jnp.array([1.0, 0.5, 0.25, -0.5])
    comp = jnp.array([[4.0, 2.0, 1.0], [4.0, 0.5, 1.0], [4.0, 1.0, 0.5], [4.0, 0.25, 1.0]])
    capped = E.EvoConfig().replace(table1_trials=2, table1_weight=2.0, table1_cap=0.5).validate()
    np.testing.assert_allclose(np.asarray(capped.objective.bonus("table1").bonus(c, comp)), [1.0, 1.0, 0.5, -1.0], atol=1e-7)
    both = capped.replace(table1_gate=1.0)
    np.testing.assert_allclose(np.asarray(both.objective.bonus("table1").bonus(c, comp)), [1.0, 0.5, 0.5, -0.25], atol=1e-7)
    # ranking: the cap is the penalty W x max(0, cap - contrast) less a constant
    penalty = -2.0 * np.maximum(0.0, 0.5 - np.asarray(c))
    np.testing.assert_allclose(np.asarray(capped.objective.bonus("table1").bonus(c, comp)) - 1.0, penalty, atol=1e-7)
