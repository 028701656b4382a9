"""The baselines that are no paper's expert: the PUMA's task-space impedance controller (``"pd"``) and the zero
action (no expert: a residual over it learns the whole action).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pinocchio as pin

from fpgym.controllers.impedance import (
    ImpedanceGains,
    drive_friction_torque,
    drive_voltage,
    impedance_torque,
)
from fpgym.experts.common import env_with
from fpgym.interfaces.puma import OBS_LAYOUT
from fpgym.residual.corrector import Correctable
from fpgym.residual.defaults import AUTHORITY
from fpgym.residual.space import PUMA_ACTION_SPACE, action_space
from fpgym.robots.kinematics import LWA
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio


class ImpedancePolicy(Correctable):
    """The ``"pd"`` baseline for the PUMA envs: task-space impedance on the reference, zero stiffness along the
    surface normal, the inverse dynamics of the reference (links, reflected rotor inertia, drive friction) from
    the controller's own Pinocchio model, and the desired external torques ``n_d`` as the force feedforward (no
    force sensor). See
    :mod:`fpgym.controllers.impedance`. The TCP reference is the forward kinematics of the observed α_d.

    Args:
        env: a PUMA env (possibly wrapped).
        gains: impedance and current-loop gains.
    """

    residual_spaces = (PUMA_ACTION_SPACE,)  # the amplifier inputs, as the expert's

    def __init__(self, env: gym.Env, gains: ImpedanceGains = ImpedanceGains()) -> None:
        robot = env_with(env, "drives").description.robot.robot
        self.gains = gains
        self.model = build_pinocchio(robot)
        self.data = self.model.createData()
        self.fid = self.model.getFrameId(TOOL_FRAME)
        drives = robot.drives
        self.gear = np.array([d.gear for d in drives])
        self.km = np.array([d.torque_const for d in drives])
        self.kc = np.array([d.back_emf_const for d in drives])
        self.resistance = np.array([d.resistance for d in drives])
        self.coulomb = np.array([d.joint_coulomb for d in drives])
        self.viscous = np.array([d.joint_damping for d in drives])
        self.armature = np.array([d.joint_armature for d in drives])
        self.voltage_max = np.array([d.voltage_max for d in drives])

    def _tcp(self, q: np.ndarray, qd: np.ndarray) -> tuple[pin.SE3, np.ndarray, np.ndarray]:
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q)
        pose = pin.updateFramePlacement(m, d, self.fid).copy()
        jac = pin.computeFrameJacobian(m, d, q, self.fid, LWA)
        return pose, jac, jac @ qd

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Normalised action for an observation."""
        o = {k: obs[s] for k, s in OBS_LAYOUT.items()}
        qd, qd_d, qdd_d = o["motor_speed"] / self.gear, o["motor_speed_d"] / self.gear, o["motor_accel_d"] / self.gear
        ref, _, twist_d = self._tcp(o["q_d"], qd_d)
        cur, jac, twist = self._tcp(o["q"], qd)
        pose_err = np.r_[ref.translation - cur.translation, pin.log3(ref.rotation @ cur.rotation.T)]
        tau_model = (
            pin.rnea(self.model, self.data, o["q"], qd_d, qdd_d)
            + self.armature * qdd_d
            + drive_friction_torque(self.gains, qd_d, self.viscous, self.coulomb)
        )
        tau = impedance_torque(self.gains, jac, pose_err, twist_d - twist, tau_model + o["tau_ext_d"])
        volts = drive_voltage(
            tau,
            o["motor_speed"],
            o["current"],
            self.gear,
            self.km,
            self.kc,
            self.resistance,
            self.gains.current_gain,
        )
        return np.clip(volts / self.voltage_max, -1.0, 1.0).astype(np.float32)


class ZeroPolicy(Correctable):
    """The zero action (no expert): under :class:`fpgym.wrappers.Residual` with ``scale=1`` a policy learns the
    whole action ("from scratch")."""

    SIGNALS: tuple[str, ...] = ()

    def __init__(self, env: gym.Env) -> None:
        self._zero = np.zeros(env.action_space.shape, dtype=np.float32)
        self.residual_spaces = (
            action_space(int(np.prod(env.action_space.shape)), *AUTHORITY["zero.action"]),
        )  # all of it

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self._zero

    def signals(self) -> np.ndarray:
        """No internal signals."""
        return np.zeros(0)


def make_baseline(env: gym.Env, name: str = "pd") -> ImpedancePolicy:
    """A named baseline policy (``"pd"``: :class:`ImpedancePolicy`, the only one) for ``env``. Which policy a name
    means, and where it applies, is the policy registry's (:mod:`fpgym.policies.registry`)."""
    if name != "pd":
        raise ValueError(f"unknown baseline {name!r}; choose one of ['pd']")
    return ImpedancePolicy(env)
