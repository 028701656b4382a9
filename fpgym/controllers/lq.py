"""LQ gain synthesis for a DC-motor drive, by the method of Filaretov & Zuev (2013) eqs. (3)–(9), (11)–(14).

State ``X = [α, ω, Tm]`` (output angle [rad], motor speed [rad/s], motor torque km·I [N·m]) of eq. (11):

    α' = a12 ω,   ω' = a23 (Tm − n*),   Tm' = a32 ω + a33 Tm + b3 Ũ
    a12 = 1/ri,   a23 = 1/J,   a32 = −km kc / L,   a33 = −R / L,   b3 = +km ku / L

(b3 is printed with a minus sign, which contradicts eq. (10): ``docs/torque_split.md``, "Inconsistencies in the
paper"). The infinite-horizon Riccati solution K gives the feedback ``Dλ = Ψ⁻¹ Bᵀ K`` and the disturbance
feedforward ``Den = Ψ⁻¹ Bᵀ (A_clᵀ)⁻¹ K`` (eqs. 7–8, A_cl = A − B Dλ), used as ``Ũ = −Dλ ε + Den Θ``
(``docs/torque_split.md``, "LQ synthesis"). The weights come from admissible error and control bounds by rule (9):
every state's maximum error and every control's maximum contribute equally, and the two totals are equal
(``docs/torque_split.md``, "Weighting rule (9)").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from fpgym.robots.model import DCMotorDrive


@dataclass(frozen=True)
class DriveGains:
    """Gains of the force/position law of one drive.

    Attributes:
        d_lambda: (D1λ [V/rad], D2λ [V·s/rad], D3λ [V/(N·m)]).
        d_en: (D1en, D2en, D3en), multiplying Θ1 ≡ 0, Θ2 [rad/s²] and Θ3 [N·m/s].
        source: where the numbers come from.
    """

    d_lambda: tuple[float, float, float]
    d_en: tuple[float, float, float]
    source: str


PRINTED_GAINS = DriveGains(
    d_lambda=(1.224e3, 0.1, 1.8),  # [FZ] §6, decoded (docs/torque_split.md, "Parameters and printed gains")
    # [FZ] §6, decoded; signs as printed: opposite to the LQ design (docs/torque_split.md, "Inconsistencies in the
    # paper")
    d_en=(0.0, 4e-4, 2e-3),
    source="Filaretov & Zuev 2013, printed",
)


def state_space(drive: DCMotorDrive, inertia: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of eq. (11) for the drive (``inertia`` overrides J, e.g. a nominal Jn) [SI]."""
    j = drive.rotor_inertia if inertia is None else inertia
    a12, a23 = 1.0 / drive.gear, 1.0 / j
    a32 = -drive.torque_const * drive.back_emf_const / drive.inductance
    a33 = -drive.resistance / drive.inductance
    b3 = drive.torque_const * drive.amp_gain / drive.inductance
    a = np.array([[0.0, a12, 0.0], [0.0, 0.0, a23], [0.0, a32, a33]])
    b = np.array([[0.0], [0.0], [b3]])
    return a, b


def rule9_weights(eps_max: tuple[float, ...], u_max: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Rule (9): ``ψ11 = 1``, ``ψjj uj² = ψ11 u1²``, ``φii = (Σj ψjj uj²)/(k εi²)``. An infinite ``εi`` leaves the
    state unweighted (φii = 0)."""
    u = np.asarray(u_max, dtype=float)
    psi = np.diag(u[0] ** 2 / u**2)
    total = float(np.sum(np.diag(psi) * u**2))
    eps = np.asarray(eps_max, dtype=float)
    phi = np.diag(np.where(np.isinf(eps), 0.0, total / (len(eps) * eps**2)))
    return phi, psi


def synthesize(
    drive: DCMotorDrive,
    eps_max: tuple[float, float, float] = (5e-3, 85.5, np.inf),
    u_max: float = 10.6,
    inertia: float | None = None,
) -> DriveGains:
    """LQ gains by the paper's method (eqs. 5, 7, 8 with rule 9).

    The default bounds reproduce the printed Dλ (``docs/torque_split.md``, "What LQ reproduces"):
    u_max/ε1 = 1224·√3 V/rad (10.6 V over 5 mrad), ε2 = 85.5 rad/s, and the torque error unweighted (φ33 = 0: the
    printed D3λ = 1.8 is the rounded edge of the feasible set, ≥ 1.81).

    Args:
        drive: the drive.
        eps_max: admissible errors of α [rad], ω [rad/s], Tm [N·m].
        u_max: admissible control Ũ [V].
        inertia: the inertia to design for (default the rotor's J).
    """
    a, b = state_space(drive, inertia)
    phi, psi = rule9_weights(eps_max, (u_max,))
    k = solve_continuous_are(a, b, phi, psi)
    d_lambda = np.linalg.solve(psi, b.T @ k).ravel()
    a_cl = a - b @ d_lambda[None, :]
    d_en = np.linalg.solve(psi, b.T @ np.linalg.solve(a_cl.T, k)).ravel()
    return DriveGains(
        d_lambda=tuple(float(x) for x in d_lambda),
        d_en=tuple(float(x) for x in d_en),
        source=f"LQ (rule 9: eps_max={tuple(float(e) for e in eps_max)}, u_max={u_max} V)",
    )


def closed_loop_poles(drive: DCMotorDrive, gains: DriveGains, inertia: float | None = None) -> np.ndarray:
    """Eigenvalues of ``A − B Dλ`` [1/s]."""
    a, b = state_space(drive, inertia)
    return np.linalg.eigvals(a - b @ np.asarray(gains.d_lambda)[None, :])
