"""The PUMA's expert: the torque-split controller of Filaretov & Zuev (2013) (:mod:`fpgym.controllers.torque_split`)
wrapped as a policy on the drives' observation, sensorless or on the wrist sensor, nominal or model-privileged.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
import pinocchio as pin

from fpgym.controllers.torque_split import TorqueSplitConfig, TorqueSplitController
from fpgym.experts.common import env_with
from fpgym.experts.observer import OBSERVER_FORCE_LOOP, OBSERVER_OPTIONS, ObserverForce
from fpgym.interfaces.puma import OBS_LAYOUT
from fpgym.residual.corrector import Correctable, additive_act
from fpgym.residual.space import PUMA_ACTION_SPACE, PUMA_TASK_SPACE, ResidualSpace
from fpgym.robots.model import Inertial, RobotParams
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio

EXPERT_VARIANTS = ("ours", "lq", "paper")
FORCE_FEEDBACK = ("estimate", "wrist", "observer")
"""What the PUMA expert's normal-force loop runs on: its current-based estimate ([FZ]), the wrist sensor, or a
generalized-momentum observer on a calibrated friction model (:class:`fpgym.experts.observer.ObserverForce`;
docs/observer.md)."""
WRIST_FORCE_LOOP: dict[str, Any] = {
    "force_ki": 240.0,
    "force_kp": 0.6,
    "contact_gate_n": -math.inf,
    "force_integral_max_ns": math.inf,
    "free_integral_max_ns": 0.1,
    "contact_n": 2.0,
    "saturation_hold": True,
}
"""The force loop of ``force_feedback="wrist"`` (``expert-wrist``): tuned for its worst level by
``baselines/tune_wrist.py`` — of 36 candidates on the ``-v1`` ``train`` level, the 4 best run on every level of every
PUMA id, the one whose worst cell relative to the plain integral loop (``wrist-integral``) is smallest (1.007×,
PumaCurved-v1 ``ood-near``) — (docs/torque_split.md, "With a wrist sensor"): integral gain [1/s], proportional gain
[-], no contact gate, no cap in contact (a genuine drift is corrected in full), ±0.1 N·s out of contact (below 2 N:
what the tool may wind up in the air is what it lands with), and the integral held while a drive is at its limit."""
WRIST_INTEGRAL_LOOP: dict[str, float] = {
    "force_ki": 160.0,
    "force_kp": 0.0,
    "contact_gate_n": -math.inf,
    "force_integral_max_ns": math.inf,
}
"""The plain integral loop on the wrist sensor (the ``wrist-integral`` baseline: the floor every wrist controller must
clear): integral gain [1/s] tuned on the ``-v1`` ``train`` level by ``baselines/tune_wrist_integral.py`` (of 20–320 /s,
the lowest mean of e3 RMS and max relative to 20 /s), no proportional term, no contact gate, no integral limit."""
_Q, _SPEED, _CURRENT = OBS_LAYOUT["q"], OBS_LAYOUT["motor_speed"], OBS_LAYOUT["current"]
_Q_D, _SPEED_D, _ACCEL_D = OBS_LAYOUT["q_d"], OBS_LAYOUT["motor_speed_d"], OBS_LAYOUT["motor_accel_d"]
_PACKED = OBS_LAYOUT["motor_accel_d"].stop  # α, ω, I, α_d, ω_d, ω_d': the controller's packed inputs
assert [OBS_LAYOUT[k] for k in ("q", "motor_speed", "current", "q_d", "motor_speed_d", "motor_accel_d")] == [
    slice(6 * i, 6 * i + 6) for i in range(6)
]


def true_robot(nominal: RobotParams, draws: dict[str, float]) -> RobotParams:
    """The plant's robot of an episode: the nominal parameters with its drawn mismatch (link and tool masses and
    inertias × ``mass_scale``, joint Coulomb friction × ``coulomb_scale``; :data:`fpgym.randomization.PUMA_RANGES`)."""
    m, c = draws.get("mass_scale", 1.0), draws.get("coulomb_scale", 1.0)
    if m == 1.0 and c == 1.0:
        return nominal
    scaled = lambda i: Inertial(i.mass * m, i.com, i.inertia * m)  # noqa: E731
    return replace(
        nominal,
        name=f"{nominal.name}_mass{m:.9g}_coulomb{c:.9g}",
        joints=tuple(replace(j, link=scaled(j.link)) for j in nominal.joints),
        drives=tuple(replace(d, coulomb=d.coulomb * c) for d in nominal.drives),
        tool_mass=scaled(nominal.tool_mass),
    )


DEPTH_TAU_S = 0.05
"""The time constant of the ``"task"`` residual's depth offset on its way to the joint reference [s] (ours)."""


class TorqueSplitPolicy(Correctable):
    """The torque-split expert of Filaretov & Zuev (2013) on a PUMA env (:mod:`fpgym.controllers.torque_split`).

    It observes joint angles, motor speeds and currents (no force sensor, no ground-truth contact force) and the
    reference α_d, ω_d, ω_d'; the desired joint torques come from the task's desired force by recursion (23)
    with eq. (24), from the frozen description (the plan's force and tool velocity, the task's friction) taken
    at the start of each episode. Its memory is cleared when the env is at step 0.

    The range it is meant for (:mod:`fpgym.eval.expert_range`, ``baselines/expert_range.py``: every cell holds, no
    contact lost and e3 RMS ≤ 10 % of the force): lines and circles, 30–150 N, ζ 0.05–0.3, out and back in 4–12 s,
    on the nominal plant. On the ``train``/``test`` levels the model mismatch biases its force estimate (the
    headroom of the benchmark).

    With ``force_feedback="wrist"`` (an env built with ``wrist_sensor=True``; the ``expert-wrist`` policy) the
    normal-force loop runs on the wrist F/T reading — its world-vertical component, rotated by the controller's
    forward kinematics of the measured angles — instead of the current-based estimate, with anti-windup (a contact
    gate is an option; tuned off); its gains (:data:`WRIST_FORCE_LOOP`) were tuned for their worst level by
    ``baselines/tune_wrist.py`` (docs/torque_split.md, "With a wrist sensor"). The rest of the law (the
    sensorless torque estimate in the drive's state) is unchanged.

    With ``force_feedback="observer"`` (the ``observer`` policy; sensorless) the same loop runs on the normal force of
    a generalized-momentum observer whose joint friction and link-mass scale are identified at each episode's start
    by a free-space excitation of a copy of the episode's plant (:class:`fpgym.experts.observer.ObserverForce`;
    docs/observer.md); its options and gains: :data:`fpgym.experts.observer.OBSERVER_FORCE_LOOP`. With
    ``privileged=True`` as well (``privileged-observer``) the observer takes the episode's true friction and masses
    instead of calibrating.

    With ``privileged=True`` it is a *model-privileged* controller: at each episode start it also takes the episode's
    ground truth (``env.unwrapped.randomization``) — its model is the plant's true robot (:func:`true_robot`) and
    it plans on the surface's true height and tilt (its own joint reference). Not an upper bound of every controller: a
    force sensor can beat a perfect model (the protocol reports the strongest classical controller per metric).

    Args:
        env: a PUMA env (possibly wrapped).
        variant: ``"ours"`` (default), ``"lq"`` or ``"paper"``.
        robot: the controller's model of the robot (default: the env's nominal — no mismatch).
        privileged: the model-privileged controller (above).
        force_feedback: ``"estimate"`` (default, sensorless as in [FZ]), ``"wrist"`` or ``"observer"`` (the last
            two ``"ours"`` only).
        **options: more :class:`~fpgym.controllers.torque_split.TorqueSplitConfig` fields (with ``"wrist"``
            they override :data:`WRIST_FORCE_LOOP`; with ``"observer"`` they and the observer's options
            override :data:`~fpgym.experts.observer.OBSERVER_FORCE_LOOP`).

    Raises:
        ValueError: an unknown ``force_feedback``, ``"wrist"`` on an env without the wrist sensor, ``"wrist"`` or
            ``"observer"`` with a variant that has no force loop.
    """

    residual_spaces = (PUMA_ACTION_SPACE, PUMA_TASK_SPACE)

    def __init__(
        self,
        env: gym.Env,
        variant: str = "ours",
        robot: Any = None,
        privileged: bool = False,
        force_feedback: str = "estimate",
        **options: Any,
    ) -> None:
        self.env = env_with(env, "drives")
        desc = self.env.description
        nominal = desc.robot.robot
        if force_feedback not in FORCE_FEEDBACK:
            raise ValueError(f"unknown force_feedback {force_feedback!r}; choose one of {FORCE_FEEDBACK}")
        self._wrist: slice | None = None
        if force_feedback == "wrist":
            if "wrist_wrench" not in self.env.obs_layout:
                raise ValueError("force_feedback='wrist' needs the env built with wrist_sensor=True")
            if variant != "ours":
                raise ValueError(
                    f"force_feedback='wrist' needs variant 'ours' (the one with a force loop), got {variant!r}"
                )
            options = {**WRIST_FORCE_LOOP, **options}
            self._wrist = self.env.obs_layout["wrist_wrench"]
            self._fk = build_pinocchio(nominal)
            self._fk_data = self._fk.createData()
            self._fk_tool = self._fk.getFrameId(TOOL_FRAME)
        self._observer: ObserverForce | None = None
        if force_feedback == "observer":
            if variant != "ours":
                raise ValueError(
                    f"force_feedback='observer' needs variant 'ours' (the one with a force loop), got {variant!r}"
                )
            options = {**OBSERVER_FORCE_LOOP, **options}
            self._observer = ObserverForce(self.env, nominal, **{k: options.pop(k) for k in OBSERVER_OPTIONS})
        self.force_feedback = force_feedback
        self.config = TorqueSplitConfig(variant=variant, **options)
        self.controller = TorqueSplitController(
            robot if robot is not None else nominal, desc.robot.control_dt, self.config
        )
        self.u_max = np.array([d.u_max for d in nominal.drives])
        self._inv_u_max = 1.0 / self.u_max
        self._u = np.zeros(len(self.u_max))  # the controller's Ũ [V], written in place each step
        self._action = np.zeros(len(self.u_max), dtype=np.float32)
        self._gear = np.array([d.gear for d in nominal.drives])
        self.variant = variant
        self.privileged = bool(privileged)
        self._depth_m = 0.0  # the "task" residual's filtered depth offset [m] (act)
        self._ref: Any = None
        self._take(desc)

    def _take(self, desc: Any) -> None:
        """The episode's plan: per reference sample, the force the tool exerts per newton (eq. 24) and the
        desired joint torques n_d = Jᵀ(α_d)·F·unit (recursion 23) of the controller's model — computed once per
        reference (the env caches its reference across episodes) instead of once per step."""
        self._contact = bool(desc.task_spec.contact)
        ref = desc.robot.extra["reference"]
        if self.privileged:
            from fpgym.interfaces.reference import build_reference

            draws = self.env.randomization
            robot = true_robot(desc.robot.robot, draws)
            if robot.name != self.controller.robot.name:
                self.controller = TorqueSplitController(robot, desc.robot.control_dt, self.config)
                self._ref = None
            ref = build_reference(desc.task_spec.with_truth(draws), desc.robot.robot, desc.robot.control_dt)
            self._plan = (ref.q, ref.qd * self._gear, ref.qdd * self._gear)
        if ref is not self._ref:
            spec, ctrl = desc.task_spec, self.controller
            self._units = np.array([spec.force_direction(p, v) for p, v in zip(ref.p, ref.v)])
            self._tau_d = np.array(
                [ctrl.joint_torques_for_force(q, f * u) for q, f, u in zip(ref.q, ref.force_n, self._units)]
            )
            self._forces = ref.force_n.tolist()
            self._ref = ref

    def act(self, obs: np.ndarray, correction: np.ndarray, space: ResidualSpace) -> np.ndarray:
        """The action with a residual correction: added to the voltages (``"action"``) or in the controller's own
        terms (``"task"``: :data:`fpgym.residual.space.PUMA_TASK_SPACE` — the force set point [N] and the plan's
        depth along the force direction [m], sent to the joint reference α_d); zero: the expert's, bit for bit."""
        if space.additive:
            return additive_act(self, obs, correction)
        k = self.env.step_index
        if k == 0:  # the episode's plan is taken in __call__; the depth offset's filter starts at 0
            self._depth_m = 0.0
            return self(obs)
        force_delta, depth = float(correction[0]), float(correction[1])
        # the depth offset reaches the reference through a first-order filter of DEPTH_TAU_S (a step of the joint
        # reference would kick the position loop into the drives' limits)
        self._depth_m += (depth - self._depth_m) * min(self.controller.dt / DEPTH_TAU_S, 1.0)
        if self._depth_m != 0.0:
            obs = obs.copy()
            obs[_Q_D] += self.controller.joint_offset_for(obs[_Q_D], self._depth_m * self._units[k])
        return self(obs, force_delta)

    def __call__(self, obs: np.ndarray, force_delta_n: float = 0.0) -> np.ndarray:
        """Normalised action for an observation (``force_delta_n``: a correction of the desired force [N], applied
        where the force loop runs, with the desired joint torques of the corrected force)."""
        ctrl = self.controller
        k = self.env.step_index
        if k == 0:
            ctrl.reset()
            self._take(self.env.description)
            if self._observer is not None:  # privileged: the episode's true friction and masses, no calibration
                self._observer.start(obs, self.env.randomization if self.privileged else None)
        units, tau_k = self._units, self._tau_d[k]
        force = self._forces[k]
        if force_delta_n and force > 0.0:
            force = max(force + force_delta_n, 0.0)
            tau_k = tau_k * (force / self._forces[k])  # recursion (23) is linear in the force
        # the privileged plan starts on the true surface, below the tool's start (the planned one): its position
        # loop must not pull the tool down there at k = 0, before the force ramp starts (a kick that the joints'
        # Coulomb friction then holds as ~100 N of extra force)
        force_on = self._contact and (self._forces[k] > 0.0 or (self.privileged and k == 0))  # the plan's, uncorrected
        measured = self.measured_force_n(obs) if self._wrist is not None else math.nan
        if self._observer is not None:
            estimate = self._observer(obs, units[k])  # the observer runs at every step, the loop where force is on
            measured = estimate if force_on else math.nan
        if ctrl.compiled and not self.privileged:  # one kernel call on the observation's first 36 floats
            ctrl.step_packed(
                obs[:_PACKED],
                tau_k,
                force,
                units[k],
                force_on,
                self._u,
                self._inv_u_max,
                self._action,
                force_measured_n=measured,
            )
        else:
            if self.privileged:
                q_d, speed_d, accel_d = (table[k] for table in self._plan)
            else:
                q_d, speed_d, accel_d = obs[_Q_D], obs[_SPEED_D], obs[_ACCEL_D]
            u = ctrl(
                obs[_Q],
                obs[_SPEED],
                obs[_CURRENT],
                q_d,
                speed_d,
                accel_d,
                tau_k,
                force,
                force_direction=units[k],
                force_control=force_on,
                out=self._u,
                force_measured_n=measured,
            )
            np.clip(u * self._inv_u_max, -1.0, 1.0, out=self._action)
        self._force_d = force
        self.action = self._action.copy()
        return self.action

    def measured_force_n(self, obs: np.ndarray) -> float:
        """The normal force the wrist sensor reads [N]: the reading's force rotated to world axes by the
        controller's forward kinematics of the measured angles, its downward component (the force the tool
        pushes into a horizontal surface with; the reading is tared on the unloaded tool at reset)."""
        model, data = self._fk, self._fk_data
        pin.framesForwardKinematics(model, data, obs[_Q])
        return -float(data.oMf[self._fk_tool].rotation[2] @ obs[self._wrist][:3])

    SIGNALS = ("force_hat_n", "force_d_n", "force_integral_ns", "action")
    """The internal signals :meth:`signals` returns, in order (``action`` is 6 values)."""

    def signals(self) -> np.ndarray:
        """What the controller computed at its last call, for a policy that corrects it: the normal force its loop
        ran on — the current-based estimate F̂, or the wrist reading with ``force_feedback="wrist"`` [N] (0 where
        its force loop is off), the desired force [N], its force integral
        ∫(F_d − F̂) dt [N·s] and the action it returned (9 floats; zeros before the first call)."""
        out = np.zeros(9)
        if not hasattr(self, "action"):
            return out
        ctrl = self.controller
        force_hat = ctrl.force_hat_n
        out[0] = force_hat if math.isfinite(force_hat) else 0.0
        out[1], out[2] = self._force_d, ctrl.force_integral
        out[3:] = self.action
        return out


PUMA_OPTIONS = frozenset(
    {"robot", "privileged", "force_feedback", *OBSERVER_OPTIONS}
    | {f.name for f in dataclasses.fields(TorqueSplitConfig)} - {"variant"}
)
""":class:`TorqueSplitPolicy`'s own options and its controller's settings (:class:`TorqueSplitConfig`)."""
