"""cli/calibrate.py: ``jaxtransport calibrate`` refuses bad input in one
line (exit 2); the checks themselves: tests/analysis/test_calibration.py."""

import pytest


@pytest.mark.parametrize("argv, message", [
    (["calibrate", "--groups", "1,3"], "--groups sizes must be in 2..64, got [1]"),
    (["calibrate", "--groups", "65"], "--groups sizes must be in 2..64, got [65]"),
    (["calibrate", "--world", "obj_mass=1"], "obj_mass is set"),
    (["calibrate", "--world", "mu_contact=-1"], "mu_contact must be non-negative"),
    (["calibrate", "--object", "polygon:0,0;0,1;1,0"], "vertices are clockwise"),
    (["calibrate", "--object", "polygon:0,0;1,0;1,1;0.9,0.2;0,1"], "not convex"),
    (["calibrate", "--object", "polygon:0,0;1,0;2,0;1,1"], "three vertices in a line"),
    (["calibrate", "--object", "cylinder:1"], "KIND one of"),
    (["calibrate", "--object", "disc:0.1", "--world", "obj_mass=1"], "obj_mass is set"),
])
def test_calibrate_refuses_bad_input(refused, argv, message):
    refused(argv, message)
