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


def test_pivot_constant():
    assert abs(calibration.PIVOT - 0.41421356) < 1e-6


def test_robots_push_robots():
    """A second row behind the first passes its force on (the 5-6 robots /
    30 cm conditions need it); the front row alone cannot move the mass."""
    c = calibration.check_chains(SimConfig())
    assert len(c) == 3 and all(x.passed for x in c), c
    assert c[0].measured > 1.0 and c[1].measured < 0.01
