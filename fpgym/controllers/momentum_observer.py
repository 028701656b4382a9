"""A generalized-momentum disturbance observer and the least-squares joint-friction fit it runs on.

Both are pure functions of measured joint signals and a rigid-body model (no env code; the theory, the sources and
the measured figures are in ``docs/observer.md``):

* **Friction fit** (:func:`fit_friction`): from a free-space excitation record (joint angles q, joint speeds q̇,
  joint accelerations q̈ and motor torques τ_m = ri·km·I, all joint side), the per-joint Coulomb and viscous
  coefficients of ``τ_f = Fc·sign(q̇) + Fv·q̇`` and one scale ``s`` of the model's link and tool inertial
  parameters, by linear least squares on the joints' equations of motion

      τ_m − ri² J·q̈ = s·τ_links(q, q̇, q̈) + Fc·sign(q̇) + Fv·q̇

  (``τ_links``: the model's inverse dynamics without the reflected rotor inertia ri² J).
* **Momentum observer** (:class:`MomentumObserver`, De Luca & Mattone 2003; De Luca, Albu-Schäffer, Haddadin &
  Hirzinger 2006): with p = M(q)·q̇ (M with the reflected rotor inertia),

      r(t) = K_O·[p(t) − p(0) − ∫₀ᵗ (τ_m + C(q, q̇)ᵀq̇ − g(q) − τ_f(q̇) + r) ds],

  so that ṙ = K_O·(τ_ext − r): r is the external joint torque (the environment's on the robot) through a
  first-order filter of bandwidth K_O [1/s], without the joint accelerations.
* **Normal force** (:func:`normal_force`): the least-squares size F̂ of a contact force of known direction from the
  external joint torques, ``τ_ext = −F·g``, ``g = J_vᵀ f_unit`` (the torque-split expert's own fit), optionally
  weighted to leave out the joints at rest (:func:`moving_weights`: their friction is anywhere within ±Fc).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

OBSERVER_GAIN = 50.0
"""K_O of :class:`MomentumObserver` when none is given [1/s] (a 20 ms first-order estimate; tuned values in
``fpgym.experts.torque_split.OBSERVER_FORCE_LOOP``)."""


@dataclass(frozen=True)
class FrictionFit:
    """An identified joint friction model ``τ_f = Fc·sign(q̇) + Fv·q̇`` (joint side) and link-mass scale.

    Attributes:
        coulomb_nm: Fc per joint [N·m].
        viscous_nms: Fv per joint [N·m·s/rad].
        mass_scale: s, the plant's link and tool inertial parameters over the model's [-].
        residual_rms_nm: RMS of the fit's residual per joint [N·m].
        samples: the number of samples (time instants) the fit used.
    """

    coulomb_nm: np.ndarray
    viscous_nms: np.ndarray
    mass_scale: float
    residual_rms_nm: np.ndarray
    samples: int

    def torque(self, qd: np.ndarray, sign_speed: np.ndarray | None = None, smooth_speed: float = 0.0) -> np.ndarray:
        """Friction torque at joint speeds ``qd`` [N·m]: ``Fc·sgn(v) + Fv·q̇`` with ``v = sign_speed`` (default
        ``qd``) and ``sgn(v) = tanh(v/smooth_speed)`` (``smooth_speed`` [rad/s] > 0) or ``sign(v)`` (0)."""
        v = qd if sign_speed is None else sign_speed
        sgn = np.tanh(v / smooth_speed) if smooth_speed > 0.0 else np.sign(v)
        return self.coulomb_nm * sgn + self.viscous_nms * qd


def link_torques(model: pin.Model, data: pin.Data, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """The model's inverse dynamics of its links and tool alone, ``rnea(q, q̇, q̈) − armature·q̈`` [N·m]."""
    return pin.rnea(model, data, q, qd, qdd) - model.armature * qdd


def fit_friction(
    model: pin.Model,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    tau_m: np.ndarray,
    fit_mass_scale: bool = True,
) -> FrictionFit:
    """Least-squares joint friction (and link-mass scale) from an excitation record (module docstring).

    Args:
        model: the rigid-body model (Pinocchio; ``model.armature`` = the reflected rotor inertia ri² J).
        q, qd, qdd: joint angles, speeds, accelerations, one row per sample [rad, rad/s, rad/s²].
        tau_m: motor torques at the joints, ri·km·I, per sample [N·m].
        fit_mass_scale: fit s (else s = 1: the model's masses).

    Returns:
        The fit; samples at standstill (|q̇| < 1e-3 rad/s on a joint) carry no Coulomb information and are left
        out of that joint's equations.

    Raises:
        ValueError: a joint without samples moving both ways (its Coulomb and viscous terms are not identifiable).
    """
    q, qd, qdd, tau_m = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, qd, qdd, tau_m))
    n_samples, n = q.shape
    data = model.createData()
    links = np.array([link_torques(model, data, q[i], qd[i], qdd[i]) for i in range(n_samples)])
    y_all = tau_m - model.armature * qdd
    rows, ys, masks = [], [], []
    n_par = 2 * n + (1 if fit_mass_scale else 0)
    for j in range(n):
        moving = np.abs(qd[:, j]) >= 1e-3
        if not (np.any(qd[moving, j] > 0) and np.any(qd[moving, j] < 0)):
            raise ValueError(f"joint {j + 1} does not move both ways in the record: its friction is not identifiable")
        a = np.zeros((int(moving.sum()), n_par))
        a[:, 2 * j] = np.sign(qd[moving, j])
        a[:, 2 * j + 1] = qd[moving, j]
        y = y_all[moving, j]
        if fit_mass_scale:
            a[:, -1] = links[moving, j]
        else:
            y = y - links[moving, j]
        rows.append(a)
        ys.append(y)
        masks.append(moving)
    a, y = np.vstack(rows), np.concatenate(ys)
    theta, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ theta
    bounds = np.cumsum([0] + [len(v) for v in ys])
    rms = np.array([math.sqrt(float(np.mean(resid[bounds[j] : bounds[j + 1]] ** 2))) for j in range(n)])
    return FrictionFit(
        coulomb_nm=theta[0 : 2 * n : 2].copy(),
        viscous_nms=theta[1 : 2 * n : 2].copy(),
        mass_scale=float(theta[-1]) if fit_mass_scale else 1.0,
        residual_rms_nm=rms,
        samples=n_samples,
    )


class MomentumObserver:
    """The generalized-momentum observer of the external joint torque (module docstring), discretised at the
    control period: ``r_k = K_O·(p_k − p_0 − Σ_{i≤k} dt·(β_i + r_{i−1}))``, ``β = τ_m + Cᵀq̇ − g − τ_f``.

    Args:
        model: the rigid-body model (Pinocchio; M with the reflected rotor inertia as ``model.armature``).
        dt: the sampling period [s].
        gain: K_O per joint or for all [1/s].
        friction: the joint friction model (``None``: none).
        smooth_speed: the speed over which its Coulomb term reaches ±Fc, tanh(v/this) [rad/s] (0: sign).
    """

    def __init__(
        self,
        model: pin.Model,
        dt: float,
        gain: float | np.ndarray = OBSERVER_GAIN,
        friction: FrictionFit | None = None,
        smooth_speed: float = 0.0,
    ) -> None:
        self.model, self.data = model, model.createData()
        self.dt = float(dt)
        self.gain = np.broadcast_to(np.asarray(gain, dtype=float), (model.nv,)).copy()
        self.friction = friction
        self.smooth_speed = float(smooth_speed)
        self.reset()

    def reset(self) -> None:
        """Forgets the episode: the next :meth:`update` sets p(0)."""
        self._p0: np.ndarray | None = None
        self._integral = np.zeros(self.model.nv)
        self.r = np.zeros(self.model.nv)
        """The latest external-torque estimate (the environment's torque on the joints) [N·m]."""

    def update(
        self, q: np.ndarray, qd: np.ndarray, tau_m: np.ndarray, sign_speed: np.ndarray | None = None
    ) -> np.ndarray:
        """One sample: joint angles [rad], joint speeds [rad/s], motor torques at the joints [N·m] (and the speed
        whose sign the Coulomb term takes, default ``qd``); returns the estimate r [N·m] (a view of :attr:`r`)."""
        m, d = self.model, self.data
        p = pin.crba(m, d, q)
        p = np.triu(p) + np.triu(p, 1).T  # crba fills the upper triangle
        p = p @ qd
        coriolis = pin.computeCoriolisMatrix(m, d, q, qd)
        gravity = pin.computeGeneralizedGravity(m, d, q)
        beta = tau_m + coriolis.T @ qd - gravity
        if self.friction is not None:
            beta = beta - self.friction.torque(qd, sign_speed, self.smooth_speed)
        if self._p0 is None:
            self._p0 = p
            self.r[:] = 0.0
            return self.r
        self._integral += self.dt * (beta + self.r)
        self.r[:] = self.gain * (p - self._p0 - self._integral)
        return self.r


def normal_force(
    tau_ext: np.ndarray, jac_v: np.ndarray, force_unit: np.ndarray, weights: np.ndarray | None = None
) -> float:
    """The least-squares size F̂ [N] of the tool's force ``F·force_unit`` (world axes, the force the tool exerts)
    from external joint torques ``tau_ext`` (the environment's on the robot: ``τ_ext = −F·g``, ``g = J_vᵀ·unit``):
    ``F̂ = −Σ w g τ / Σ w g²`` with per-joint ``weights`` (default 1); ``jac_v``: the tool point's linear Jacobian in
    world axes (3 × n)."""
    g = force_unit @ jac_v
    if weights is None:
        return -float(g @ tau_ext) / float(g @ g)
    wg = weights * g
    return -float(wg @ tau_ext) / float(wg @ g)


def moving_weights(qd: np.ndarray, stick_speed: float, floor: float = 1e-3) -> np.ndarray:
    """Per-joint weights of :func:`normal_force` that leave out the joints at rest: ``1 − exp(−(q̇/v_s)²)`` (at
    least ``floor``). A joint at rest holds any Coulomb torque within ±Fc, so its observer residual is unknown by up
    to ±Fc; a moving joint's friction is the model's. ``stick_speed`` v_s [rad/s]; 0: all ones."""
    if stick_speed <= 0.0:
        return np.ones_like(qd)
    return np.maximum(1.0 - np.exp(-((qd / stick_speed) ** 2)), floor)


__all__ = [
    "OBSERVER_GAIN",
    "FrictionFit",
    "MomentumObserver",
    "fit_friction",
    "link_torques",
    "moving_weights",
    "normal_force",
]
