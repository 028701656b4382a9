"""The torque-split force loop's anti-windup rules that do not cap a genuine drift: a limit out of contact only
(``free_integral_max_ns`` below ``contact_n``) and conditional integration at the drives' limits
(``saturation_hold``), on both backends."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fpgym.controllers.torque_split import TorqueSplitConfig, TorqueSplitController
from fpgym.robots.puma import make_robot

BACKENDS = ("numpy", "compiled")


def _controller(backend: str, **options: float) -> TorqueSplitController:
    return TorqueSplitController(make_robot("paper"), 1e-3, TorqueSplitConfig(backend=backend, **options))


def _step(ctrl: TorqueSplitController, measured_n: float, error_rad: float = 0.0, force_d_n: float = 100.0) -> float:
    """One force-controlled step at the robot's work pose, at rest, ``error_rad`` off its reference on every joint;
    returns the integral after it."""
    q = np.asarray(ctrl.robot.ik_seed, dtype=float)
    z = np.zeros(6)
    ctrl(q + error_rad, z, z, q, z, z, z, force_d_n, force_control=True, force_measured_n=measured_n)
    return ctrl.force_integral


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_integral_is_limited_in_the_air_and_free_in_contact(backend: str) -> None:
    """Out of contact (the reading below ``contact_n``) the integral stops at ±``free_integral_max_ns``; in contact
    it passes that limit (a drift is not capped); without the option it passes it in the air too (the test can
    fail)."""
    limited = _controller(backend, free_integral_max_ns=0.02, contact_n=2.0)
    free = _controller(backend)
    for _ in range(400):  # 0.4 s at 100 N of error: 40 N·s unlimited
        air = _step(limited, measured_n=0.0)
        unlimited = _step(free, measured_n=0.0)
    assert air == pytest.approx(0.02, abs=1e-12)
    assert unlimited > 0.3
    for _ in range(100):  # in contact at 50 N of error: 0.1 s → +5 N·s
        touching = _step(limited, measured_n=50.0)
    assert touching == pytest.approx(0.02 + 100 * 1e-3 * 50.0, rel=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_integral_is_held_while_a_drive_saturates(backend: str) -> None:
    """With ``saturation_hold`` the integral does not grow in magnitude after a step whose amplifier input reached
    its limit (a large position error saturates the drives), and moves again when the error would shrink it;
    without it, it grows through the saturation."""
    held = _controller(backend, saturation_hold=True)
    free = _controller(backend)
    for _ in range(50):
        h = _step(held, measured_n=50.0, error_rad=0.5)
        f = _step(free, measured_n=50.0, error_rad=0.5)
    assert np.any(np.abs(held.u_max) > 0)
    assert h == pytest.approx(1e-3 * 50.0, rel=1e-9)  # the first step integrates (nothing had saturated yet)
    assert f == pytest.approx(50 * 1e-3 * 50.0, rel=1e-9)
    shrink = _step(held, measured_n=150.0, error_rad=0.5)  # the error now opposes the integral: it moves
    assert shrink == pytest.approx(h - 1e-3 * 50.0, abs=1e-12)


def test_the_two_backends_agree_with_the_new_rules() -> None:
    """Step by step through contact, the air and saturation, the compiled loop and the NumPy one keep the same
    integral and the same amplifier inputs."""
    options = dict(free_integral_max_ns=0.01, contact_n=5.0, saturation_hold=True, force_kp=0.5)
    ref, comp = _controller("numpy", **options), _controller("compiled", **options)
    q0 = np.asarray(ref.robot.ik_seed, dtype=float)
    z = np.zeros(6)
    for k in range(120):
        measured = (0.0, 3.0, 60.0, 120.0)[k // 30]
        err = 0.5 if 40 <= k < 70 else 1e-3
        args = (q0 + err, z, z, q0, z, z, z, 100.0)
        a = ref(*args, force_control=True, force_measured_n=measured)
        b = comp(*args, force_control=True, force_measured_n=measured)
        assert np.allclose(a, b, rtol=0.0, atol=1e-12 * max(1.0, np.abs(a).max())), k
        assert ref.force_integral == pytest.approx(comp.force_integral, abs=1e-12), k
    assert math.isfinite(ref.force_integral)
