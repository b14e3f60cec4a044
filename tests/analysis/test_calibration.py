"""MODEL.md section 6: every calibration check passes with the default config."""

import pytest

from jaxtransport.analysis import calibration
from jaxtransport.config import SimConfig


@pytest.mark.slow
def test_all_calibration_checks_pass():
    checks = calibration.run_all(SimConfig(), groups=(3, 4, 5, 6, 8))
    failed = [c for c in checks if not c.passed]
    assert not failed, "\n".join(f"{c.name}: {c.measured} (required {c.required})" for c in failed)
    assert len(checks) >= 25


@pytest.mark.slow
def test_forces_add_for_32_and_64_robots():
    """Groups up to 64: N robots side by side move 0.95 N F_r/(mu g) and
    leave 1.05 N F_r/(mu g) still (MODEL.md section 6, check 4)."""
    checks = [c for c in calibration.check_pushers(SimConfig(), groups=(32, 64)) if c.name.startswith("forces add")]
    assert len(checks) == 4 and all(c.passed for c in checks), checks


def test_pivot_constant():
    assert abs(calibration.PIVOT - 0.41421356) < 1e-6


def test_robots_push_robots():
    """A second row behind the first passes its force on (the 5-6 robots /
    30 cm conditions need it); the front row alone cannot move the mass."""
    c = calibration.check_chains(SimConfig())
    assert len(c) == 3 and all(x.passed for x in c), c
    assert c[0].measured > 1.0 and c[1].measured < 0.01


def test_checks_run_in_a_changed_world():
    """``world`` reaches every scripted scene: a push force of 4 N (one robot
    then moves 4 / (0.5 g) = 0.815 kg) moves the 600 g H object, which the
    calibrated robot (0.858 N, 0.175 kg) cannot; L still moves."""
    by_name = {c.name: c for c in calibration.check_pushers(SimConfig(), groups=(), world={"push_force": 4.0})}
    h = by_name["H: 30 cm / 600 g, centre/quarter/end push, max displacement (m)"]
    assert not h.passed and h.measured > 0.3, h
    assert by_name["L: 30 cm / 150 g, centre push, displacement (m)"].passed
    calm = {c.name: c for c in calibration.check_pushers(SimConfig(), groups=())}
    assert calm[h.name].passed


def test_run_all_refuses_protocol_fields_and_unknown_names():
    from jaxtransport.config import ConfigError

    with pytest.raises(ConfigError, match="obj_mass is set by each check"):
        calibration.run_all(SimConfig(), groups=(), world={"obj_mass": 1.0})
    with pytest.raises(ConfigError, match="unknown parameter"):
        calibration.run_all(SimConfig(), groups=(), world={"grip": 1.0})
