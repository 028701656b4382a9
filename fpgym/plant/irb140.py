"""The IRB140 plant: an industrial position interface (IRC5-like) over stiff joint servos, a wrist F/T sensor."""

from __future__ import annotations

import os

import mujoco
import numpy as np

from fpgym.plant.base import ScenePlant
from fpgym.plant.hole import FIXTURE_JOINTS, hole_scene_placeholders
from fpgym.plant.scene import ContactParams, build_scene_xml, compile_scene, workpiece_placeholders
from fpgym.robots.model import PositionServo, RobotParams


class Irb140Plant(ScenePlant):
    """MuJoCo simulation of the IRB140 behind a position-only interface, pressing a probe on a spring-mounted
    workpiece.

    Every control period (``control_dt``, 0.03 s: the thesis' RS-232 link at 33 Hz) one joint target is accepted.
    The controller moves its internal setpoint linearly from the previous target to the new one over the period,
    limited to the joints' maximum speeds, and the stiff position servos track that setpoint at the
    physics rate. With ``latency_steps = 1`` a target takes effect one period late (the serial link's sample).

    Args:
        robot: the robot (``PositionServo`` drives).
        scene: scene template: a name in ``envs/scenes``, or a path object (:func:`fpgym.resources.scene_template`).
        timestep: physics step [s].
        control_dt: link period [s] (a multiple of ``timestep``).
        surface_z_m: nominal height of the workpiece's top [m].
        workpiece_center_xy: workpiece centre [m].
        stiffness_n_per_m: k_e of the workpiece spring [N/m].
        damping_n_s_per_m: c_e of the workpiece spring [N·s/m].
        contact: probe–workpiece contact parameters.
        latency_steps: 0 or 1 control periods of transport delay.
        max_contact_force_n: divergence threshold [N].
        hole: ``(half width, depth)`` [m] of a square hole in a sprung block instead of the sprung plate.
        placeholders: further scene-template placeholders (a task's own scene).
        task: the task the scene is for, as a message names it (:func:`fpgym.plant.scene.build_scene_xml`).
    """

    def __init__(
        self,
        robot: RobotParams,
        *,
        scene: str | os.PathLike[str],
        timestep: float,
        control_dt: float,
        surface_z_m: float,
        workpiece_center_xy: tuple[float, float],
        stiffness_n_per_m: float,
        damping_n_s_per_m: float,
        contact: ContactParams,
        latency_steps: int,
        max_contact_force_n: float,
        hole: tuple[float, float] | None = None,
        placeholders: dict[str, str] | None = None,
        task: str = "",
    ) -> None:
        if not all(isinstance(d, PositionServo) for d in robot.drives):
            raise ValueError("the IRB140 plant needs PositionServo drives")
        self.substeps = int(round(control_dt / timestep))
        self.stiffness_n_per_m = float(stiffness_n_per_m)  # the nominal spring (randomised by the interface)
        extra: dict[str, str] = {"stiffness": f"{stiffness_n_per_m:.17g}", "damping": f"{damping_n_s_per_m:.17g}"}
        if hole is not None:  # (half width, depth) of a square hole whose top centre is the "surface" point
            extra.update(
                hole_scene_placeholders(
                    workpiece_center_xy,
                    surface_z_m,
                    hole,
                    contact,
                    stiffness_n_per_m=stiffness_n_per_m,
                    damping_n_s_per_m=damping_n_s_per_m,
                )
            )
        self.xml = build_scene_xml(
            robot,
            scene=scene,
            timestep=timestep,
            surface_z_m=surface_z_m,
            workpiece_center_xy=workpiece_center_xy,
            workpiece_half_xy=(0.15, 0.2) if hole is None else (0.05, 0.05),
            contact=contact,
            impratio=contact.impratio,
            workpiece_thickness_m=0.02 if hole is None else (hole[1] + 0.01),
            substeps=self.substeps,
            **extra,
            **(placeholders or {}),
            task=task,
            required=(
                *workpiece_placeholders(placeholders, hole is not None, contact is not None),
                *(("stiffness", "damping") if hole is None else ()),
            ),  # the compliant workpiece's spring
        )
        model = compile_scene(self.xml)
        super().__init__(robot, model, max_contact_force_n, self.substeps * timestep)
        self.latency_steps = int(latency_steps)
        if self.latency_steps not in (0, 1):
            raise ValueError("latency_steps must be 0 or 1")
        self.max_speed = np.array([d.max_speed for d in robot.drives])
        self.lower = np.array([j.limits_rad[0] for j in robot.joints])
        self.upper = np.array([j.limits_rad[1] for j in robot.joints])
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "workpiece_spring")
        self._spring_qpos = int(model.jnt_qposadr[jid]) if jid >= 0 else None
        self.workpiece_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "workpiece")
        fixture = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in FIXTURE_JOINTS]
        self._fixture_qpos = [int(model.jnt_qposadr[j]) for j in fixture] if min(fixture) >= 0 else None
        self._max_step = self.max_speed * self._step_s  # the largest setpoint change per period [rad]
        self._inv_step_s = 1.0 / self._step_s
        self.setpoint = np.zeros(self.dof)
        self.pending = np.zeros(self.dof)

    def reset(self, q: np.ndarray, surface_offset_m: float = 0.0) -> None:
        """Arm at rest at ``q`` (servo setpoints there); workpiece at rest ``surface_offset_m`` above nominal."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[: self.dof] = q
        if self._spring_qpos is not None:
            m.qpos_spring[self._spring_qpos] = surface_offset_m
            d.qpos[self._spring_qpos] = surface_offset_m
        d.act[: self.dof] = q  # the servos' setpoints (robots.mjcf.robot_actuators); ctrl is their rate
        d.ctrl[:] = 0.0
        self.setpoint = np.array(q, dtype=float)
        self.pending = self.setpoint.copy()
        mujoco.mj_forward(m, d)
        self.mark_healthy()

    def command(self, q_target: np.ndarray) -> None:
        """Accepts one joint target [rad] (clipped to the ranges) and runs one link period."""
        target = np.clip(np.asarray(q_target, dtype=float), self.lower, self.upper)
        if self.latency_steps:
            target, self.pending = self.pending, target
        step = np.clip(target - self.setpoint, -self._max_step, self._max_step)
        d = self.data
        d.act[: self.dof] = self.setpoint  # exactly the last target (no drift from the integration below)
        self.setpoint = self.setpoint + step
        # the setpoint's rate over the period: MuJoCo's integrator activation moves it linearly to the target,
        # (k+1)/n of the step in physics step k (actearly), as the industrial controller's interpolation
        np.multiply(step, self._inv_step_s, out=d.ctrl)
        self._t_expected += self._step_s
        mujoco.mj_step(self.model, d, self.substeps)

    def raw_wrench(self) -> np.ndarray:
        """The wrench the flange exerts on the tool, in the sensor (flange) frame [N, N·m] — MuJoCo's force and
        torque sensors. Once tared on the unloaded tool (its weight), it is the wrench the tool exerts on the
        environment (in quasi-static contact): f_e of the thesis."""
        return self.wrist_wrench()

    def place_workpiece(self, offset: np.ndarray, tilt_y_rad: float) -> None:
        """Rest pose of the hole block's compliant fixture: shifted by ``offset`` (x, y, z) [m] and tilted about y
        [rad]; the block starts at rest there."""
        if self._fixture_qpos is None:
            raise ValueError("this scene has no compliant fixture")
        for adr, value in zip(self._fixture_qpos, [*np.asarray(offset, dtype=float)[:3], tilt_y_rad]):
            self.model.qpos_spring[adr] = value
            self.data.qpos[adr] = value
        mujoco.mj_forward(self.model, self.data)

    @property
    def has_spring(self) -> bool:
        """The scene's workpiece sits on a vertical spring (polishing)."""
        return self._spring_qpos is not None

    @property
    def has_fixture(self) -> bool:
        """The scene's hole block sits on a compliant fixture (insertion)."""
        return self._fixture_qpos is not None

    @property
    def surface_height_m(self) -> float:
        """Current height of the workpiece top above its nominal [m] (ground truth; 0 for a static block)."""
        return 0.0 if self._spring_qpos is None else float(self.data.qpos[self._spring_qpos])
