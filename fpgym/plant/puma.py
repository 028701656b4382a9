"""The PUMA plant: DC-motor drives (``<dcmotor>``) and zero-order-hold stepping on a :class:`ScenePlant`, with
the drives' Coulomb friction as MuJoCo's joint friction loss (default) or as the controller's smooth model."""

from __future__ import annotations

import os

import mujoco
import numpy as np

from fpgym.plant.base import ScenePlant
from fpgym.plant.hole import hole_scene_placeholders
from fpgym.plant.kernels import drive_command
from fpgym.plant.scene import (
    ContactParams,
    build_scene_xml,
    compile_scene,
    gravity_holding_current,
    workpiece_placeholders,
)
from fpgym.robots.model import RobotParams

DRIVE_FRICTION = ("frictionloss", "smooth", "none")
"""How the plant carries the drives' Coulomb friction ri·Mdf (``docs/plant.md``, "Drive friction")."""
SMOOTH_COULOMB_SPEED = 0.1
"""ω₀ of the smooth model ri·Mdf·tanh(ω/ω₀) [rad/s, motor side]: the torque-split controller's own
(``TorqueSplitConfig.coulomb_speed``)."""


class PumaPlant(ScenePlant):
    """MuJoCo simulation of a PUMA arm on ``<dcmotor>`` drives pressing a tool on a workpiece.

    Control is a zero-order hold: :meth:`step` applies armature voltages for ``substeps`` physics steps.

    Args:
        robot: parameter set (kinematics, inertia, drives, tool).
        scene: scene template: a name in ``envs/scenes``, or a path object (:func:`fpgym.resources.scene_template`).
        timestep: physics step [s].
        substeps: physics steps per control step.
        surface_z_m: workpiece top height [m].
        workpiece_center_xy: workpiece centre [m].
        contact: tool–workpiece contact; ``None`` disables the collision.
        max_contact_force_n: a normal force above this counts as divergence [N].
        hole: ``(half width, depth)`` [m] of a rigid square hole instead of the flat workpiece (insertion).
        drive_friction: the drives' Coulomb friction: ``"frictionloss"`` (MuJoCo's joint friction loss, a soft
            constraint: it sticks, and creeps at low speed), ``"smooth"`` (ri·Mdf·tanh(ω/ω₀) of the motor speed,
            :data:`SMOOTH_COULOMB_SPEED`, applied as a joint force before every physics step — explicit, so the
            step must resolve its slope ri²·Mdf/ω₀: ``timestep`` < J·ω₀/Mdf, 0.167 ms with [FZ]'s drives) or
            ``"none"``.
        impratio: MuJoCo's ``<option impratio>`` (the contact's; used as given in position-only mode).
        placeholders: further scene-template placeholders (a task's own scene).
        task: the task the scene is for, as a message names it (:func:`fpgym.plant.scene.build_scene_xml`).
    """

    def __init__(
        self,
        robot: RobotParams,
        *,
        scene: str | os.PathLike[str],
        timestep: float,
        substeps: int,
        surface_z_m: float,
        workpiece_center_xy: tuple[float, float],
        contact: ContactParams | None,
        max_contact_force_n: float,
        hole: tuple[float, float] | None = None,
        drive_friction: str,
        impratio: float,
        placeholders: dict[str, str] | None = None,
        task: str = "",
    ) -> None:
        if drive_friction not in DRIVE_FRICTION:
            raise ValueError(f"unknown drive_friction {drive_friction!r}; choose one of {DRIVE_FRICTION}")
        self.drive_friction = drive_friction
        self.substeps = int(substeps)
        extra: dict[str, str] = {}
        if hole is not None:  # (half width, depth) of a rigid square hole whose top centre is the surface point
            if contact is None:
                raise ValueError("a hole needs the tool's contact")
            extra = hole_scene_placeholders(workpiece_center_xy, surface_z_m, hole, contact, fixture=False)
        self.xml = build_scene_xml(
            robot,
            scene=scene,
            timestep=timestep,
            surface_z_m=surface_z_m,
            workpiece_center_xy=workpiece_center_xy,
            workpiece_half_xy=(0.2, 0.25) if hole is None else (0.05, 0.05),
            contact=contact,
            impratio=impratio,
            workpiece_thickness_m=None if hole is None else hole[1] + 0.01,
            substeps=self.substeps,
            **extra,
            **(placeholders or {}),
            task=task,
            required=workpiece_placeholders(placeholders, hole is not None, contact is not None),
        )
        model = compile_scene(self.xml)
        super().__init__(robot, model, max_contact_force_n, self.substeps * timestep)
        if model.nv != self.dof:
            raise ValueError(f"the scene must have the arm's {self.dof} joints as its only dofs, has {model.nv}")
        self.gear = np.array([d.gear for d in robot.drives])
        self.torque_gain = np.array([d.gear * d.torque_const for d in robot.drives])  # joint torque per A
        self.voltage_max = np.array([d.voltage_max for d in robot.drives])
        self._clipped = np.zeros(self.dof)
        coulomb = np.array([d.joint_coulomb for d in robot.drives])  # ri·Mdf [N·m, joint side]
        if drive_friction != "frictionloss":
            model.dof_frictionloss[: self.dof] = 0.0
        if drive_friction == "smooth":
            slope = coulomb * self.gear / SMOOTH_COULOMB_SPEED  # d(friction)/d(joint speed) at rest [N·m·s/rad]
            rotor = np.array([d.rotor_inertia for d in robot.drives]) * self.gear**2  # reflected: ≤ the joint's
            limit = float(np.min(rotor / slope))
            if timestep >= limit:
                raise ValueError(
                    f"drive_friction='smooth' needs timestep < {limit:.3g} s (its slope at rest, "
                    f"{slope.max():.0f} N·m·s/rad, is applied explicitly); got {timestep:g}"
                )
        self.coulomb_nm = coulomb if drive_friction == "smooth" else np.zeros(self.dof)
        """Amplitude of the smooth drive friction per joint [N·m, joint side] (zero unless ``"smooth"``; the
        robot interface's randomisation scales it as it scales the friction loss)."""
        self._qfrc = self.data.qfrc_applied[: self.dof]
        self._qvel = self.data.qvel[: self.dof]
        self._omega_scale = self.gear / SMOOTH_COULOMB_SPEED

    def reset(self, q: np.ndarray, hold_gravity: bool = True) -> None:
        """Puts the arm at rest at ``q``; with ``hold_gravity`` the armature currents start at the values that
        hold the pose against gravity (the drives have been holding it), else at zero."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: self.dof] = q
        self.data.act[:] = gravity_holding_current(self.model, self.data, self.robot) if hold_gravity else 0.0
        mujoco.mj_forward(self.model, self.data)
        self.mark_healthy()

    def step(self, voltage: np.ndarray) -> None:
        """Holds armature ``voltage`` [V] (clipped to the amplifier range by MuJoCo's ctrlrange) for one control
        step. :meth:`step_normalized` does the same for ``voltage_max``-normalised commands.

        Afterwards the state (``q``, ``motor_speed``, ``current``) is at the end of the step, while MuJoCo's
        derived quantities (TCP pose, contacts, sensors) describe the start of the last physics step, where
        ``mj_step`` computed them: :attr:`measurement_lag_s` = one physics step earlier. Recomputing them would
        cost as much as a sixth of the physics; the env compares them with the reference at that instant.
        """
        self.data.ctrl[:] = voltage
        self._advance()

    def step_normalized(self, command: np.ndarray, clipped: np.ndarray | None = None) -> None:
        """:meth:`step` with ``voltage = clip(command, −1, 1) · voltage_max``; the clipped command is written to
        ``clipped`` if given."""
        drive_command(command, self.voltage_max, self._clipped if clipped is None else clipped, self.data.ctrl)
        self._advance()

    def _advance(self) -> None:
        """One control period of physics (MuJoCo records the contact force of every physics step in its sensor
        history, :meth:`period_force`)."""
        self._t_expected += self._step_s
        if self.drive_friction != "smooth":
            mujoco.mj_step(self.model, self.data, self.substeps)
            return
        m, d, qfrc, qvel = self.model, self.data, self._qfrc, self._qvel
        scale, coulomb = self._omega_scale, self.coulomb_nm
        for _ in range(self.substeps):  # the friction of the motor speed at the start of each physics step
            np.multiply(np.tanh(qvel * scale), -coulomb, out=qfrc)
            mujoco.mj_step(m, d)

    @property
    def measurement_lag_s(self) -> float:
        """How long before the current time the derived quantities were computed after :meth:`step` [s]."""
        return float(self.model.opt.timestep)

    @property
    def motor_speed(self) -> np.ndarray:
        """Tachometer: motor speed ω = ri·α' [rad/s]."""
        return self.data.qvel * self.gear  # the arm's joints are the model's only dofs

    @property
    def current(self) -> np.ndarray:
        """Current sensor: armature current I [A] (the ``dcmotor`` activation; a view)."""
        return self.data.act[: self.dof]
