"""cli/calibrate.py: ``jaxtransport calibrate`` refuses bad input in one
line (exit 2); the checks themselves: tests/analysis/test_calibration.py."""

import pytest


@pytest.mark.parametrize("argv, message", [
    (["calibrate", "--groups", "1,3"], "--groups sizes must be in 2..64, got [1]"),
    (["calibrate", "--groups", "65"], "--groups sizes must be in 2..64, got [65]"),
    (["calibrate", "--world", "obj_mass=1"], "obj_mass is set"),
    (["calibrate", "--world", "mu_contact=-1"], "mu_contact must be non-negative"),
])
def test_calibrate_refuses_bad_input(refused, argv, message):
    refused(argv, message)
