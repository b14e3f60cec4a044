"""config.py: the static SimConfig, the traced SimParams, and the checks of both."""

import math

import numpy as np
import pytest

from jaxtransport.config import (GRAVITY, GROUND_TORQUE, PUSH_FORCE_RATIO, ConfigError, SimConfig, check_world,
                                 default_params, noiseless, world_text)


def test_push_force_is_derived_from_the_object_friction():
    p = default_params()
    assert float(p.push_force) == pytest.approx(PUSH_FORCE_RATIO * 0.5 * GRAVITY, rel=1e-6)
    assert float(p.lateral_force) == float(p.push_force)  # the lateral grip defaults to F_r
    q = default_params(mu_object=0.4)
    assert float(q.push_force) == pytest.approx(PUSH_FORCE_RATIO * 0.4 * GRAVITY, rel=1e-6)
    r = default_params(push_force=1.0)
    assert float(r.push_force) == 1.0 and float(r.lateral_force) == 1.0
    # the thin bar's end-push threshold (sqrt 2 - 1) mu m g fixes the torque cap
    assert GROUND_TORQUE == pytest.approx(1 / math.sqrt(2 + 2 * math.sqrt(2)))


@pytest.mark.parametrize("changes, message", [
    (dict(friction=0.3), "unknown parameter"),
    (dict(obj_mass=-1.0), "obj_mass must be positive"),
    (dict(mu_contact=float("nan")), "mu_contact must be non-negative"),
    (dict(wheel_base=0.2), "wheel_base must not exceed"),
])
def test_non_physical_parameters_are_refused(changes, message):
    with pytest.raises(ConfigError, match=message):
        default_params(**changes)


def test_sim_config_validates_its_fields():
    assert SimConfig().validate().n_robots == 4
    assert SimConfig().replace(n_robots=64).n_robots == 64
    for changes, message in ((dict(n_robots=65), "n_robots must be <= 64"), (dict(ground="grid"), "ground must be"),
                             (dict(counter_rule="always"), "counter_rule"), (dict(substeps=0), "substeps")):
        with pytest.raises(ConfigError, match=message):
            SimConfig().replace(**changes)
    assert hash(SimConfig()) == hash(SimConfig())  # static: a dict key of compiled programs
    # the points model on a shape's grid converges only with 4 sweeps or more (docs/MODEL.md section 10)
    from jaxtransport.world import shapes

    disc = shapes.parse("disc:0.15")
    with pytest.raises(ConfigError, match="friction_passes >= 4 on a shape, got 1"):
        SimConfig(shape=disc, ground="points").validate()
    assert SimConfig(shape=disc, ground="points", friction_passes=4).validate().friction_passes == 4
    assert SimConfig(shape=disc).validate().ground == "ellipse"  # the default model takes any shape


def test_world_overrides_are_checked_and_sorted():
    assert list(check_world({"mu_contact": 0.35, "flow_noise": 0.05})) == ["flow_noise", "mu_contact"]
    assert world_text({"flow_noise": 0.05, "mu_contact": 0.35}) == "flow_noise = 0.05, mu_contact = 0.35"
    with pytest.raises(ConfigError, match="obj_mass is set by the protocol"):
        check_world({"obj_mass": 0.7})
    with pytest.raises(ConfigError, match="only scalar"):
        check_world({"ext_force": 1.0})
    with pytest.raises(ConfigError, match="must be numbers"):
        check_world({"mu_contact": "x"})


def test_noiseless_zeroes_every_noise_and_nothing_else():
    p, q = default_params(), noiseless(default_params())
    for name in ("ir_noise", "camera_noise", "flow_noise", "motor_noise"):
        assert float(getattr(q, name)) == 0.0 and float(getattr(p, name)) > 0.0
    np.testing.assert_array_equal(q.obj_mass, p.obj_mass)
