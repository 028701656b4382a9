"""Position-based force/moment control of the IRB140 thesis [TH]: pure laws at the link rate (the theory is in
``docs/position_force.md``).

* Force law (21)–(22): ``Δf = f_d − f_e`` (sensor frame; f_e = force exerted by the tool on the surface),
  ``u_f,k = K_Pf Δf_k + K_If T Σ_{j≤k} Δf_j`` — a displacement — rotated to the base, ``p_c = R_e u_f``, and
  composed in parallel, ``p_r = p_d + p_c``. Gains (27) K_Pf = diag(0, 1, 1) mm/N, K_If = diag(0, 1, 5) mm/(N·s):
  the units in which they are stable (in m/N they would be stable only for k_e < 0.93 N/m;
  ``docs/position_force.md``, "Gain units and stability").
* Moment law (23)–(26): ``u_m = K_Pm Δμ + K_Im ∫Δμ`` (an angular velocity), ``ω_c = R_e u_m``,
  ``ω_r = ω_c + K_O e_O`` with ``e_O = vec(Q_d ⊗ Q_r*)``, and ``Q_r`` propagated by ``Q_{k+1} = exp(ω_r T) ⊗ Q_k``
  from the undeformed orientation. Gains (28): K_Pm = 0.3, K_Im = 2, K_O = 100 (``docs/position_force.md``,
  "Moment law").
* A four-state contact machine (``docs/position_force.md``, "Contact state machine"): APPROACH → FORCE_STAB →
  TASK → STOP, never back.
* The adaptive loop's pieces (not in [TH]; ``docs/position_force.md``, "Adaptive stiffness"): the delayed PI loop's
  Jury bound :func:`jury_bound_n_per_m`, the stiffness fit :class:`RlsStiffness`, the gain law
  :func:`adaptive_gain_scales` that caps the loop gains inside it, and the surface-slope fit :class:`SurfaceSlope`.

Quaternions are ``[w, x, y, z]`` (Hamilton), R(Q) maps body vectors to the base.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

MM = 1e-3  # [m/mm]


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse of a unit quaternion)."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_exp(w: np.ndarray) -> np.ndarray:
    """``exp(w) = {cos(|w|/2), sin(|w|/2) w/|w|}`` — the rotation by the vector w [rad]."""
    angle = float(np.linalg.norm(w))
    if angle < 1e-15:
        return np.array([1.0, 0.5 * w[0], 0.5 * w[1], 0.5 * w[2]]) / np.sqrt(1.0 + 0.25 * angle**2)
    return np.r_[np.cos(angle / 2), np.sin(angle / 2) * np.asarray(w) / angle]


def quat_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion of a rotation matrix (w ≥ 0)."""
    m = np.asarray(rot, float)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.zeros(4)
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def orientation_error(q_d: np.ndarray, q_r: np.ndarray) -> np.ndarray:
    """Eq. (26): ``e_O = η_r ε_d − η_d ε_r − S(ε_d) ε_r`` = vec(Q_d ⊗ Q_r*)."""
    return quat_mul(q_d, quat_conj(q_r))[1:]


@dataclass
class ForceLaw:
    """PI force law (21)–(22), discrete at the link period ``dt``.

    Attributes:
        kp_mm_per_n: K_Pf diagonal [mm/N] ((27): 0, 1, 1).
        ki_mm_per_ns: K_If diagonal [mm/(N·s)] ((27): 0, 1, 5).
        dt: link period T [s].
        integral: T Σ Δf, sensor frame [N·s].
        u: the last displacement u_f, sensor frame [m].
    """

    kp_mm_per_n: tuple[float, float, float] = (0.0, 1.0, 1.0)
    ki_mm_per_ns: tuple[float, float, float] = (0.0, 1.0, 5.0)
    dt: float = 0.03
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))
    u: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the last displacement u_f, sensor frame [m]

    def reset(self) -> None:
        """Clears the integral and the last displacement."""
        self.integral = np.zeros(3)
        self.u = np.zeros(3)

    def __call__(
        self, f_d: np.ndarray, f_e: np.ndarray, r_e: np.ndarray, active: bool = True, gain: np.ndarray | None = None
    ) -> np.ndarray:
        """The base-frame displacement ``p_c = R_e u_f`` [m] (inputs forced to zero when not ``active``).

        Args:
            f_d: desired force, sensor frame [N].
            f_e: measured force exerted by the tool on the surface, sensor frame [N].
            r_e: sensor-frame → base rotation (from the commanded joints: the IRC5 link is one-way).
            active: ``False`` holds the integral and zeroes the proportional input (FSM waits).
            gain: factors of both gains this period, per sensor axis (``None``: 1; a residual policy's gain
                correction).
        """
        df = (np.asarray(f_d, float) - np.asarray(f_e, float)) if active else np.zeros(3)
        self.integral = self.integral + self.dt * df
        u = MM * (np.asarray(self.kp_mm_per_n) * df + np.asarray(self.ki_mm_per_ns) * self.integral)
        if gain is not None:
            u = u * gain
        self.u = u
        return np.asarray(r_e, float) @ u


@dataclass
class MomentLaw:
    """PI moment law with quaternion orientation accommodation (23)–(26), discrete at ``dt``.

    Attributes:
        kp: K_Pm [(rad/s)/(N·m)] ((28): 0.3).
        ki: K_Im [(rad/s)/(N·m·s)] ((28): 2).
        ko: K_O [1/s] ((28): 100; at 33 Hz the loop factor is 1 − K_O T/2 = −0.5: ``docs/position_force.md``,
            "Orientation loop at 33 Hz").
        axes: which sensor-frame moment components are controlled (1) or ignored (0).
        dt: link period T [s].
    """

    kp: float = 0.3
    ki: float = 2.0
    ko: float = 100.0
    axes: tuple[float, float, float] = (0.0, 1.0, 0.0)
    dt: float = 0.03
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q_r: np.ndarray | None = None

    def reset(self, q_undeformed: np.ndarray) -> None:
        """Clears the integral and starts Q_r at the undeformed orientation Q_u."""
        self.integral = np.zeros(3)
        self.q_r = np.asarray(q_undeformed, float) / np.linalg.norm(q_undeformed)

    def __call__(
        self, mu_d: np.ndarray, mu_e: np.ndarray, r_e: np.ndarray, q_d: np.ndarray, active: bool = True
    ) -> np.ndarray:
        """The commanded orientation Q_r after one period (unit quaternion).

        Args:
            mu_d, mu_e: desired and measured moments, sensor frame [N·m].
            r_e: sensor-frame → base rotation.
            q_d: the planned orientation.
            active: ``False`` zeroes the moment input (the orientation still tracks q_d).
        """
        if self.q_r is None:
            self.reset(q_d)
        dmu = np.asarray(self.axes) * (np.asarray(mu_d, float) - np.asarray(mu_e, float)) if active else np.zeros(3)
        self.integral = self.integral + self.dt * dmu
        omega_c = np.asarray(r_e, float) @ (self.kp * dmu + self.ki * self.integral)
        omega_r = omega_c + self.ko * orientation_error(np.asarray(q_d, float), self.q_r)
        q = quat_mul(quat_exp(omega_r * self.dt), self.q_r)
        self.q_r = q / np.linalg.norm(q)
        return self.q_r


class ContactState(IntEnum):
    """States of the contact machine (``docs/position_force.md``, "Contact state machine")."""

    APPROACH = 0
    FORCE_STAB = 1
    TASK = 2
    STOP = 3


@dataclass
class ContactFSM:
    """APPROACH → FORCE_STAB → TASK → STOP on a monitored component h (``docs/position_force.md``, "Contact state
    machine"); there are no transitions back.

    Attributes:
        h_d: desired value of the monitored component (e.g. f_z,e = 1.5 N) (> 0).
        t1: time after contact during which the PI inputs stay 0 (the impact peak is ignored) [s] (> 0.24 s).
        t2: wait in TASK before the task trajectory starts [s] (≈ 0.9 s from the thesis' timeline).
        band: |Δh| ≤ band counts as "at the target" [same unit as h] (not given; 10 % of h_d).
        count: consecutive in-band samples needed to leave FORCE_STAB (not given; 8).
    """

    h_d: float
    t1: float = 0.3
    t2: float = 0.9
    band: float | None = None
    count: int = 8
    state: ContactState = ContactState.APPROACH
    t0: float = 0.0
    history: list[tuple[float, ContactState]] = field(default_factory=list)
    pi_active: bool = False
    _in_band: int = 0
    _last_t: float = 0.0

    def reset(self, t: float = 0.0) -> None:
        """Back to APPROACH (a new episode)."""
        self.state, self.t0, self._in_band, self.pi_active, self._last_t = ContactState.APPROACH, t, 0, False, t
        self.history = [(t, ContactState.APPROACH)]

    def _go(self, state: ContactState, t: float) -> None:
        self.state, self.t0 = state, t
        self.history.append((t, state))

    def update(self, t: float, h: float, trajectory_done: bool = False) -> ContactState:
        """Advances the machine with the measured component h at time t; returns the state.

        ``pi_active`` is False in APPROACH and during the first t1 of FORCE_STAB, True after (and in TASK)."""
        self._last_t = t
        dh = self.h_d - h
        band = self.band if self.band is not None else 0.1 * abs(self.h_d)
        if self.state is ContactState.APPROACH and dh < 0:
            self._go(ContactState.FORCE_STAB, t)
        elif self.state is ContactState.FORCE_STAB and t - self.t0 >= self.t1:
            self._in_band = self._in_band + 1 if abs(dh) <= band else 0
            if self._in_band >= self.count:
                self._go(ContactState.TASK, t)
        elif self.state is ContactState.TASK and trajectory_done:
            self._go(ContactState.STOP, t)
        self.pi_active = self.state is ContactState.TASK or (
            self.state is ContactState.FORCE_STAB and t - self.t0 >= self.t1
        )
        return self.state

    @property
    def task_started(self) -> bool:
        """TASK entered at least t2 ago (as of the last update): the task trajectory may run."""
        return self.state is ContactState.TASK and self.history[-1][0] + self.t2 <= self._last_t


def jury_bound_n_per_m(kp_mm_per_n: float, ki_mm_per_ns: float, dt: float) -> float:
    """The stiffness below which the PI force law (21)–(22) on one axis is stable with the link's one-period delay
    [N/m] (``docs/position_force.md``, "Adaptive stiffness").

    The contact as a spring k behind one link period, ``f_{k+1} = k·u_k``, and ``u_k = K_P Δf_k + K_I T Σ Δf``
    close to ``z² + (a + b − 1) z − a = 0`` with ``a = k K_P``, ``b = k K_I T``; Jury's test holds it inside the
    unit circle iff ``a < 1`` and ``2a + b < 2`` (which implies the first for any K_I ≥ 0), i.e.
    ``k < 2 / (2 K_P + K_I T)``. The thesis' axial gains (27), 1 mm/N and 5 mm/(N·s) at
    33 Hz: ≈ 930 N/m.

    Args:
        kp_mm_per_n: K_P [mm/N] (≥ 0).
        ki_mm_per_ns: K_I [mm/(N·s)] (≥ 0).
        dt: link period T [s].
    """
    loop = MM * (2.0 * kp_mm_per_n + ki_mm_per_ns * dt)  # [m/N]
    return 2.0 / loop if loop > 0 else float("inf")


@dataclass
class RlsStiffness:
    """Recursive least squares of the contact's stiffness from the force loop's own signals, with exponential
    forgetting (``docs/position_force.md``, "Adaptive stiffness"; Åström & Wittenmark, *Adaptive Control*, 2nd ed.
    1995, §2.2).

    Model: the measured axial force against the axial position commanded one period earlier (the link's delay),
    ``f_k = k·(x_{k−1} − x_ref) + b`` with the unknown contact point in the offset b. The pairs are strictly causal,
    one sample each (no averaging window): the command at k−1 depends on the sensor's noise up to k−1, not on the
    noise at k, so the closed loop does not bias the fit (an averaging window over both signals does: it pulls k̂
    towards 0 on a stiff workpiece). A sample counts only in contact (``f > contact_n``) and the estimate is
    projected on ``[k_min, k_max]`` (Ioannou & Sun, *Robust Adaptive Control*, 1996, §8.5: projection).

    Attributes:
        k_prior: the estimate before any data [N/m] (the cautious start: the stiffest workpiece designed for).
        prior_mm: weight of the prior [mm of commanded travel] (the data rule after a few times that).
        forgetting: λ in (0, 1] per sample (1: none).
        contact_n: the least force a sample needs to count [N] (below it the tool may be off the surface).
        k_min, k_max: the projection's bounds [N/m].
    """

    k_prior: float
    prior_mm: float = 0.2
    forgetting: float = 0.98
    contact_n: float = 0.3
    k_min: float = 10.0
    k_max: float = 1e5
    theta: np.ndarray = field(default_factory=lambda: np.zeros(2))
    p: np.ndarray = field(default_factory=lambda: np.eye(2))
    x_ref: float | None = None
    samples: int = 0

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """A new contact: the prior, no data."""
        self.theta = np.array([float(self.k_prior), 0.0])  # k [N/m], offset b [N]
        self.p = np.diag([1.0 / (self.prior_mm * MM) ** 2, 1e6])
        self.x_ref, self.samples = None, 0

    @property
    def k_n_per_m(self) -> float:
        """The estimate [N/m]."""
        return float(self.theta[0])

    def update(self, x_prev_m: float, force_n: float) -> None:
        """One period: the axial position commanded the period before [m] and the measured axial force now [N]."""
        if force_n <= self.contact_n:
            return
        if self.x_ref is None:
            self.x_ref = float(x_prev_m)
            self.theta[1] = float(force_n)  # the offset starts at the first force (k·0 + b)
        phi = np.array([x_prev_m - self.x_ref, 1.0])
        p, lam = self.p, self.forgetting
        gain = p @ phi / (lam + phi @ p @ phi)
        self.theta = self.theta + gain * (force_n - phi @ self.theta)
        self.p = (p - np.outer(gain, phi @ p)) / lam
        self.theta[0] = min(max(self.theta[0], self.k_min), self.k_max)  # projection
        self.samples += 1


def adaptive_gain_scales(
    k_hat_n_per_m: float, kp_mm_per_n: float, ki_mm_per_ns: float, dt: float, a_max: float, b_max: float
) -> tuple[float, float]:
    """The factors on the axial K_P and K_I for an estimated stiffness: each loop gain held at its ceiling,
    ``a = k̂·K_P·s_P ≤ a_max`` and ``b = k̂·K_I·T·s_I ≤ b_max``, and the thesis' gains where they are below it
    (``docs/position_force.md``, "Adaptive stiffness"). With ``2·a_max + b_max < 2`` the loop stays inside Jury's
    bound (:func:`jury_bound_n_per_m`) at any k̂.

    Args:
        k_hat_n_per_m: the estimated stiffness [N/m] (> 0).
        kp_mm_per_n, ki_mm_per_ns: the unscaled K_P [mm/N] and K_I [mm/(N·s)].
        dt: link period T [s].
        a_max, b_max: the ceilings of the proportional and integral loop gains [-] (> 0).
    """
    k = max(k_hat_n_per_m, 1e-9)
    a, b = k * MM * kp_mm_per_n, k * MM * ki_mm_per_ns * dt  # the unscaled loop gains [-]
    return (min(1.0, a_max / a) if a > 0 else 1.0), (min(1.0, b_max / b) if b > 0 else 1.0)


@dataclass
class SurfaceSlope:
    """Recursive least squares of the surface's height along the path, with forgetting: where the contact point
    lies along the tool axis, relative to the planned pose, against the path's progress s — ``r ≈ c₀ + c₁·s`` — from
    the loop's own signals, ``r_k = (the axial correction commanded a period earlier) − f_k / k̂`` (the environment's
    location, estimated as in Seraji & Colbaugh 1997, "Force tracking in impedance control"). The slope c₁ feeds
    the task motion forward, shrunk by its own uncertainty: ``ĉ₁·ĉ₁² / (ĉ₁² + z²·var ĉ₁)`` with
    ``var ĉ₁ = σ̂²·P₁₁``, σ̂² the residuals' forgetting mean square and z the ``significance`` in standard deviations,
    so that on a flat surface the fit's noise is not fed forward (``docs/position_force.md``, "Adaptive stiffness").

    Attributes:
        forgetting: λ in (0, 1] per sample (a local fit: the slope of a curved surface changes along it).
        significance: z, the slope's size in standard deviations at which half of it is fed forward (> 0).
        prior_m: weight of the prior slope 0 (the planned surface) [m of path].
    """

    forgetting: float = 0.95
    significance: float = 1.0
    prior_m: float = 0.002
    theta: np.ndarray = field(default_factory=lambda: np.zeros(2))
    p: np.ndarray = field(default_factory=lambda: np.eye(2))
    noise_m2: float = 0.0
    samples: int = 0

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """A new path: slope 0, the offset unknown."""
        self.theta = np.zeros(2)
        self.p = np.diag([1e6, 1.0 / self.prior_m**2])
        self.noise_m2, self.samples = 0.0, 0

    @property
    def slope(self) -> float:
        """The estimated slope dr/ds [m/m], shrunk by its uncertainty (0 before the residuals' scale is known)."""
        c = float(self.theta[1])
        if self.samples < 3:
            return 0.0
        var = self.significance**2 * self.noise_m2 * float(self.p[1, 1])
        return c * c * c / (c * c + var) if c * c + var > 0 else 0.0

    def update(self, s_m: float, r_m: float) -> None:
        """One period: the path's progress [m] and the contact point's offset from the plan along the tool axis [m]."""
        phi = np.array([1.0, s_m])
        p, lam = self.p, self.forgetting
        residual = r_m - phi @ self.theta
        if self.samples >= 2:  # the first two fix the offset and the slope's scale
            self.noise_m2 = lam * self.noise_m2 + (1.0 - lam) * residual**2 / (1.0 + phi @ p @ phi)
        gain = p @ phi / (lam + phi @ p @ phi)
        self.theta = self.theta + gain * residual
        self.p = (p - np.outer(gain, phi @ p)) / lam
        self.samples += 1
