"""The IRB140's robot interface: an industrial position-only link (joint targets at 33 Hz, IRC5-like) and a
JR3-like wrist force/torque sensor. The policy never commands torque and sees no measured pose (the link is
one-way): it observes the targets it sent, the sensor and the time."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
from gymnasium import spaces

from fpgym.interfaces.base import ResidualFeatures, RobotInterface, RobotSpec, contact_params, wrench_sensor_params
from fpgym.plant.irb140 import Irb140Plant
from fpgym.plant.sensors import WrenchSensor, WrenchSensorParams
from fpgym.robots.irb140 import irb140
from fpgym.robots.kinematics import IKError, check_reach, solve_ik
from fpgym.robots.model import RobotParams
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio
from fpgym.tasks.base import Measurement, Rig, Task, take_kwargs
from fpgym.validation import integer, non_negative, positive, scene_name, substeps

IRB140_KWARGS = (
    "randomization",
    "timestep",
    "control_dt",
    "scene",
    "latency_steps",
    "stiffness_n_per_m",
    "damping_n_s_per_m",
    "solref",
    "solimp",
    "solreffriction",
    "impratio",
    "ft_noise_n",
    "ft_noise_nm",
    "ft_bias_n",
    "ft_bias_nm",
    "ft_cutoff_hz",
    "w_ctrl",
    "max_contact_force_n",
)
"""The IRB140's kwargs (:meth:`Irb140Link.from_kwargs`; their defaults live in ``envs/Irb140*.toml``)."""

N_JOINTS = 6
IRB140_OBS_LAYOUT: dict[str, slice] = {
    "q_cmd": slice(0, 6),  # the last joint targets the controller accepted [rad]
    "force": slice(6, 9),  # wrist sensor: force exerted by the tool, sensor frame (z = tool axis) [N]
    "moment": slice(9, 12),  # wrist sensor: moment, sensor frame [N·m]
    "time": slice(12, 13),  # time since reset [s]
}
"""IRB140 observation layout: name → slice."""
IRB140_OBS_SIZE = 13
TOOL_DOWN_IRB140 = np.diag([-1.0, 1.0, -1.0])
"""TCP orientation with the probe pointing down (x backwards, y along the base y)."""


class Irb140Link(RobotInterface):
    """Joint targets over the IRC5-like link on an :class:`~fpgym.plant.irb140.Irb140Plant`, with a wrist sensor.

    Action: 6 joint targets normalised to the joint ranges (``q = mid + a·half_range``), clipped, accepted once
    per ``control_dt`` and interpolated by the plant. Observation: :data:`IRB140_OBS_LAYOUT`. Signals:
    ``joint_err_deg`` (servo tracking error against the accepted targets), ``moment_err_nm`` (the true moment
    about y of the sensor frame; desired 0), ``wrist_wrench`` (the sensor reading),
    ``reward_ctrl = −w_ctrl·mean((a_k − a_{k−1})²)`` (target rate). Randomised:
    the ranges of the ``randomization`` kwarg's scheme (:attr:`ranges`; ``-v0``:
    :data:`fpgym.randomization.IRB140_RANGES`): the workpiece's / the hole fixture's linear springs, friction,
    sensor noise and bias, as factors of the kwargs.

    Args:
        robot: the robot parameters.
        plant: the plant (its scene built for the task).
        sensor: the wrist sensor's imperfections.
        w_ctrl: weight of the target-rate reward term.
    """

    kind = "link"
    spec_file = "irb140"
    schedule = "event"
    obs_layout = IRB140_OBS_LAYOUT

    @classmethod
    def kwarg_names(cls) -> tuple[str, ...]:
        return IRB140_KWARGS

    @classmethod
    def rig(cls, kwargs: dict[str, Any], tool: str) -> Rig:
        """Event tasks; the probe's or the peg's radius; the link period and the physics step."""
        steps = substeps(kwargs["timestep"], kwargs["control_dt"])  # the plant's period: a whole number of steps
        return Rig.of(
            "event", irb140(peg=tool == "peg").tool_radius_m, kwargs["timestep"], steps * float(kwargs["timestep"])
        )

    @classmethod
    def from_kwargs(cls, kwargs: dict[str, Any], task: Task) -> Irb140Link:
        """The link, its plant (the task's workpiece on springs) and the wrist sensor from exactly
        :data:`IRB140_KWARGS` (a bad value is a ``ValueError`` naming its kwarg; a task point out of reach names
        the task's kwargs that place it).

        Arguments (every one a ``gym.make`` kwarg; the defaults are in ``envs/robots/irb140.toml``):
            randomization: the level scheme, ``"v0"`` or ``"v1"`` (as the PUMA's:
                :meth:`PumaDrives.from_kwargs <fpgym.interfaces.puma.PumaDrives.from_kwargs>`).
            timestep: physics step [s]; control_dt: link period [s] (a multiple of it).
            scene: scene template: ``""`` for the task's (``envs/scenes/irb140_<task scene>.xml``), a name in
                ``envs/scenes`` (a string: never a path) or your own template file as a ``pathlib.Path``.
            latency_steps: 0 or 1 link periods of delay.
            stiffness_n_per_m, damping_n_s_per_m: the compliant workpiece's spring (a hole's fixture: along x, y,
                z) [N/m], [N·s/m].
            solref, solimp, solreffriction, impratio: the probe–workpiece contact pair (as the PUMA's;
                ``docs/plant.md``).
            ft_noise_n, ft_noise_nm, ft_bias_n, ft_bias_nm: the sensor's white-noise std and bias range (forces in
                [0, 1000] N, moments in [0, 100] N·m).
            ft_cutoff_hz: the sensor's first-order low-pass cut-off [Hz] (in (0, 1e6]; a large value is unfiltered).
            w_ctrl: reward weight on the joint-target rate.
            max_contact_force_n: divergence threshold [N], > 0.
        """
        kw = take_kwargs("robot 'irb140'", kwargs, IRB140_KWARGS)
        if task.timed:
            raise ValueError("the IRB140's link runs event tasks (the controller times the motion)")
        substeps(kw["timestep"], kw["control_dt"])  # a positive multiple
        robot = irb140(peg=task.tool == "peg")
        wp = task.workpiece()
        check_reach(robot, np.array(wp.reach_points), ", ".join(wp.reach_kwargs))
        contact = contact_params(kw, wp.friction)
        plant = Irb140Plant(
            robot,
            scene=scene_name(kw["scene"]) or f"irb140_{wp.scene}.xml",
            timestep=float(kw["timestep"]),
            control_dt=float(kw["control_dt"]),
            surface_z_m=wp.surface_z_m,
            workpiece_center_xy=wp.center_xy,
            hole=wp.hole,
            stiffness_n_per_m=positive("stiffness_n_per_m", kw["stiffness_n_per_m"]),
            damping_n_s_per_m=positive("damping_n_s_per_m", kw["damping_n_s_per_m"]),
            contact=contact,
            latency_steps=integer("latency_steps", kw["latency_steps"], 0, 1),
            max_contact_force_n=positive("max_contact_force_n", kw["max_contact_force_n"]),
            placeholders=dict(wp.placeholders),
            task=f"the task {task.name!r}",
        )
        sensor = wrench_sensor_params(kw)
        link = cls(robot, plant, sensor, task, w_ctrl=non_negative("w_ctrl", kw["w_ctrl"]))
        link.use_scheme(kw["randomization"])
        return link

    def __init__(
        self, robot: RobotParams, plant: Irb140Plant, sensor: WrenchSensorParams, task: Task, w_ctrl: float
    ) -> None:
        self.robot, self.plant = robot, plant
        self.control_dt = plant.substeps * float(plant.model.opt.timestep)
        self.sensor = WrenchSensor(sensor, self.control_dt)
        self.w_ctrl = float(w_ctrl)
        self.action_space = spaces.Box(-1.0, 1.0, (N_JOINTS,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (IRB140_OBS_SIZE,), np.float64)
        self.q_mid = 0.5 * (plant.lower + plant.upper)
        self.q_half = 0.5 * (plant.upper - plant.lower)
        m = plant.model
        self._nominal = {"jnt_stiffness": m.jnt_stiffness.copy(), "pair_friction": m.pair_friction.copy()}
        # the slide joints after the arm's: the plate's spring, the hole block's x, y, z springs (not its hinge, a
        # 100 N·m/rad spring on a light block: scaled 12× it would oscillate at ≈ 390 Hz, beyond a 0.5 ms step)
        slide = int(mujoco.mjtJoint.mjJNT_SLIDE)
        self._springs = [j for j in range(robot.dof, m.njnt) if int(m.jnt_type[j]) == slide]
        self._sensor_std = self.sensor.std.copy()
        self._bias_scale = 1.0
        self._wrench = np.zeros(6)
        self._a_prev = np.zeros(N_JOINTS)
        self._a = np.zeros(N_JOINTS)
        self._start_at(task)

    def residual_features(self) -> LinkFeatures:
        """The wrist reading minus the set point (:class:`LinkFeatures`)."""
        return LinkFeatures(self.obs_layout, float(self.task.force_n))

    def _start_at(self, task: Task) -> None:
        """The start pose: the tool pointing down ``start_gap_m`` above the task's start point (IK)."""
        self.task = task
        model = build_pinocchio(self.robot)
        data = model.createData()
        self.start_pose = pin.SE3(TOOL_DOWN_IRB140, np.asarray(task.spec.tool_start, dtype=float))
        try:
            self.q_start = solve_ik(
                model, data, model.getFrameId(TOOL_FRAME), self.start_pose, np.array(self.robot.ik_seed), max_iters=200
            )
        except IKError as exc:  # inside the reach envelope, but not with the tool pointing down
            raise ValueError(
                f"the arm cannot reach the start with its tool down ({exc}); it is placed by "
                f"{', '.join(task.workpiece().reach_kwargs)}"
            ) from None

    @property
    def spec(self) -> RobotSpec:
        return RobotSpec(
            "link",
            self.robot,
            self.control_dt,
            IRB140_OBS_LAYOUT,
            {
                "start_pose": self.start_pose,
                "q_start": self.q_start,
                "q_mid": self.q_mid,
                "q_half": self.q_half,
                "tool_rotation": TOOL_DOWN_IRB140,
                "stiffness_n_per_m": self.plant.stiffness_n_per_m,
            },
        )

    def command_in_observation(self) -> tuple[slice, np.ndarray, np.ndarray]:
        """The last accepted joint targets ``q_cmd`` [rad], as the action that commands them."""
        return IRB140_OBS_LAYOUT["q_cmd"], 1.0 / self.q_half, -self.q_mid / self.q_half

    def normalize(self, q: np.ndarray) -> np.ndarray:
        """Joint angles [rad] → actions in [-1, 1]."""
        return ((np.asarray(q) - self.q_mid) / self.q_half).astype(np.float32)

    # --------------------------------------------------------------- episodes
    def apply_randomization(self, values: dict[str, float]) -> None:
        m, nom = self.plant.model, self._nominal
        m.jnt_stiffness[:] = nom["jnt_stiffness"]
        m.jnt_stiffness[self._springs] *= values["stiffness_scale"]  # the workpiece's (fixture's) linear springs
        m.pair_friction[:, :2] = nom["pair_friction"][:, :2] * values["friction_scale"]
        self.sensor.std = self._sensor_std * values["sensor_noise_scale"]
        self._bias_scale = values["sensor_bias_scale"]

    def reset(self, rng: np.random.Generator, placement: dict[str, Any]) -> None:
        """The probe at rest at the start pose (the servos settled there for one period), the workpiece at its
        drawn height or the hole block at its drawn pose; the sensor tared on the unloaded tool."""
        plant = self.plant
        if plant.has_spring:  # the sprung plate turned about x through the path's start (its spring turns with it)
            plant.place_workpiece_top(0.0, placement.get("surface_tilt_rad", 0.0), placement.get("tilt_pivot_m"))
        plant.reset(self.q_start, placement.get("surface_offset_m", 0.0) if plant.has_spring else 0.0)
        if "tilt_y_rad" in placement and plant.has_fixture:
            plant.place_workpiece(np.asarray(placement["offset_m"]), placement["tilt_y_rad"])
        plant.data.xfrc_applied[:] = 0.0
        plant.command(self.q_start)  # settle the servos on the start pose
        self.sensor.reset(rng, plant.raw_wrench())
        self.sensor.bias = self.sensor.bias * self._bias_scale
        self._wrench = self.sensor.sample(plant.raw_wrench(), rng)
        self._rng = rng
        self._a_prev = self.normalize(self.q_start).astype(np.float64)
        self._a = self._a_prev.copy()
        plant.mark_healthy()

    def apply(self, action: np.ndarray) -> None:
        self._a_prev = self._a
        self._a = np.clip(action, -1.0, 1.0)
        self.plant.command(self.q_mid + self._a * self.q_half)
        self._wrench = self.sensor.sample(self.plant.raw_wrench(), self._rng)

    def observe(self, k: int) -> np.ndarray:
        return np.concatenate((self.plant.setpoint, self._wrench, [self.plant.time_s]))

    def signals(self, k: int, meas: Measurement) -> dict[str, Any]:
        p = self.plant
        da = self._a - self._a_prev
        return {
            "joint_err_deg": np.degrees(p.q - p.setpoint),
            "moment_err_nm": float(p.raw_wrench()[4] - self.sensor.tare[4]),  # true μ_y (μ_d = 0)
            "wrist_wrench": self._wrench.copy(),
            "reward_ctrl": -self.w_ctrl * float(da @ da) / N_JOINTS if k > 0 else 0.0,
        }

    # ---------------------------------------------------------------- pickling
    def state(self) -> dict[str, Any]:
        p, s = self.plant, self.sensor
        return {
            **super().state(),
            "setpoint": p.setpoint.copy(),
            "pending": p.pending.copy(),
            "qpos_spring": p.model.qpos_spring.copy(),
            "tare": s.tare.copy(),
            "bias": s.bias.copy(),
            "value": s.value.copy(),
            "wrench": self._wrench.copy(),
            "a": self._a.copy(),
            "a_prev": self._a_prev.copy(),
        }

    def load_state(self, state: dict[str, Any]) -> None:
        super().load_state(state)
        p, s = self.plant, self.sensor
        p.setpoint, p.pending = state["setpoint"].copy(), state["pending"].copy()
        p.model.qpos_spring[:] = state["qpos_spring"]
        s.tare, s.bias, s.value = state["tare"].copy(), state["bias"].copy(), state["value"].copy()
        self._wrench, self._a, self._a_prev = state["wrench"].copy(), state["a"].copy(), state["a_prev"].copy()

    def set_rng(self, rng: np.random.Generator) -> None:
        """The generator the sensor noise is drawn from (the env's ``np_random``, after unpickling)."""
        self._rng = rng


class LinkFeatures(ResidualFeatures):
    """The IRB140 link's residual features (:mod:`fpgym.residual.wrapper`): the wrist reading minus the set point
    in the sensor frame, f − (0, 0, F_d) [N] and μ − 0 [N·m]; history keys: the same six.

    Args:
        layout: the observation layout.
        force_n: the task's target force along the tool axis [N].
    """

    n_error = n_keys = 6

    def __init__(self, layout: dict[str, slice], force_n: float) -> None:
        self._force, self._moment = layout["force"], layout["moment"]
        self._force_d = np.array([0.0, 0.0, force_n])

    def __call__(self, obs: np.ndarray, signals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        error = np.concatenate((obs[self._force] - self._force_d, obs[self._moment]))
        return error, error
