"""Task-space impedance with a force feedforward, for DC-motor drives (the suite's ``"pd"`` baseline; not a
paper's law).

``τ = τ_model + Jᵀ [K e + D ė] + n_d`` where ``e`` stacks the TCP position error and the orientation error
(world axes), ``K`` is zero along the surface normal (so the normal force is the feedforward ``n_d``, not a
position error times a stiffness), and ``τ_model`` is the inverse dynamics of the reference motion in the
controller's model, drives included (:func:`drive_friction_torque` plus the reflected rotor inertia). The torque is
turned into armature voltages by :func:`drive_voltage`. Pure functions: state and
reference in, command out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImpedanceGains:
    """Gains of the impedance baseline (world axes: x, y, z, then rotations about x, y, z).

    Attributes:
        stiffness: task-space stiffness [N/m ×3, N·m/rad ×3]; z (the surface normal) is 0: force-controlled.
        damping: task-space damping [N·s/m ×3, N·m·s/rad ×3].
        current_gain: proportional current-loop gain [V/A].
        friction_speed: joint speed over which the Coulomb compensation fades in, tanh(q̇_d/this) [rad/s].
    """

    stiffness: tuple[float, ...] = (2e5, 2e5, 0.0, 2e3, 2e3, 2e3)
    damping: tuple[float, ...] = (1.5e3, 1.5e3, 1.5e3, 20.0, 20.0, 20.0)
    current_gain: float = 4.0
    friction_speed: float = 0.01


def drive_friction_torque(
    gains: ImpedanceGains, qd_d: np.ndarray, joint_viscous: np.ndarray, joint_coulomb: np.ndarray
) -> np.ndarray:
    """Viscous plus (smoothed) Coulomb friction of the drives along the desired joint speeds [N·m]."""
    return joint_viscous * qd_d + joint_coulomb * np.tanh(qd_d / gains.friction_speed)


def impedance_torque(
    gains: ImpedanceGains,
    jac: np.ndarray,
    pose_err: np.ndarray,
    twist_err: np.ndarray,
    tau_feedforward: np.ndarray,
) -> np.ndarray:
    """Desired joint torques [N·m].

    Args:
        gains: the gains.
        jac: TCP Jacobian, world-aligned ``[v; ω]`` rows (6 × n).
        pose_err: ``[p_d − p; log(R_d Rᵀ)]`` [m, rad].
        twist_err: ``[v_d − v; ω_d − ω]`` [m/s, rad/s].
        tau_feedforward: model torques of the reference motion plus the desired external torques [N·m].
    """
    wrench = np.asarray(gains.stiffness) * pose_err + np.asarray(gains.damping) * twist_err
    return tau_feedforward + jac.T @ wrench


def drive_voltage(
    tau: np.ndarray,
    motor_speed: np.ndarray,
    current: np.ndarray,
    gear: np.ndarray,
    torque_const: np.ndarray,
    back_emf_const: np.ndarray,
    resistance: np.ndarray,
    current_gain: float,
) -> np.ndarray:
    """Armature voltages [V] that make the drives produce joint torques ``tau``: desired current
    ``I_d = τ/(ri km)``, then ``V = R I_d + kc ω + k_I (I_d − I)`` (resistive drop and back-EMF as
    feedforward, a proportional current loop against the inductance)."""
    i_d = tau / (gear * torque_const)
    return resistance * i_d + back_emf_const * motor_speed + current_gain * (i_d - current)
