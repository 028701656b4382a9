"""The IRB140's expert: the thesis' position-based force/moment controller with its contact state machine
(:mod:`fpgym.controllers.position_force`) wrapped as a policy on the joint-target link, and the stiffness estimate
its gain schedule runs on.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pinocchio as pin

from fpgym.controllers.planner import cubic
from fpgym.controllers.position_force import (
    ContactFSM,
    ContactState,
    ForceLaw,
    MomentLaw,
    RlsStiffness,
    SurfaceSlope,
    adaptive_gain_scales,
    jury_bound_n_per_m,
    quat_from_matrix,
    quat_to_matrix,
)
from fpgym.experts.common import env_with
from fpgym.interfaces.irb140 import IRB140_OBS_LAYOUT
from fpgym.residual.corrector import Correctable, additive_act
from fpgym.residual.space import (
    INSERT_SPACE,
    IRB140_ACTION_SPACE,
    SURFACE_FEED_SPACE,
    SURFACE_SPACE,
    ResidualSpace,
)
from fpgym.robots.kinematics import IKError, solve_ik
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio
from fpgym.validation import positive

GAIN_DESIGN_STIFFNESS_N_PER_M = 300.0
"""The workpiece stiffness the IRB140 force gains (27) are used with [N/m]: fpgym's compliant workpiece, well inside
their stable bound of ≈ 930 N/m ([TH] gains in mm/N; docs/position_force.md, "Gain units and stability")."""
ADAPTIVE_KP_LOOP = 0.1
"""The adaptive law's ceiling on the proportional loop gain k̂·K_P (tuned by baselines/tune_adaptive_stiffness.py)."""
ADAPTIVE_KI_LOOP = 1.0
"""The adaptive law's ceiling on the integral loop gain k̂·K_I·T (tuned by baselines/tune_adaptive_stiffness.py)."""
ADAPTIVE_PRIOR_N_PER_M = 6000.0
"""The adaptive law's cautious start [N/m]: the stiffest workpiece it is designed for (20× the nominal 300 N/m, the
top of the ``-v1`` ``ood-far`` range; ours, not tuned)."""
ADAPTIVE_FORGETTING = 0.98
"""The stiffness fit's forgetting factor λ per link period (ours, not tuned: a memory of ≈ 50 periods, 1.5 s, about
the force stabilisation's length, so that its first, fast samples fade)."""
ADAPTIVE_SLOPE_FORGETTING = 0.95
"""The surface-slope fit's forgetting factor λ per link period (tuned by baselines/tune_adaptive_stiffness.py)."""
ADAPTIVE_SLOPE_SIGNIFICANCE = 2.0
"""The slope's size in standard deviations at which half of it is fed forward (tuned by
baselines/tune_adaptive_stiffness.py)."""
APPROACH_SAMPLES = 5
"""The adaptive loop takes the approach's fit as its prior where the approach gave at least this many contact samples
(ours, not tuned: a workpiece softer than ≈ 400 N/m at the approach's ≈ 22 mm/s peak, where 1.5 N takes ≥ 5 periods
to build up; on a stiffer one the cautious prior stays)."""
_Q_CMD, _FORCE, _MOMENT, _TIME = (IRB140_OBS_LAYOUT[k] for k in ("q_cmd", "force", "moment", "time"))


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
    pose (the approach along its true axis, the peg tilted with it; on a stiff fixture it lands the peg on the true
    seat, :data:`STIFF_FIXTURE_SCALE`); a tilted workpiece (``surface_tilt_deg``): the
    task motion along its true slope.

    With ``gain_schedule=True`` (the ``expert-scheduled`` policy; surface tasks; not in the thesis) the gains along
    the tool axis are scheduled on the workpiece's stiffness as the controller *measures* it — not the ground
    truth: :class:`StiffnessEstimator` fits the measured axial force against the commanded axial position by
    recursive least squares while the tool is held in contact (force stabilisation and the wait before the task
    motion; frozen once the tool slides, where the surface's height along the path would bias the fit; its prior
    the env's nominal stiffness), and the gains are divided by ``k̂ / k_design`` where that is above 1
    (:data:`GAIN_DESIGN_STIFFNESS_N_PER_M`, the workpiece the gains are for) — the privileged controller's rule on
    an estimate. It is a measured negative (worse than the fixed gains on the ``-v1`` ids: docs/position_force.md,
    "Adaptive stiffness"), kept callable by name.

    With ``adaptive_stiffness=True`` (the ``adaptive-stiffness`` policy; surface tasks; not in the thesis;
    docs/position_force.md, "Adaptive stiffness") the axial gains follow the contact's stiffness as the controller
    measures it: once the tool is held in contact, :class:`~fpgym.controllers.position_force.RlsStiffness` fits the
    measured axial force against the axial position commanded a period earlier (forgetting ``adaptive_forgetting``,
    cautious prior ``adaptive_prior_n_per_m``: the gains start low; on a soft workpiece the approach's own fit is the
    prior, :data:`APPROACH_SAMPLES`), and
    :func:`~fpgym.controllers.position_force.adaptive_gain_scales` caps the loop gains k̂·K_P at
    ``adaptive_kp_loop`` and k̂·K_I·T at ``adaptive_ki_loop`` (inside Jury's bound 2a + b < 2 of the delayed loop),
    bumpless; the fit freezes once the tool slides. While it slides, with ``adaptive_slope`` (default),
    :class:`~fpgym.controllers.position_force.SurfaceSlope` fits the surface's height along the path from the same
    signals (forgetting ``adaptive_slope_forgetting``) and feeds its slope forward along the tool axis, shrunk by its
    uncertainty (``adaptive_slope_significance`` standard deviations: half fed forward).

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

    def __init__(
        self,
        env: gym.Env,
        force_law: Any = None,
        moment_law: Any = None,
        fsm: Any = None,
        privileged: bool = False,
        gain_schedule: bool = False,
        adaptive_stiffness: bool = False,
        adaptive_kp_loop: float = ADAPTIVE_KP_LOOP,
        adaptive_ki_loop: float = ADAPTIVE_KI_LOOP,
        adaptive_prior_n_per_m: float = ADAPTIVE_PRIOR_N_PER_M,
        adaptive_forgetting: float = ADAPTIVE_FORGETTING,
        adaptive_slope: bool = True,
        adaptive_slope_forgetting: float = ADAPTIVE_SLOPE_FORGETTING,
        adaptive_slope_significance: float = ADAPTIVE_SLOPE_SIGNIFICANCE,
    ) -> None:
        self.env = env_with(env, "link")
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
            raise ValueError(
                "gain_schedule applies to the surface tasks, not with privileged (got "
                f"task {desc.task!r}, privileged={self.privileged})"
            )
        self.stiffness = StiffnessEstimator(float(robot.extra["stiffness_n_per_m"])) if self.gain_schedule else None
        self.adaptive_stiffness = bool(adaptive_stiffness)
        if self.adaptive_stiffness and (self.insert or self.privileged or self.gain_schedule):
            raise ValueError(
                "adaptive_stiffness applies to the surface tasks, not with privileged or gain_schedule (got "
                f"task {desc.task!r}, privileged={self.privileged}, gain_schedule={self.gain_schedule})"
            )
        self.adaptive_loop = (
            positive("adaptive_kp_loop", adaptive_kp_loop),
            positive("adaptive_ki_loop", adaptive_ki_loop),
        )
        self.rls = (
            RlsStiffness(positive("adaptive_prior_n_per_m", adaptive_prior_n_per_m), forgetting=adaptive_forgetting)
            if self.adaptive_stiffness
            else None
        )
        self.approach_fit = RlsStiffness(self.rls.k_prior, forgetting=1.0) if self.rls is not None else None
        if self.rls is not None and not 0.0 < self.rls.forgetting <= 1.0:
            raise ValueError(f"adaptive_forgetting must be in (0, 1], got {adaptive_forgetting!r}")
        self.k_jury_n_per_m = jury_bound_n_per_m(self._gains[0][2], self._gains[1][2], dt)  # the thesis' axial
        # gains' bound [N/m]
        self.gain_scale = (1.0, 1.0)  # the adaptive law's factors on the axial K_P, K_I
        self.slope = (
            SurfaceSlope(
                adaptive_slope_forgetting, positive("adaptive_slope_significance", adaptive_slope_significance)
            )
            if self.adaptive_stiffness and adaptive_slope
            else None
        )
        if self.slope is not None and not 0.0 < self.slope.forgetting <= 1.0:
            raise ValueError(f"adaptive_slope_forgetting must be in (0, 1], got {adaptive_slope_forgetting!r}")
        self._dt = dt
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
        self.residual_spaces = (
            (INSERT_SPACE, IRB140_ACTION_SPACE)
            if self.insert
            else (SURFACE_SPACE, IRB140_ACTION_SPACE, SURFACE_FEED_SPACE)
        )
        self._space_dims = {s.name: {name: i for i, name in enumerate(s.dims)} for s in self.residual_spaces}
        self._plan(np.zeros(3), 0.0)
        self.reset()

    def _plan(self, offset: np.ndarray, tilt_y_rad: float, land: bool = False) -> None:
        """The approach and the task motion, for a hole shifted by ``offset`` and tilted about y (the planned
        hole: zero; the privileged controller: the true ones); ``land``: the approach ends
        :data:`SEAT_OVERTRAVEL_M` past the (true) seat instead of 20 mm past the bottom."""
        spec = self._spec
        c, s = np.cos(tilt_y_rad), np.sin(tilt_y_rad)
        tilt = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        self.rot_d = tilt @ self._tool_down
        self.q_d = quat_from_matrix(self.rot_d)
        down = -tilt[:, 2]  # along the (true) axis, into the hole
        # 20 mm below any surface the task may draw (its documented range) / below the hole's bottom: the approach
        # ends in contact, so the measured force crosses the threshold even on a soft workpiece or fixture
        extra = 0.02 + (spec.hole_depth_m if self.insert else -min(0.0, getattr(spec.surface_offset, "low", 0.0)))
        if land:
            extra = spec.insert_depth_m + SEAT_OVERTRAVEL_M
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
            offset = np.array(
                [
                    draws.get("hole_offset_x_m", 0.0),
                    draws.get("hole_offset_y_m", 0.0),
                    draws.get("surface_offset_m", 0.0),
                ]
            )
            land = draws.get("stiffness_scale", 1.0) > STIFF_FIXTURE_SCALE  # a soft landing on a stiff fixture
            self._plan(offset, np.radians(draws.get("hole_tilt_deg", 0.0)), land)
        else:
            k = 1.0 / max(1.0, draws.get("stiffness_scale", 1.0))  # lowered on stiffer workpieces only: raised
            # on softer ones (×2–3) the gains met the sensor's lag in a limit cycle (measured), and the fixed gains
            # hold there
            self.force_law.kp_mm_per_n = (kp[0], kp[1], kp[2] * k)
            self.force_law.ki_mm_per_ns = (ki[0], ki[1], ki[2] * k)
            self._friction_n = self._spec.friction * draws.get("friction_scale", 1.0) * self.force_d
            self._path_spec = self._spec.with_truth(draws)  # the task motion along the true surface

    def _adapt(self) -> None:
        """The axial gains for the current estimate (:func:`adaptive_gain_scales`), bumpless: the integral rescaled
        so that K_I·∫Δf, the displacement it holds, does not jump when K_I changes."""
        kp, ki = self._gains
        s_p, s_i = adaptive_gain_scales(self.rls.k_n_per_m, kp[2], ki[2], self._dt, *self.adaptive_loop)
        self.force_law.integral[2] *= self.gain_scale[1] / s_i
        self.gain_scale = (s_p, s_i)
        self.force_law.kp_mm_per_n = (kp[0], kp[1], kp[2] * s_p)
        self.force_law.ki_mm_per_ns = (ki[0], ki[1], ki[2] * s_i)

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
        if self.rls is not None:
            self.rls.reset()
            self.approach_fit.reset()
            self._adapt()
        if self.slope is not None:
            self.slope.reset()
        self._feed_m = 0.0  # the slope's feed-forward along the tool axis [m]
        self._s_sent = 0.0  # the path's progress of the last pose sent [m]
        self._pd_sent = self.approach_from.copy()  # the planned pose of the last pose sent [m]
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
        return self(obs, correction if correction.any() else None, space.name)

    def __call__(self, obs: np.ndarray, correction: np.ndarray | None = None, space: str | None = None) -> np.ndarray:
        """Normalised joint targets for an observation, with a correction in the units of its residual space
        ``space`` (``None``: its default, ``"task"``; ``correction=None``: none)."""
        if self.env.step_index == 0:
            self.reset()
        q_cmd, f_e, mu_e = obs[_Q_CMD], obs[_FORCE], obs[_MOMENT]
        t = float(obs[_TIME][0])
        before = self.fsm.state
        state = self.fsm.update(t, float(f_e[2]), trajectory_done=self.done)
        gain = offset = tilt = None
        feed = 0.0
        force_d = self.force_d
        if correction is not None:  # the residual, in the controller's terms (SURFACE_SPACE, INSERT_SPACE)
            c = np.asarray(correction, dtype=float)
            dims = self._space_dims[space or self.residual_spaces[0].name]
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
            if "feed_offset_m" in dims:
                feed = float(c[dims["feed_offset_m"]])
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
        if self.rls is not None and self.t_task is None:  # in contact, before the tool slides
            x_prev = float(r_e[:, 2] @ self._commanded)  # the axial command sent a period ago
            if state is ContactState.APPROACH:  # the approach's ramp into the surface: a prior for a soft one
                self.approach_fit.update(x_prev, float(f_e[2]))
            else:
                if before is ContactState.APPROACH and self.approach_fit.samples >= APPROACH_SAMPLES:
                    self.rls.theta[0] = self.approach_fit.k_n_per_m
                self.rls.update(x_prev, float(f_e[2]))
            self._adapt()
        p_c = self.force_law(f_d, f_e, r_e, active=active, gain=gain)
        if self.slope is not None and self.t_task is not None:  # sliding: the surface's slope, fed forward
            axis = r_e[:, 2]
            if f_e[2] > self.rls.contact_n:
                r = float(axis @ (self._commanded - self._pd_sent)) - float(f_e[2]) / self.rls.k_n_per_m
                self.slope.update(self._s_sent, r)
            if not self.done:
                self._feed_m += self.slope.slope * (self._s - self._s_sent)
            p_c = p_c + self._feed_m * axis
        rot = self.rot_d
        if self.insert:
            rot = quat_to_matrix(self.moment_law(np.zeros(3), mu_e, r_e, self.q_d, active=active))
        if offset is not None:
            p_c = p_c + r_e @ offset
        if feed and self.t_task is not None:  # along the path's feed direction, from the task motion's start
            tangent = self._path_spec.feed_tangent(self._s)
            p_c = p_c + feed * tangent / np.linalg.norm(tangent)
        if tilt is not None:
            rot = rot @ pin.exp3(tilt)  # about the tool's own axes
        self._correction = (r_e.T @ p_c, pin.log3(rot @ self.rot_d.T))  # sensor-frame displacement, rotation
        q_target = q_cmd
        if state is not ContactState.STOP:
            try:
                q_target = solve_ik(self.model, self.data, self.tcp, pin.SE3(rot, p_d + p_c), q_cmd, tol=1e-14)
                self._commanded = p_d + p_c
                self._pd_sent, self._s_sent = p_d, self._s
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


STIFF_FIXTURE_SCALE = 2.0
"""Insertion, privileged: on a hole fixture stiffer than this factor of the nominal, the approach ends
:data:`SEAT_OVERTRAVEL_M` past the true seat (its cubic law lands the peg there at rest) instead of 20 mm past it.
Aligned on the true axis, the peg meets no wall on the way down, and at 15 mm/s into a 1.2–3.6 kN/m fixture the
seat's impact was its whole force error: e3 RMS 1.68 N against the expert's 0.63 N on the ``test`` level; with the
landing 0.51 N (20 seeds). On the nominal fixture the deep approach is the better one (0.45 N; landing: 0.90 N)."""
SEAT_OVERTRAVEL_M = 0.0005
"""How far past the true seat the privileged insertion's landing approach ends [m] (0.5 mm: 0.51 N; 1 mm: 0.57 N;
2 mm: 0.73 N on the ``test`` level, measured)."""

IRB140_VARIANTS = ("ours",)
"""The IRB140 expert's variants: the thesis' controller as fpgym runs it, only (``lq`` and ``paper`` are the PUMA
torque split's)."""
IRB140_OPTIONS = frozenset(
    {
        "force_law",
        "moment_law",
        "fsm",
        "privileged",
        "gain_schedule",
        "adaptive_stiffness",
        "adaptive_kp_loop",
        "adaptive_ki_loop",
        "adaptive_prior_n_per_m",
        "adaptive_forgetting",
        "adaptive_slope",
        "adaptive_slope_forgetting",
        "adaptive_slope_significance",
    }
)
""":class:`PositionForcePolicy`'s options."""
