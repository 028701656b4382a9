"""Trajectory planner of the position-based force/moment controller thesis [TH] (``docs/position_force.md``, "Path
primitives", "Orientation interpolation" and "Timing law").

Path primitives parameterised by arc length (line (13), circle (14)–(15)), axis–angle orientation
interpolation (16)–(17), and the cubic timing law (18)–(20) with the corrected coefficient a2 = 3(tf + ti)sf/T³
(the thesis prints 3(tf − ti)sf/T³, which breaks s(ti) = 0 whenever ti ≠ 0). The same timing law drives every
primitive: the arc length s of a path and the angle ϑ of a rotation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def cubic_coefficients(ti: float, tf: float, sf: float) -> tuple[float, float, float, float]:
    """(a0, a1, a2, a3) of ``s(t) = a0 + a1 t + a2 t² + a3 t³`` with s(ti) = 0, s(tf) = sf, ṡ(ti) = ṡ(tf) = 0
    (eqs. 18–20, a2 corrected)."""
    T = tf - ti
    if T <= 0:
        raise ValueError(f"tf ({tf}) must be after ti ({ti})")
    k = sf / T**3
    return (3 * tf * ti**2 - ti**3) * k, -6 * tf * ti * k, 3 * (tf + ti) * k, -2 * k


def cubic(t: float, ti: float, tf: float, sf: float) -> tuple[float, float, float]:
    """``(s, ṡ, s̈)`` of the cubic law at time t, held at 0 before ti and at sf after tf."""
    if t <= ti:
        return 0.0, 0.0, 0.0
    if t >= tf:
        return sf, 0.0, 0.0
    a0, a1, a2, a3 = cubic_coefficients(ti, tf, sf)
    return a0 + t * (a1 + t * (a2 + t * a3)), a1 + t * (2 * a2 + 3 * a3 * t), 2 * a2 + 6 * a3 * t


@dataclass(frozen=True)
class Line:
    """Eq. (13): ``p(s) = p_i + s (p_f − p_i)/‖p_f − p_i‖``, with s ∈ [0, ‖p_f − p_i‖] in m."""

    p_i: tuple[float, float, float]
    p_f: tuple[float, float, float]

    @property
    def length_m(self) -> float:
        """Arc length [m]."""
        return float(np.linalg.norm(np.subtract(self.p_f, self.p_i)))

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, dp/ds, d²p/ds²)``."""
        p_i = np.asarray(self.p_i, float)
        d = np.asarray(self.p_f, float) - p_i
        u = d / np.linalg.norm(d)
        return p_i + s * u, u, np.zeros(3)


@dataclass(frozen=True)
class Circle:
    """Eqs. (14)–(15): ``p(s) = c + R p'(s)``, ``p'(s) = [ρ cos(s/ρ), ρ sin(s/ρ), 0]``, s ∈ [0, ρ φ_f];
    ``R = [x' y' z']``, ``x' = (p_i − c)/ρ``, ``z'`` the plane normal (⊥ x'), ``y' = z' × x'``, so p(0) = p_i."""

    p_i: tuple[float, float, float]
    center: tuple[float, float, float]
    normal: tuple[float, float, float]
    angle_rad: float

    def _frame(self) -> tuple[np.ndarray, float]:
        r = np.asarray(self.p_i, float) - np.asarray(self.center, float)
        rho = float(np.linalg.norm(r))
        x = r / rho
        z = np.asarray(self.normal, float)
        z = z / np.linalg.norm(z)
        if abs(x @ z) > 1e-9:
            raise ValueError("the circle's plane normal must be perpendicular to p_i − c")
        return np.column_stack([x, np.cross(z, x), z]), rho

    @property
    def length_m(self) -> float:
        """Arc length ρ φ_f [m]."""
        return self._frame()[1] * abs(self.angle_rad)

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, dp/ds, d²p/ds²)``."""
        rot, rho = self._frame()
        sign = 1.0 if self.angle_rad >= 0 else -1.0
        th = sign * s / rho
        c, sn = np.cos(th), np.sin(th)
        p = np.asarray(self.center, float) + rot @ np.array([rho * c, rho * sn, 0.0])
        dp = rot @ np.array([-sn, c, 0.0]) * sign
        ddp = rot @ np.array([-c, -sn, 0.0]) / rho
        return p, dp, ddp


def axis_angle(r_i: np.ndarray, r_f: np.ndarray) -> tuple[np.ndarray, float]:
    """Eqs. (16)–(17): axis r^i (in the INITIAL frame) and angle ϑ_f of ``R_iᵀ R_f``.

    ϑ_f = 0 gives an arbitrary axis (x); ϑ_f = π takes the axis from (R + I)/2.
    """
    rel = np.asarray(r_i, float).T @ np.asarray(r_f, float)
    cos_th = np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)
    theta = float(np.arccos(cos_th))
    if theta < 1e-12:
        return np.array([1.0, 0.0, 0.0]), 0.0
    if np.pi - theta < 1e-6:
        b = (rel + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(b)))
        axis = b[:, k] / np.sqrt(b[k, k])
        return axis / np.linalg.norm(axis), theta
    axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]]) / (2.0 * np.sin(theta))
    return axis, theta


def rotation(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rodrigues' rotation about a unit axis."""
    k = np.asarray(axis, float)
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle_rad) * skew + (1.0 - np.cos(angle_rad)) * skew @ skew


def orientation(r_i: np.ndarray, axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """``R(t) = R_i · Rot(r^i, ϑ(t))`` (eq. 17: the axis in the initial frame)."""
    return np.asarray(r_i, float) @ rotation(axis, angle_rad)
