"""The reference integral of least moving forces against closed forms: a
thin bar's end push (sqrt 2 - 1), the push through the mass centre (1 for
any shape), and a disc's rim push against a one-dimensional search over the
centre of rotation with the disc's mean distance by polar quadrature."""

import math

import numpy as np
import pytest

from jaxtransport.analysis import friction
from jaxtransport.world import shapes


def test_thin_bar_end_and_centre_pushes():
    bar = shapes.parse("polygon:-0.2,-0.002;0.2,-0.002;0.2,0.002;-0.2,0.002")
    assert friction.least_force(bar, (0.2, 0.0), (0.0, 1.0)) == pytest.approx(math.sqrt(2) - 1, rel=2e-3)
    assert friction.least_force(bar, (0.0, 0.0), (0.0, 1.0)) == pytest.approx(1.0, rel=1e-4)


def test_a_push_through_the_mass_centre_takes_mu_m_g_for_any_shape():
    tri = shapes.parse("polygon:0.2,0;-0.1,0.15;-0.1,-0.12")
    for d in ((1.0, 0.0), (0.3, -1.0)):
        assert friction.least_force(tri, (0.0, 0.0), d) == pytest.approx(1.0, rel=1e-4)


def _disc_rim_push(radius: float) -> float:
    """A tangential push at the rim (R, 0) along +y: the disc turns about a
    point (c, 0); the force needed is mean |x - c| / (R - c) (per mu m g),
    least over c. Mean distance by polar quadrature (a 2D integral, not the
    reference's sampling), minimised by golden section."""
    rr = (np.arange(400) + 0.5) / 400 * radius
    aa = (np.arange(720) + 0.5) / 720 * 2 * np.pi
    r, a = np.meshgrid(rr, aa, indexing="ij")
    x, y, w = r * np.cos(a), r * np.sin(a), r  # area element r dr da

    def ratio(c):
        return float((np.hypot(x - c, y) * w).sum() / w.sum() / (radius - c))

    lo, hi = -3 * radius, 0.999 * radius
    g = (math.sqrt(5) - 1) / 2
    for _ in range(80):
        m1, m2 = hi - g * (hi - lo), lo + g * (hi - lo)
        lo, hi = (lo, m2) if ratio(m1) < ratio(m2) else (m1, hi)
    return ratio((lo + hi) / 2)


def test_disc_rim_push_matches_the_centre_of_rotation_search():
    d = shapes.parse("disc:0.1")
    expected = _disc_rim_push(0.1)
    assert 0.5 < expected < 0.55
    assert friction.least_force(d, (0.1, 0.0), (0.0, 1.0)) == pytest.approx(expected, rel=3e-3)
