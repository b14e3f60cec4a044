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
