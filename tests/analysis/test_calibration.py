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


@pytest.mark.slow
@pytest.mark.parametrize("spec", ["disc:0.1", "l-shape:0.3,0.2,0.06"])
def test_shape_calibration_passes(spec):
    """A disc (analytic: mu M g through the centre, the rim push against the
    reference) and an L (convex parts, a concave corner): every check of
    ``calibrate --object`` passes (MODEL.md section 10)."""
    from jaxtransport.world import shapes

    checks = calibration.check_shape(SimConfig(), shapes.parse(spec), groups=(2, 3))
    failed = [c for c in checks if not c.passed]
    assert not failed, "\n".join(f"{c.name}: {c.measured} (required {c.required})" for c in failed)
    assert sum(c.name.startswith("least force") for c in checks) == (3 if spec.startswith("disc") else 5)


def test_shape_push_cases_and_columns():
    """The probe pushes of a shape lie on its outline (or at its mass
    centre), and a column's first robot just touches a face straight
    through the mass centre."""
    import numpy as np

    from jaxtransport.world import shapes

    for spec in ("disc:0.1", "t-shape:0.3,0.2,0.06", "cross:0.3,0.06", "polygon:0.2,0;-0.1,0.15;-0.1,-0.12"):
        s = shapes.parse(spec)
        for label, point, direction in calibration.push_cases(s):
            if "mass centre" in label:
                assert point == (0.0, 0.0)
            else:
                _, _, pen = shapes.disc_contact(s, np.array([point[0]]), np.array([point[1]]), 0.0, np)
                assert abs(float(np.max(pen))) < 1e-9, (spec, label)  # on the boundary
        u, t = calibration.column_line(s, 0.037)
        _, _, pen = shapes.disc_contact(s, np.array([t * u[0]]), np.array([t * u[1]]), 0.037, np)
        assert abs(float(np.max(pen))) < 1e-6 and abs(np.linalg.norm(u) - 1) < 1e-12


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
