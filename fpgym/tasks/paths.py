"""Planar paths on a surface and the smooth timing law that runs them out and back.

A path maps a normalised parameter ``s ∈ [0, 1]`` to a point in the world; it returns the point and its first
two derivatives with respect to ``s``, so a timing law ``s(t)`` gives position, velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinePath:
    """Straight segment from ``start`` to ``end`` (world coordinates [m])."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b = np.asarray(self.start, float), np.asarray(self.end, float)
        return a + s * (b - a), b - a, np.zeros(3)

    @property
    def length_m(self) -> float:
        """Arc length [m]."""
        return float(np.linalg.norm(np.subtract(self.end, self.start)))


@dataclass(frozen=True)
class CirclePath:
    """Circle through ``center`` (world [m]), radius ``radius_m``, starting at angle ``start_rad`` (from +x,
    counter-clockwise seen from above) and sweeping ``sweep_rad``; in the horizontal plane, or with ``slope`` on a
    plane through its start point that rises ``slope`` metres per metre along +y (a tilted workpiece)."""

    center: tuple[float, float, float]
    radius_m: float
    start_rad: float = -np.pi / 2
    sweep_rad: float = 2 * np.pi
    slope: float = 0.0

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        th = self.start_rad + s * self.sweep_rad
        c, sn, r, w, k = np.cos(th), np.sin(th), self.radius_m, self.sweep_rad, self.slope
        p = np.asarray(self.center, float) + r * np.array([c, sn, k * (sn - np.sin(self.start_rad))])
        return p, r * w * np.array([-sn, c, k * c]), -r * w * w * np.array([c, sn, k * sn])

    @property
    def length_m(self) -> float:
        """Arc length [m]."""
        return float(abs(self.radius_m * self.sweep_rad))


def quintic(tau: float) -> tuple[float, float, float]:
    """Rest-to-rest quintic ``σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` on τ ∈ [0, 1] (clamped outside) and its first two
    derivatives: zero velocity and acceleration at both ends, so the joint accelerations the drives must
    produce are continuous."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    return (
        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2),
        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
    )


def out_and_back(t: float, t_start: float, half_s: float) -> tuple[float, float, float, int]:
    """Path parameter of an out-and-back motion: rest until ``t_start``, ``s: 0 → 1`` in ``half_s`` seconds,
    then ``1 → 0`` in ``half_s`` seconds ([FZ] §6: forward in 3 s, back in 3 s).

    Returns:
        ``(s, ds/dt [1/s], d²s/dt² [1/s²], stroke)`` with stroke 0 (before), 1 (out), 2 (back).
    """
    if t < t_start:
        return 0.0, 0.0, 0.0, 0
    tau = (t - t_start) / half_s
    if tau <= 1.0:
        s, ds, dds = quintic(tau)
        return s, ds / half_s, dds / half_s**2, 1
    s, ds, dds = quintic(tau - 1.0)
    return 1.0 - s, -ds / half_s, -dds / half_s**2, 2


def smooth_ramp(t: float, duration_s: float) -> float:
    """0 → 1 over ``duration_s`` with the quintic (1 immediately when the duration is 0)."""
    if duration_s <= 0.0:
        return 1.0
    return quintic(t / duration_s)[0]
