"""Saint-Venant torsion of bond faces (usdfracture.mechanics.torsion) against the closed forms of elasticity."""
import numpy as np
import pytest

from usdfracture.mechanics.torsion import torsion_section


def _regular(n, r=1.0):
    """Area and perimeter of a regular n-gon of circumradius r."""
    return 0.5 * n * r * r * np.sin(2 * np.pi / n), 2 * n * r * np.sin(np.pi / n)


@pytest.mark.parametrize("a, b, beta, alpha", [(1, 1, 0.141, 0.208), (3, 1, 0.263, 0.267), (10, 1, 0.312, 0.312)])
def test_rectangles_have_the_tabled_torsion_constant_and_modulus(a, b, beta, alpha):
    """Timoshenko & Goodier, Theory of Elasticity, table of sec. 109: J = beta a b^3, W = alpha a b^2."""
    j, w = torsion_section(np.array([a * b * 0.04]), np.array([2 * (a + b) * 0.2]))  # sides of 0.2 b
    assert j[0] == pytest.approx(beta * a * b**3 * 0.2**4, rel=5e-3)
    assert w[0] == pytest.approx(alpha * a * b**2 * 0.2**3, rel=5e-3)


def test_a_thin_l_section_twists_as_its_unrolled_strip():
    """Equal legs a, thickness t: J = (2 a - t) t^3 / 3 and W = J / t for thin open sections."""
    a, t = 1.0, 0.05
    j, w = torsion_section(np.array([(2 * a - t) * t]), np.array([4 * a]))
    length = 2 * a - t
    assert j[0] == pytest.approx(length * t**3 / 3, rel=0.05)
    assert w[0] == pytest.approx(length * t**2 / 3, rel=0.05)


def test_round_faces_approach_the_circle_and_triangles_stay_on_the_safe_side():
    area, perimeter = _regular(128)
    j, w = torsion_section(np.array([area]), np.array([perimeter]))
    assert j[0] == pytest.approx(np.pi / 2, rel=0.01) and w[0] == pytest.approx(np.pi / 2, rel=0.01)
    # equilateral triangle of side s: J = sqrt(3) s^4 / 80, W = s^3 / 20 (exact)
    j, w = torsion_section(np.array([np.sqrt(3) / 4]), np.array([3.0]))
    assert 0.85 < w[0] / (1 / 20) < 1.0 and 0.7 < j[0] / (np.sqrt(3) / 80) < 1.0
    # a polygon's torsion never exceeds the polar moment's J nor the circle's of its area
    for n in (4, 5, 6, 8, 12):
        area, perimeter = _regular(n)
        j, w = torsion_section(np.array([area]), np.array([perimeter]))
        assert j[0] <= area**2 / (2 * np.pi) + 1e-12 and w[0] <= area**1.5 / (2 * np.sqrt(np.pi)) + 1e-12


def test_no_area_no_torsion():
    j, w = torsion_section(np.array([0.0, 1.0]), np.array([0.0, 4.0]))
    assert j[0] == 0 and w[0] == 0 and j[1] > 0
