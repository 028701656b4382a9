"""The thesis' trajectory planner (docs/position_force.md, "Path primitives" to "Timing law")."""

from __future__ import annotations

import numpy as np
import pytest

from fpgym.controllers.planner import Circle, Line, axis_angle, cubic, cubic_coefficients, orientation, rotation


@pytest.mark.parametrize("ti, tf, sf", [(0.0, 2.0, 0.1), (11.4, 15.4, 0.05), (3.0, 3.5, -0.2)])
def test_cubic_boundary_conditions(ti: float, tf: float, sf: float) -> None:
    assert cubic(ti + 1e-12, ti, tf, sf)[0] == pytest.approx(0.0, abs=1e-9)
    a0, a1, a2, a3 = cubic_coefficients(ti, tf, sf)
    s = lambda t: a0 + a1 * t + a2 * t**2 + a3 * t**3  # noqa: E731
    ds = lambda t: a1 + 2 * a2 * t + 3 * a3 * t**2  # noqa: E731
    assert s(ti) == pytest.approx(0.0, abs=1e-9) and s(tf) == pytest.approx(sf, abs=1e-9)
    assert ds(ti) == pytest.approx(0.0, abs=1e-9) and ds(tf) == pytest.approx(0.0, abs=1e-9)
    assert max(abs(cubic(t, ti, tf, sf)[1]) for t in np.linspace(ti, tf, 101)) == pytest.approx(
        1.5 * abs(sf) / (tf - ti), rel=1e-3
    )


def test_printed_a2_is_wrong_when_ti_is_not_zero() -> None:
    """docs/position_force.md, "Timing law": with the printed a2 = 3(tf − ti)sf/T³, ti = 11.4 s, tf = 15.4 s: s(ti) =
    −6.9 instead of 0."""
    ti, tf, sf = 11.4, 15.4, 0.05
    a0, a1, _, a3 = cubic_coefficients(ti, tf, sf)
    printed_a2 = 3 * (tf - ti) * sf / (tf - ti) ** 3
    assert a0 + a1 * ti + printed_a2 * ti**2 + a3 * ti**3 == pytest.approx(-6.945, abs=1e-3)


def test_line_and_circle() -> None:
    line = Line((0.0, 0.0, 0.0), (0.0, 0.3, 0.4))
    assert line.length_m == pytest.approx(0.5)
    assert np.allclose(line(0.5)[0], [0.0, 0.3, 0.4])
    circle = Circle((0.6, 0.0, 0.2), (0.5, 0.0, 0.2), (0.0, 0.0, 1.0), np.pi)
    assert np.allclose(circle(0.0)[0], [0.6, 0.0, 0.2])
    assert np.allclose(circle(circle.length_m)[0], [0.4, 0.0, 0.2])
    eps = 1e-6
    for path, s in ((circle, 0.1), (line, 0.2)):
        assert np.allclose(path(s)[1], (path(s + eps)[0] - path(s - eps)[0]) / (2 * eps), atol=1e-6)
    with pytest.raises(ValueError):
        Circle((0.6, 0.0, 0.2), (0.5, 0.0, 0.2), (1.0, 0.0, 0.0), 1.0)(0.0)


@pytest.mark.parametrize("angle", [0.0, 0.3, 1.1, np.pi - 1e-9, np.pi])
def test_axis_angle_round_trip(angle: float) -> None:
    r_i = rotation(np.array([0.6, 0.0, 0.8]), 0.7)
    axis = np.array([0.0184, 0.5345, 0.845])
    axis /= np.linalg.norm(axis)
    r_f = r_i @ rotation(axis, angle)
    k, theta = axis_angle(r_i, r_f)
    assert theta == pytest.approx(angle, abs=1e-6)
    assert np.allclose(orientation(r_i, k, theta), r_f, atol=1e-6)
