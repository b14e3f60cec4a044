"""analysis/recording.py: the render configuration's checks and one
recorded trial of scripted pushers."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxtransport import policies
from jaxtransport.analysis.recording import RenderConfig, record_trial
from jaxtransport.config import ConfigError


@pytest.mark.parametrize("changes, message", [
    (dict(n_robots=65), "--groups must be in 1..64"),
    (dict(side="top"), "--side must be"),
    (dict(n_robots=3, robot=3), "--robot must be in 0..2"),
    (dict(steps=0), "--steps"),
])
def test_render_config_refuses_bad_values(changes, message):
    with pytest.raises(ConfigError, match=message):
        RenderConfig(**changes).validate()


def test_a_recorded_trial_of_scripted_pushers():
    rc = RenderConfig(n_robots=2, steps=6, side="long")
    assert rc.obj_mass == pytest.approx(0.3)  # 150 g per robot
    params, final, trace = record_trial(jnp.ones(2), rc, policy=policies.CONSTANT)
    assert float(params.obj_mass) == pytest.approx(0.3) and float(params.success_distance) == pytest.approx(1.0)
    assert trace.robot_pos.shape == (6, 2, 2) and trace.inputs.shape == (6, 2, 15)  # the full record
    np.testing.assert_array_equal(trace.wheels, 1.0)  # the scripted pushers' commands
    assert int(final.steps) == 6 and not bool(final.done)
    assert np.all(np.isfinite(trace.obj_pos)) and trace.touch_object.dtype == bool
