"""Controller ↔ env adapters: policies ``obs → action`` built on the pure laws in :mod:`fpgym.controllers`.

A policy reads the observation, the env's public step index (to know when an episode starts) and the frozen
:attr:`fpgym.env.ContactEnv.description` it takes once per episode — the task's planned geometry and targets and
the robot's nominal parameters — never the ground truth (contact forces, the surface's real height, the hole's
real pose) nor env privates. The IRB140 expert publishes its state machine's state as :attr:`PositionForcePolicy.
state`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np
import pinocchio as pin

from fpgym.controllers.impedance import ImpedanceGains, drive_friction_torque, drive_voltage, impedance_torque
from fpgym.controllers.position_force import (
    ContactFSM, ContactState, ForceLaw, MomentLaw, quat_from_matrix, quat_to_matrix,
)
from fpgym.controllers.torque_split import TorqueSplitConfig, TorqueSplitController
from fpgym.env import ContactEnv
from fpgym.interfaces.irb140 import IRB140_OBS_LAYOUT
from fpgym.interfaces.puma import OBS_LAYOUT
from fpgym.robots.kinematics import LWA, IKError, solve_ik
from fpgym.robots.model import Inertial, RobotParams
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio
from fpgym.controllers.planner import cubic
from fpgym.validation import UnknownKwargError, unknown_names


@dataclass(frozen=True)
class ResidualSpace:
    """A correction a classical controller lets a residual policy make (:class:`fpgym.wrappers.Residual`;
    docs/residual.md, "Residual spaces").

    The policy's ``a ∈ [-1, 1]ⁿ`` becomes the correction ``c = scale · a · units`` (per dimension, in the unit its
    name carries), which the controller applies (:meth:`Correctable.act`).

    Attributes:
        name: what ``Residual(space=...)`` calls it.
        dims: one name per dimension, with its unit (``"force_setpoint_n"``, ``"axial_offset_m"``).
        units: the correction of ``a = 1`` at ``scale = 1``, per dimension [the dimension's unit].
        default_scale: the authority ``Residual`` and ``train.py`` use unless told (measured: uniform random
            residuals at it keep the expert's success on the ``train`` level; tests/test_residual_space.py).
        max_scale: the largest authority accepted.
        additive: the correction is added to the env's action and clipped (``clip(expert(obs) + c, −1, 1)``): a
            correction of the controller's output, not of its terms.
    """

    name: str
    dims: tuple[str, ...]
    units: tuple[float, ...]
    default_scale: float
    max_scale: float
    additive: bool = False

    @property
    def size(self) -> int:
        """The number of dimensions."""
        return len(self.dims)


ACTION = "action"
"""The name of every expert's additive space: a correction of its normalised action."""


def action_space(n: int, default_scale: float, max_scale: float = 2.0, what: str = "a") -> ResidualSpace:
    """The additive residual space over an ``n``-dimensional normalised action (``max_scale`` 2: at it
    ``clip(expert + 2a)`` reaches every action)."""
    return ResidualSpace(ACTION, tuple(f"{what}{i}" for i in range(n)), (1.0,) * n, default_scale, max_scale, True)


def additive_act(policy: Any, obs: np.ndarray, correction: np.ndarray) -> np.ndarray:
    """``clip(policy(obs) + correction, −1, 1)`` — an additive space's action."""
    return np.minimum(np.maximum(policy(obs) + correction, -1.0), 1.0)  # np.clip, without its overhead


PUMA_ACTION_SPACE = action_space(6, 0.03, what="u")
"""The PUMA experts' residual space: ``"action"`` — the six normalised amplifier inputs (a = 1 at scale 1 is the
full ±100 V range; default authority 0.03, 3 V: train.py's PUMA default)."""


class Correctable:
    """What an expert that a residual policy may correct offers: its residual spaces (the first is its default)
    and its action with a correction applied."""

    residual_spaces: tuple[ResidualSpace, ...] = ()

    def residual_space(self, name: str | None = None) -> ResidualSpace:
        """The residual space called ``name`` (``None``: the default).

        Raises:
            ValueError: a space this expert does not offer (naming those it does).
        """
        spaces_ = self.residual_spaces
        if name is None:
            return spaces_[0]
        for space in spaces_:
            if space.name == name:
                return space
        raise ValueError(f"{type(self).__name__} offers no residual space {name!r}; it offers "
                         f"{[s.name for s in spaces_]}")

    def act(self, obs: np.ndarray, correction: np.ndarray, space: ResidualSpace) -> np.ndarray:
        """The action with ``correction`` (``space``'s units) applied; an all-zero correction gives
        ``self(obs)`` bit for bit."""
        return additive_act(self, obs, correction)


class Corrector:
    """An expert and one of its residual spaces at an authority: a residual ``a ∈ [-1, 1]ⁿ`` becomes the correction
    ``scale · a · units`` and the expert's action with it applied (``"action"`` spaces: ``clip(expert(obs) +
    scale·a, −1, 1)``). What :class:`fpgym.wrappers.Residual` applies at every inner step, and
    :class:`fpgym.policies.observation.ExpertCorrected` for a policy acting on the env's own action.

    Args:
        expert: ``obs → action`` (a :class:`Correctable` offers its spaces; a plain callable only ``"action"``,
            default authority 0.1).
        space: the residual space's name (``None``: the expert's default).
        scale: the authority in the space's units (``None``: its ``default_scale``; at most its ``max_scale``).
        n_action: the env's action size.

    Raises:
        ValueError: a space the expert does not offer, a scale outside [0, max_scale], an additive space of
            another size than the action.
    """

    def __init__(self, expert: Any, space: str | None, scale: float | None, n_action: int) -> None:
        import numbers

        if hasattr(expert, "residual_space"):
            rspace = expert.residual_space(space)
        elif space not in (None, ACTION):
            raise ValueError(f"{type(expert).__name__} offers no residual space {space!r}; a plain callable offers "
                             f"only {ACTION!r}")
        else:
            rspace = action_space(n_action, 0.1)
        scale = rspace.default_scale if scale is None else scale
        if isinstance(scale, bool) or not (isinstance(scale, numbers.Real) and 0 <= scale <= rspace.max_scale):
            raise ValueError(f"scale must be in [0, {rspace.max_scale:g}] for the {rspace.name!r} residual space, "
                             f"got {scale!r}")
        if rspace.additive and rspace.size != n_action:
            raise ValueError(f"the additive residual space {rspace.name!r} has {rspace.size} dimensions, the env's "
                             f"action {n_action}")
        self.expert = expert
        self.space = rspace
        self.scale = float(scale)
        self._units = None if rspace.additive else np.asarray(rspace.units, dtype=float)
        self._act = expert.act if hasattr(expert, "act") else self._plain_act

    def correction(self, a: np.ndarray) -> np.ndarray:
        """The correction of a residual already clipped to [-1, 1] (float32, as the expert's action)."""
        return self.scale * a if self._units is None else self.scale * self._units * a

    def act(self, obs: np.ndarray, correction: np.ndarray) -> np.ndarray:
        """The expert's action on ``obs`` with ``correction`` applied (zero: ``expert(obs)`` bit for bit)."""
        return self._act(obs, correction, self.space)

    def _plain_act(self, obs: np.ndarray, correction: np.ndarray, space: Any) -> np.ndarray:
        return additive_act(self.expert, obs, correction)


def _env_with(env: gym.Env, kind: str) -> ContactEnv:
    """The unwrapped fpgym env, checked to have the robot interface ``kind`` (``"drives"`` or ``"link"``)."""
    base = env.unwrapped
    if not isinstance(base, ContactEnv) or base.interface.kind != kind:
        what = "the PUMA's voltage interface (drives)" if kind == "drives" else "the IRB140's joint-target link"
        raise TypeError(f"this policy needs {what}, got {type(base).__name__}")
    return base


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
        robot = _env_with(env, "drives").description.robot.robot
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
            tau, o["motor_speed"], o["current"], self.gear, self.km, self.kc, self.resistance,
            self.gains.current_gain,
        )
        return np.clip(volts / self.voltage_max, -1.0, 1.0).astype(np.float32)


def true_robot(nominal: RobotParams, draws: dict[str, float]) -> RobotParams:
    """The plant's robot of an episode: the nominal parameters with its drawn mismatch (link and tool masses and
    inertias × ``mass_scale``, joint Coulomb friction × ``coulomb_scale``; :data:`fpgym.randomization.PUMA_RANGES`)."""
    m, c = draws.get("mass_scale", 1.0), draws.get("coulomb_scale", 1.0)
    if m == 1.0 and c == 1.0:
        return nominal
    scaled = lambda i: Inertial(i.mass * m, i.com, i.inertia * m)  # noqa: E731
    return replace(nominal, name=f"{nominal.name}_mass{m:.9g}_coulomb{c:.9g}",
                   joints=tuple(replace(j, link=scaled(j.link)) for j in nominal.joints),
                   drives=tuple(replace(d, coulomb=d.coulomb * c) for d in nominal.drives),
                   tool_mass=scaled(nominal.tool_mass))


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
    gate is an option; tuned off); its gains (:data:`WRIST_FORCE_LOOP`) were tuned on the ``train`` level by
    ``baselines/tune_wrist.py`` (docs/torque_split.md, "With a wrist sensor"). The rest of the law (the
    sensorless torque estimate in the drive's state) is unchanged.

    With ``privileged=True`` it is a *model-privileged* controller: at each episode start it also takes the episode's
    ground truth (``env.unwrapped.randomization``) — its model is the plant's true robot (:func:`true_robot`) and
    it plans on the surface's true height and tilt (its own joint reference). Not an upper bound of every controller: a
    force sensor can beat a perfect model (the protocol reports the strongest classical controller per metric).

    Args:
        env: a PUMA env (possibly wrapped).
        variant: ``"ours"`` (default), ``"lq"`` or ``"paper"``.
        robot: the controller's model of the robot (default: the env's nominal — no mismatch).
        privileged: the model-privileged controller (above).
        force_feedback: ``"estimate"`` (default, sensorless as in [FZ]) or ``"wrist"`` (``"ours"`` only).
        **options: more :class:`~fpgym.controllers.torque_split.TorqueSplitConfig` fields (with ``"wrist"``
            they override :data:`WRIST_FORCE_LOOP`).

    Raises:
        ValueError: an unknown ``force_feedback``, ``"wrist"`` on an env without the wrist sensor or with a
            variant that has no force loop.
    """

    residual_spaces = (PUMA_ACTION_SPACE,)

    def __init__(self, env: gym.Env, variant: str = "ours", robot: Any = None, privileged: bool = False,
                 force_feedback: str = "estimate", **options: Any) -> None:
        self.env = _env_with(env, "drives")
        desc = self.env.description
        nominal = desc.robot.robot
        if force_feedback not in FORCE_FEEDBACK:
            raise ValueError(f"unknown force_feedback {force_feedback!r}; choose one of {FORCE_FEEDBACK}")
        self._wrist: slice | None = None
        if force_feedback == "wrist":
            if "wrist_wrench" not in self.env.obs_layout:
                raise ValueError("force_feedback='wrist' needs the env built with wrist_sensor=True")
            if variant != "ours":
                raise ValueError(f"force_feedback='wrist' needs variant 'ours' (the one with a force loop), "
                                 f"got {variant!r}")
            options = {**WRIST_FORCE_LOOP, **options}
            self._wrist = self.env.obs_layout["wrist_wrench"]
            self._fk = build_pinocchio(nominal)
            self._fk_data = self._fk.createData()
            self._fk_tool = self._fk.getFrameId(TOOL_FRAME)
        self.force_feedback = force_feedback
        self.config = TorqueSplitConfig(variant=variant, **options)
        self.controller = TorqueSplitController(robot if robot is not None else nominal, desc.robot.control_dt,
                                                self.config)
        self.u_max = np.array([d.u_max for d in nominal.drives])
        self._inv_u_max = 1.0 / self.u_max
        self._u = np.zeros(len(self.u_max))  # the controller's Ũ [V], written in place each step
        self._action = np.zeros(len(self.u_max), dtype=np.float32)
        self._gear = np.array([d.gear for d in nominal.drives])
        self.variant = variant
        self.privileged = bool(privileged)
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
            self._tau_d = np.array([ctrl.joint_torques_for_force(q, f * u)
                                    for q, f, u in zip(ref.q, ref.force_n, self._units)])
            self._forces = ref.force_n.tolist()
            self._ref = ref

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Normalised action for an observation."""
        ctrl = self.controller
        k = self.env.step_index
        if k == 0:
            ctrl.reset()
            self._take(self.env.description)
        units, tau_d = self._units, self._tau_d
        force = self._forces[k]
        # the privileged plan starts on the true surface, below the tool's start (the planned one): its position
        # loop must not pull the tool down there at k = 0, before the force ramp starts (a kick that the joints'
        # Coulomb friction then holds as ~100 N of extra force)
        force_on = self._contact and (force > 0.0 or (self.privileged and k == 0))
        measured = self.measured_force_n(obs) if self._wrist is not None else math.nan
        if ctrl.compiled and not self.privileged:  # one kernel call on the observation's first 36 floats
            ctrl.step_packed(obs[:_PACKED], tau_d[k], force, units[k], force_on, self._u, self._inv_u_max,
                             self._action, force_measured_n=measured)
        else:
            if self.privileged:
                q_d, speed_d, accel_d = (table[k] for table in self._plan)
            else:
                q_d, speed_d, accel_d = obs[_Q_D], obs[_SPEED_D], obs[_ACCEL_D]
            u = ctrl(obs[_Q], obs[_SPEED], obs[_CURRENT], q_d, speed_d, accel_d, tau_d[k], force,
                     force_direction=units[k], force_control=force_on, out=self._u, force_measured_n=measured)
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


EXPERT_VARIANTS = ("ours", "lq", "paper")
FORCE_FEEDBACK = ("estimate", "wrist")
"""What the PUMA expert's normal-force loop runs on: its current-based estimate ([FZ]) or the wrist sensor."""
WRIST_FORCE_LOOP: dict[str, float] = {"force_ki": 320.0, "force_kp": 1.2, "contact_gate_n": -math.inf,
                                      "force_integral_max_ns": 0.1}
"""The force loop of ``force_feedback="wrist"``: tuned on the ``train`` level by ``baselines/tune_wrist.py``
(docs/torque_split.md, "With a wrist sensor"): integral gain [1/s] (16× the sensorless loop's: the reading is
unbiased and fast; at 640 /s the loop rings), proportional gain, no contact gate (it delayed the insertion's
contact), anti-windup at 0.1 N·s (≤ 32 N of correction: what keeps the insertion's impact down)."""
_Q, _SPEED, _CURRENT = OBS_LAYOUT["q"], OBS_LAYOUT["motor_speed"], OBS_LAYOUT["current"]
_Q_D, _SPEED_D, _ACCEL_D = OBS_LAYOUT["q_d"], OBS_LAYOUT["motor_speed_d"], OBS_LAYOUT["motor_accel_d"]
_PACKED = OBS_LAYOUT["motor_accel_d"].stop  # α, ω, I, α_d, ω_d, ω_d': the controller's packed inputs
assert [OBS_LAYOUT[k] for k in ("q", "motor_speed", "current", "q_d", "motor_speed_d", "motor_accel_d")] == [
    slice(6 * i, 6 * i + 6) for i in range(6)]


def make_expert(env: gym.Env, variant: str = "ours", **options: Any) -> Any:
    """The expert policy of an fpgym env: for the PUMA envs the torque-split controller (:class:`TorqueSplitPolicy`:
    ``variant`` = ``"ours"`` — the default, the only one that regulates force in rigid contact —, ``"lq"`` or
    ``"paper"``; ``force_feedback="wrist"``; ``privileged=True``); for the IRB140 envs the thesis' position-based
    force controller (:class:`PositionForcePolicy`: one variant, ``"ours"``; ``gain_schedule=True``;
    ``privileged=True``).

    Raises:
        ValueError: a variant the robot's expert does not have, or a bad value of an option (named, with the
            closest known one and all of them).
        UnknownKwargError: an option it does not have (a ``TypeError`` too, as Python's for a keyword argument).
    """
    link = _kind(env) == "link"
    robot, variants = ("IRB140", IRB140_VARIANTS) if link else ("PUMA", EXPERT_VARIANTS)
    if variant not in variants:
        raise ValueError(f"the {robot} expert has no variant {unknown_names([variant], variants)}; its variants: "
                         f"{', '.join(variants)}")
    known = _IRB140_OPTIONS if link else _PUMA_OPTIONS
    unknown = sorted(set(options) - known)
    if unknown:
        raise UnknownKwargError(f"the {robot} expert has no option {unknown_names(unknown, known)}; its options: "
                                f"{', '.join(sorted(known))}")
    if link:
        return PositionForcePolicy(env, **options)
    return TorqueSplitPolicy(env, variant, **options)


IRB140_VARIANTS = ("ours",)
"""The IRB140 expert's variants: the thesis' controller as fpgym runs it, only (``lq`` and ``paper`` are the PUMA
torque split's)."""
_PUMA_OPTIONS = frozenset({"robot", "privileged", "force_feedback"}
                          | {f.name for f in dataclasses.fields(TorqueSplitConfig)} - {"variant"})
""":class:`TorqueSplitPolicy`'s own options and its controller's settings (:class:`TorqueSplitConfig`)."""


GAIN_DESIGN_STIFFNESS_N_PER_M = 300.0
"""The workpiece stiffness the IRB140 force gains (27) are used with [N/m]: fpgym's compliant workpiece, well inside
their stable bound of ≈ 930 N/m ([TH] gains in mm/N; docs/position_force.md, "Gain units and stability")."""
_IRB140_OPTIONS = {"force_law", "moment_law", "fsm", "privileged", "gain_schedule"}

SURFACE_SPACE = ResidualSpace(
    "task", ("force_setpoint_n", "axial_offset_m", "axial_gain_log2"), (0.25, 1e-4, 0.5),
    default_scale=1.0, max_scale=4.0)
"""The IRB140 expert's residual space on the surface tasks (polish, deburr), in its own terms, per link period:
a correction of the force set point along the tool axis (±0.25 N at scale 1, a sixth of the 1.5 N set point), a
position offset along the tool axis added to the force law's displacement (±0.1 mm: 0.36 N on the stiffest
``test`` workpiece) and the force law's axial gains multiplied by 2^(±0.5) (the schedule the privileged controller
applies from the true stiffness; ×½ helps most on the ``test`` level's stiff workpieces, measured). Default
authority 1: uniform random residuals at it keep the expert's success on the ``train`` level (at 4 every
episode fails; the gain is the sensitive dimension: random gains of 2^±1 alone fail a quarter of Irb140Polish's
episodes; docs/residual.md, "Residual spaces")."""
INSERT_SPACE = ResidualSpace(
    "task", ("force_setpoint_n", "lateral_x_m", "lateral_y_m", "tilt_x_rad", "tilt_y_rad"),
    (0.25, 2.5e-4, 2.5e-4, 0.005, 0.005), default_scale=1.0, max_scale=4.0)
"""The IRB140 expert's residual space on the insertion, in its own terms, per link period: a correction of the
force set point along the peg (±0.25 N at scale 1), a lateral offset of the commanded position across the peg's
axis (±0.25 mm, the clearance) and a rotation of the commanded orientation about the tool's x and y axes (±5 mrad,
beside the hole's 3–5° tilt that the moment law accommodates), both in the tool frame. Default authority 1
(uniform random residuals at it keep the expert's ``train``-level success; at 4 they fail every episode,
measured). The force set-point
correction acts once the PI laws do (the peg is pressed home while the contact machine is still in FORCE_STAB);
on the surface tasks once the machine is in TASK (it stabilises on the nominal set point: a corrected one would
hold it there)."""
IRB140_ACTION_SPACE = action_space(6, 3e-4, what="q")
"""The IRB140 expert's additive space: the six joint targets normalised to the joint half-ranges (≈ 3 rad):
authority 3e-4 is ≈ 1 mrad per joint (at 3e-3 random residuals make its episodes fail: docs/residual.md)."""


def _kind(env: gym.Env) -> str:
    base = env.unwrapped
    if not isinstance(base, ContactEnv):
        raise TypeError(f"expected an fpgym env, got {type(base).__name__}")
    return base.interface.kind


class ZeroPolicy(Correctable):
    """The zero action (no expert): under :class:`fpgym.wrappers.Residual` with ``scale=1`` a policy learns the
    whole action ("from scratch")."""

    SIGNALS: tuple[str, ...] = ()

    def __init__(self, env: gym.Env) -> None:
        self._zero = np.zeros(env.action_space.shape, dtype=np.float32)
        self.residual_spaces = (action_space(int(np.prod(env.action_space.shape)), 1.0),)  # the whole action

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


class PositionForcePolicy(Correctable):
    """The thesis' position-based force/moment controller on the IRB140 ([TH]; docs/position_force.md) as a policy.

    Per link period: the contact machine (APPROACH → FORCE_STAB → TASK → STOP) watches the measured force along
    the tool axis; the planner gives the desired TCP position (a cubic-law approach straight down at the
    thesis' average 15 mm/s, the held pose after contact, then the task motion: along +y for polishing, down
    the hole for insertion); the PI force law adds the displacement ``p_c = R_e u_f`` (R_e from the *commanded*
    joints: the IRC5 link is one-way); for insertion the PI moment law with quaternion accommodation regulates
    the moment about y_e to zero (orientation ``Q_r``); the joint target is the damped-least-squares IK of
    ``(p_d + p_c, Q_r)``. It reads the observation (targets, wrist sensor, time) and the frozen description
    (the task's planned geometry, the robot, its start pose) — never the true contact force, the surface's
    height or the hole's pose — and publishes its machine's state as :attr:`state`.

    Force gains: polishing (27) K_Pf = diag(0, 1, 1) mm/N, K_If = diag(0, 1, 5) mm/(N·s); insertion (ours) the same
    with x compliant too (diag(1, 1, 1), diag(1, 1, 5)), so that the peg can centre itself in the hole.

    The range it is meant for (:mod:`fpgym.eval.expert_range`): the ``train`` randomisation level — workpiece/fixture
    stiffness 0.67–1.33× (200–400 N/m), friction 0.5–1.5×, sensor noise and bias up to 1.5×. The ``test`` level
    goes beyond it (workpieces to 3.6 kN/m, noise and bias to 2×), where its fixed gains lose accuracy.

    With ``privileged=True`` it is a *privileged* controller, the reference for what is reachable: at each episode
    start it takes the ground truth (``env.unwrapped.randomization``) — polishing: the gains along the tool axis
    divided by the workpiece's true stiffness factor where it is above 1 (a constant loop gain k_e·K: the fixed
    gains ring on stiff workpieces), and the true friction: while the tool slides along the path, the force law's
    set point includes the friction force ζ·F_d it drags along (else its feed-direction integral winds up on the
    friction and holds the tool short of the path's end once the friction is Coulomb); insertion: the hole's true
    pose (the approach along its true axis, the peg tilted with it); a tilted workpiece (``surface_tilt_deg``): the
    task motion along its true slope.

    With ``gain_schedule=True`` (the ``expert-scheduled`` policy; surface tasks; not in the thesis) the gains along
    the tool axis are scheduled on the workpiece's stiffness as the controller *measures* it — not the ground
    truth: :class:`StiffnessEstimator` fits the measured axial force against the commanded axial position by
    recursive least squares while the tool is held in contact (force stabilisation and the wait before the task
    motion; frozen once the tool slides, where the surface's height along the path would bias the fit; its prior
    the env's nominal stiffness), and the gains are divided by ``k̂ / k_design`` where that is above 1
    (:data:`GAIN_DESIGN_STIFFNESS_N_PER_M`, the workpiece the gains are for) — the privileged controller's rule on
    an estimate.

    A residual policy corrects it in its own terms (:attr:`residual_spaces`: :data:`SURFACE_SPACE` or
    :data:`INSERT_SPACE`, then the joint targets :data:`IRB140_ACTION_SPACE`; :meth:`act`).

    Args:
        env: an IRB140 env (possibly wrapped).
        force_law: PI force law (default as above).
        moment_law: PI moment law (default: gains (28) on μ_y; used by the insertion task).
        fsm: contact machine options (default: t1 0.3 s, t2 0.9 s, band 10 %, 8 samples).
        privileged: the model-privileged controller (above).
        gain_schedule: schedule the axial gains on the estimated stiffness (above).

    Raises:
        ValueError: ``gain_schedule`` on the insertion task (its axial loop presses on the hole's bottom, whose
            fixture stiffness the gains do not follow), or together with ``privileged``.
    """

    def __init__(self, env: gym.Env, force_law: Any = None, moment_law: Any = None, fsm: Any = None,
                 privileged: bool = False, gain_schedule: bool = False) -> None:
        self.env = _env_with(env, "link")
        desc = self.env.description
        spec, robot = desc.task_spec, desc.robot
        self.insert = desc.mode == "insertion"
        dt = robot.control_dt
        default_kp = (1.0, 1.0, 1.0) if self.insert else (0.0, 1.0, 1.0)
        default_ki = (1.0, 1.0, 5.0) if self.insert else (0.0, 1.0, 5.0)
        self.force_law = force_law if force_law is not None else ForceLaw(default_kp, default_ki, dt=dt)
        self._gains = (self.force_law.kp_mm_per_n, self.force_law.ki_mm_per_ns)
        self.privileged = bool(privileged)
        self.gain_schedule = bool(gain_schedule)
        if self.gain_schedule and (self.insert or self.privileged):
            raise ValueError("gain_schedule applies to the surface tasks, not with privileged (got "
                             f"task {desc.task!r}, privileged={self.privileged})")
        self.stiffness = StiffnessEstimator(float(robot.extra["stiffness_n_per_m"])) if self.gain_schedule else None
        self._k_design = GAIN_DESIGN_STIFFNESS_N_PER_M
        self.moment_law = moment_law if moment_law is not None else MomentLaw(dt=dt)
        self.fsm = fsm if fsm is not None else ContactFSM(h_d=spec.force_n)
        self.model = build_pinocchio(robot.robot)
        self.data = self.model.createData()
        self.tcp = self.model.getFrameId(TOOL_FRAME)
        self._spec = spec
        self._tool_down = robot.extra["tool_rotation"]
        self.q_mid, self.q_half = robot.extra["q_mid"], robot.extra["q_half"]
        self.force_d = spec.force_n
        self._start = robot.extra["start_pose"].translation.copy()
        self.residual_spaces = (INSERT_SPACE if self.insert else SURFACE_SPACE, IRB140_ACTION_SPACE)
        self._dims = {name: i for i, name in enumerate(self.residual_spaces[0].dims)}
        self._plan(np.zeros(3), 0.0)
        self.reset()

    def _plan(self, offset: np.ndarray, tilt_y_rad: float) -> None:
        """The approach and the task motion, for a hole shifted by ``offset`` and tilted about y (the planned
        hole: zero; the privileged controller: the true ones)."""
        spec = self._spec
        c, s = np.cos(tilt_y_rad), np.sin(tilt_y_rad)
        tilt = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        self.rot_d = tilt @ self._tool_down
        self.q_d = quat_from_matrix(self.rot_d)
        down = -tilt[:, 2]  # along the (true) axis, into the hole
        # 20 mm below any surface the task may draw (its documented range) / below the hole's bottom: the approach
        # ends in contact, so the measured force crosses the threshold even on a soft workpiece or fixture
        extra = 0.02 + (spec.hole_depth_m if self.insert else -min(0.0, getattr(spec.surface_offset, "low", 0.0)))
        self.approach_depth = spec.start_gap_m + extra
        mouth = np.asarray(spec.start_point, dtype=float) + offset if self.insert else None
        self.approach_from = self._start if mouth is None else mouth - spec.start_gap_m * down
        self._down = np.array([0.0, 0.0, -1.0]) if mouth is None else down
        self.approach_time = self.approach_depth / spec.approach_speed_mps  # cubic law: this average, 1.5× peak
        if self.insert:  # 5 mm past the target depth: the force law then seats the peg on the bottom
            self._motion = (spec.insert_depth_m + 0.005, 4.0, down)
        else:  # along the path as the task plans it (``spec.feed``; the privileged controller: the true one)
            self._motion = (spec.path_length_m, spec.task_duration_s, None)
        self._path_spec = spec
        self._s = 0.0

    def _take_truth(self) -> None:
        """The privileged controller's episode ground truth (class docstring)."""
        draws = self.env.randomization
        kp, ki = self._gains
        if self.insert:
            offset = np.array([draws.get("hole_offset_x_m", 0.0), draws.get("hole_offset_y_m", 0.0),
                               draws.get("surface_offset_m", 0.0)])
            self._plan(offset, np.radians(draws.get("hole_tilt_deg", 0.0)))
        else:
            k = 1.0 / max(1.0, draws.get("stiffness_scale", 1.0))  # lowered on stiffer workpieces only: raised
            # on softer ones (×2–3) the gains met the sensor's lag in a limit cycle (measured), and the fixed gains
            # hold there
            self.force_law.kp_mm_per_n = (kp[0], kp[1], kp[2] * k)
            self.force_law.ki_mm_per_ns = (ki[0], ki[1], ki[2] * k)
            self._friction_n = self._spec.friction * draws.get("friction_scale", 1.0) * self.force_d
            self._path_spec = self._spec.with_truth(draws)  # the task motion along the true surface

    def _schedule(self, ratio: float) -> None:
        """The axial gains divided by ``ratio`` where it is above 1 (the nominal gains below)."""
        kp, ki = self._gains
        k = 1.0 / max(1.0, ratio)
        self.force_law.kp_mm_per_n = (kp[0], kp[1], kp[2] * k)
        self.force_law.ki_mm_per_ns = (ki[0], ki[1], ki[2] * k)

    @property
    def state(self) -> ContactState:
        """The contact machine's state (APPROACH, FORCE_STAB, TASK, STOP)."""
        return self.fsm.state

    def reset(self) -> None:
        """A new episode."""
        self._friction_n = 0.0  # the friction the force law expects along the feed (privileged: ζ·F_d, true ζ)
        if self.privileged:
            self._take_truth()
        if self.stiffness is not None:
            self.stiffness.reset()
            self._schedule(1.0)
        self.force_law.reset()
        self.moment_law.reset(self.q_d)
        self.fsm.reset(0.0)
        self.p_prev = self.approach_from.copy()
        self._commanded = self.approach_from.copy()  # the last TCP position sent (p_d + p_c) [m]
        self.p_hold: np.ndarray | None = None
        self.t_task: float | None = None
        self.done = False
        self._correction = (np.zeros(3), np.zeros(3))

    def _planned(self, t: float) -> np.ndarray:
        state = self.fsm.state
        if state is ContactState.APPROACH:
            s, _, _ = cubic(t, 0.0, self.approach_time, self.approach_depth)
            return self.approach_from + s * self._down
        if state is ContactState.FORCE_STAB or not self.fsm.task_started:
            return self.p_hold
        if self.t_task is None:
            self.t_task = t
        length, duration, direction = self._motion
        s, _, _ = cubic(t, self.t_task, self.t_task + duration, length)
        self.done = t >= self.t_task + duration
        self._s = s
        return self.p_hold + (s * direction if direction is not None else self._path_spec.feed(s))

    def act(self, obs: np.ndarray, correction: np.ndarray, space: ResidualSpace) -> np.ndarray:
        """The joint targets with a residual correction: added to them (``"action"``) or applied in the
        controller's own terms (``"task"``: :data:`SURFACE_SPACE`, :data:`INSERT_SPACE`); zero: the expert's."""
        if space.additive:
            return additive_act(self, obs, correction)
        return self(obs, correction if correction.any() else None)

    def __call__(self, obs: np.ndarray, correction: np.ndarray | None = None) -> np.ndarray:
        """Normalised joint targets for an observation, with a correction in its ``"task"`` residual space's units
        (``None``: none)."""
        if self.env.step_index == 0:
            self.reset()
        q_cmd, f_e, mu_e = obs[_Q_CMD], obs[_FORCE], obs[_MOMENT]
        t = float(obs[_TIME][0])
        before = self.fsm.state
        state = self.fsm.update(t, float(f_e[2]), trajectory_done=self.done)
        gain = offset = tilt = None
        force_d = self.force_d
        if correction is not None:  # the residual, in the controller's terms (SURFACE_SPACE, INSERT_SPACE)
            c, dims = np.asarray(correction, dtype=float), self._dims
            # surface tasks: the machine stabilises on the nominal set point, corrected in TASK only; the insertion
            # happens while it stabilises (the force law presses the peg home), corrected once the PI acts
            if state is ContactState.TASK or (self.insert and self.fsm.pi_active):
                force_d = force_d + c[dims["force_setpoint_n"]]
            offset = np.zeros(3)
            for axis, name in enumerate(("lateral_x_m", "lateral_y_m", "axial_offset_m")):
                if name in dims:
                    offset[axis] = c[dims[name]]
            if "axial_gain_log2" in dims:
                gain = np.array([1.0, 1.0, 2.0 ** c[dims["axial_gain_log2"]]])
            if "tilt_x_rad" in dims:
                tilt = np.array([c[dims["tilt_x_rad"]], c[dims["tilt_y_rad"]], 0.0])
        if before is ContactState.APPROACH and state is ContactState.FORCE_STAB:
            self.p_hold = self.p_prev.copy()  # the planned pose just before the crossing
        p_d = self._planned(t)
        self.p_prev = p_d.copy()
        pin.framesForwardKinematics(self.model, self.data, q_cmd)
        r_e = self.data.oMf[self.tcp].rotation  # sensor frame = TCP frame (same rotation), from the targets
        active = self.fsm.pi_active
        f_d = np.array([0.0, 0.0, force_d])
        if self._friction_n and self.t_task is not None and not self.done:  # sliding along the feed direction
            f_d += r_e.T @ (self._friction_n * self._path_spec.feed_tangent(self._s))  # the tool drags the surface
            # along with it
        if self.stiffness is not None and active and self.t_task is None:  # held in contact: fit, schedule
            axis = r_e[:, 2]  # the tool axis (world), along which the commanded position presses
            self.stiffness.update(float(axis @ self._commanded), float(f_e[2]))
            self._schedule(self.stiffness.k_n_per_m / self._k_design)
        p_c = self.force_law(f_d, f_e, r_e, active=active, gain=gain)
        rot = self.rot_d
        if self.insert:
            rot = quat_to_matrix(self.moment_law(np.zeros(3), mu_e, r_e, self.q_d, active=active))
        if offset is not None:
            p_c = p_c + r_e @ offset
        if tilt is not None:
            rot = rot @ pin.exp3(tilt)  # about the tool's own axes
        self._correction = (r_e.T @ p_c, pin.log3(rot @ self.rot_d.T))  # sensor-frame displacement, rotation
        q_target = q_cmd
        if state is not ContactState.STOP:
            try:
                q_target = solve_ik(self.model, self.data, self.tcp, pin.SE3(rot, p_d + p_c), q_cmd, tol=1e-14)
                self._commanded = p_d + p_c
            except IKError:  # unreachable this period: hold the last target
                pass
        self.action = ((q_target - self.q_mid) / self.q_half).astype(np.float32)
        return self.action

    SIGNALS = ("fsm_state", "force_integral_ns", "moment_integral_nms", "correction_m", "rotation_rad", "action")
    """The internal signals :meth:`signals` returns, in order (``fsm_state`` one-hot of 4, then 3, 3, 3, 3 and
    ``action`` 6)."""

    def signals(self) -> np.ndarray:
        """What the controller computed at its last call, for a policy that corrects it: its contact machine's
        state (one-hot APPROACH, FORCE_STAB, TASK, STOP), its force-law and moment-law integrals (sensor frame
        [N·s], [N·m·s]), its last correction of the planned pose — the displacement p_c in the sensor frame [m]
        and the rotation of the commanded orientation from the planned one (world, rotation vector) [rad] — and
        the action it returned (22 floats)."""
        out = np.zeros(22)
        out[int(self.fsm.state)] = 1.0  # one-hot of the state
        out[4:7], out[7:10] = self.force_law.integral, self.moment_law.integral
        if hasattr(self, "action"):
            out[10:13], out[13:16] = self._correction
            out[16:] = self.action
        return out


_Q_CMD, _FORCE, _MOMENT, _TIME = (IRB140_OBS_LAYOUT[k] for k in ("q_cmd", "force", "moment", "time"))


class StiffnessEstimator:
    """Least squares of the contact's stiffness from the controller's own signals: the measured axial force f
    against the commanded axial position x (the link's targets; no measured position crosses the IRC5 link),
    ``f ≈ k·x + b`` with the unknown contact point in the offset b. Both signals are averaged over ``window``
    periods first: an even window removes the period-2 ringing of the fixed gains on a stiff workpiece, at whose
    frequency the servo's lag makes the commanded position a poor regressor. Recursive, no forgetting (the
    stiffness is constant through a contact).

    What it estimates is the *effective* stiffness of the loop — the workpiece in series with the servo's
    compliance — which is what sets the force loop's gain: below the workpiece's on stiff ones (measured on the
    ``test`` level: 0.7–1.7 kN/m for 1.3–3.4 kN/m workpieces), so the scheduled gains stay above the privileged
    controller's.

    The prior is the nominal stiffness, worth ``prior_mm`` of displacement: once the fit has seen a few times that,
    the data rule (a 3.6 kN/m workpiece at 1.5 N is 0.4 mm deep).

    Args:
        k_nominal: the nominal stiffness the gains were designed for [N/m].
        window: periods averaged before the fit (even).
        prior_mm: weight of the prior [mm of displacement].
    """

    def __init__(self, k_nominal: float, window: int = 4, prior_mm: float = 0.2) -> None:
        self.k_nominal = float(k_nominal)
        self.window, self.prior_m = int(window), prior_mm * 1e-3
        self.reset()

    def reset(self) -> None:
        """A new contact: the nominal stiffness, no data."""
        self.theta = np.array([self.k_nominal, 0.0])  # k [N/m], offset [N]
        self.p = np.diag([1.0 / self.prior_m**2, 1e6])  # covariance: offset unknown, k worth prior_m of travel
        self._samples: list[tuple[float, float]] = []
        self._x_ref: float | None = None

    @property
    def k_n_per_m(self) -> float:
        """The estimate [N/m] (at least a tenth of the nominal)."""
        return max(float(self.theta[0]), 0.1 * self.k_nominal)

    def update(self, x_m: float, force_n: float) -> None:
        """One period: the commanded axial position [m] and the measured axial force [N]."""
        self._samples.append((x_m, force_n))
        if len(self._samples) < self.window:
            return
        x, f = np.mean(self._samples, axis=0)
        self._samples.pop(0)
        if self._x_ref is None:
            self._x_ref = x
        phi = np.array([x - self._x_ref, 1.0])
        p = self.p
        gain = p @ phi / (1.0 + phi @ p @ phi)
        self.theta = self.theta + gain * (f - phi @ self.theta)
        self.p = p - np.outer(gain, phi @ p)


def __getattr__(name: str) -> Any:
    """A name that left this module for the policy registry (``NAMED``, ``CLASSICAL``, ...) is an ``AttributeError``
    naming its new home (:data:`fpgym.retired.MOVED_NAMES`)."""
    from fpgym.retired import moved_name

    raise moved_name(__name__, name)
