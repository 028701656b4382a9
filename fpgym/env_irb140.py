"""The Gymnasium environment of the IRB140 contact tasks (built from an ``envs/Irb140*.toml`` spec)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pinocchio as pin
from gymnasium import spaces

from fpgym.plant.irb140 import Irb140Plant
from fpgym.plant.overlay import draw_force, draw_path
from fpgym.plant.scene import ContactParams
from fpgym.plant.sensors import WrenchSensor, WrenchSensorParams
from fpgym.randomization import IRB140_RANGES, check_level, draw_all
from fpgym.rendering import RENDER_MODES, RenderMixin, check_action, check_arguments, constructor_kwargs
from fpgym.robots.irb140 import irb140
from fpgym.tasks.deburr import BurrParams, Burrs
from fpgym.robots.kinematics import solve_ik
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio

N_JOINTS = 6
IRB140_OBS_LAYOUT: dict[str, slice] = {
    "q_cmd": slice(0, 6),  # the last joint targets the controller accepted [rad]
    "force": slice(6, 9),  # wrist sensor: force exerted by the tool, sensor frame (z = tool axis) [N]
    "moment": slice(9, 12),  # wrist sensor: moment, sensor frame [N·m]
    "time": slice(12, 13),  # time since reset [s]
}
IRB140_OBS_SIZE = 13
TOOL_DOWN_IRB140 = np.diag([-1.0, 1.0, -1.0])
"""TCP orientation with the probe pointing down (x backwards, y along the base y)."""
PHASES_IRB140 = ("approach", "contact", "task")
"""Env-side phases from ground truth: before the first contact, in contact, and moving along the task path."""


class Irb140Env(RenderMixin, gym.Env):
    """ABB IRB140 behind a position-only industrial interface with a wrist force/torque sensor.

    ``task="polish"`` (``fpgym/Irb140Polish-v0``, the thesis' force experiment): press a probe on a compliant
    workpiece whose height is unknown, then move along y while holding the force. ``task="deburr"``
    (``fpgym/Irb140Deburr-v0``, the thesis' "pressure and speed change" experiment): the same over burrs that
    resist the feed (:mod:`fpgym.tasks.deburr`), so the expert's y integral slows it while the force is held;
    ``info`` adds ``process_force_n`` and ``burr_residual_max_m``. ``task="insert"``
    (``fpgym/Irb140Insert-v0``, the moment experiment turned into a task): insert a Ø 20 mm peg 30 mm deep into
    a square hole (0.25 mm clearance, 3 mm entry funnel) in a block on a compliant fixture (300 N/m along x, y,
    z, 100 N·m/rad about y) whose position (±1 mm) and tilt about y (±4°) are drawn on reset and unknown to the
    controller; ``info["insert_depth_m"]`` is the depth along the hole axis and ``info["task_success"]``
    whether it reached ``insert_depth_m``.

    ## Action Space
    ``Box(-1, 1, (6,), float32)``: joint position targets, normalised to the joint ranges
    (``q = mid + a·half_range``), accepted once per ``control_dt`` (0.03 s, the thesis' 33 Hz RS-232 link),
    interpolated and rate-limited by the controller, tracked by stiff servos (:class:`Irb140Plant`). The policy
    never commands torque. NaN/inf or a wrong shape raises ``ValueError``; values outside [-1, 1] are clipped.

    ## Observation Space
    ``Box(-inf, inf, (13,), float64)`` (:data:`IRB140_OBS_LAYOUT`): the last accepted joint targets [rad] (the
    IRC5 link is one-way: no measured pose comes back), the wrist sensor's force [N] and moment [N·m] in the
    sensor frame (z along the tool, into the surface; tared on the unloaded tool at reset, with noise, bias and
    a low-pass filter), and the time [s].

    ## Rewards
    ``reward = reward_force + reward_pos + reward_progress`` (terms in ``info``): ``−w_force·|F − F_d|/0.5 N`` in
    contact, ``−w_pos·lateral error/1 mm``, ``+w_progress·(advance along the path)/path length``.

    ## Episode End
    ``terminated`` once the probe has covered ``path_length_m`` along +y (within 3 mm: the force law slows the
    motion against friction) in contact — or the peg is ``insert_depth_m`` deep (within 1 mm) — and rested there
    for 0.3 s; ``truncated`` at
    ``max_time_s`` or on divergence (``info["diverged"]``).

    ## Info (every step)
    ``time_s``, ``phase`` (env-side, from ground truth: approach / contact / task), ``fsm_state`` (what the
    policy reported through :meth:`report`, e.g. the expert's state machine), ``force_n`` (true normal force),
    ``force_d_n``, ``force_err_n``, ``contact``, ``pos_err_m`` (lateral deviation from the task line),
    ``progress_m``, ``surface_offset_m`` (the drawn surface height, ground truth), ``joint_err_deg`` (servo
    tracking error against the targets), ``moment_err_nm``,
    ``wrist_wrench`` (the sensor reading), reward terms, ``diverged``.

    ## Arguments
    Args:
        task: ``"polish"``, ``"deburr"`` or ``"insert"``.
        force_n: desired force along the tool axis [N] (thesis: 1.5 N), also the contact threshold.
        stiffness_n_per_m, damping_n_s_per_m: the workpiece spring k_e, c_e.
        surface_z_m: nominal height of the workpiece top [m].
        surface_range_m: the top's height is drawn uniformly in ±this around nominal on reset [m].
        start_xy: (x, y) of the probe over the workpiece at the start [m].
        start_gap_m: start height of the probe tip above the nominal surface [m].
        path_length_m: task motion along +y [m].
        approach_speed_mps: average approach speed of the thesis' experiment (15 mm/s), for the expert.
        task_duration_s: planned duration of the task motion [s] (for the expert).
        timestep: physics step [s]; control_dt: link period [s].
        latency_steps: 0 or 1 link periods of delay.
        ft_noise_n, ft_noise_nm, ft_bias_n, ft_bias_nm, ft_cutoff_hz: the sensor model.
        max_time_s: episode time limit [s].
        w_force, w_pos, w_progress: reward weights.
        max_contact_force_n: divergence threshold [N].
        hole_half_width_m, hole_depth_m: the square hole (insert) [m].
        insert_depth_m: success depth (insert) [m].
        hole_offset_range_m, hole_tilt_range_deg: randomisation of the hole's pose (insert).
        burr_count, burr_height_m, burr_width_m, burr_resistance, burr_preston: the burrs and the process model
            (deburr; :mod:`fpgym.tasks.deburr`).
        randomize: ``"none"``, ``"train"`` or ``"test"``: per-episode workpiece/fixture stiffness, friction,
            sensor noise and bias from :data:`fpgym.randomization.IRB140_RANGES` (disjoint train and test ranges;
            the draws are in the reset ``info["randomization"]``). The surface height (polish) and the hole's
            pose (insert) are drawn at every level.
        render_mode, width, height, camera: as :class:`fpgym.env.PumaEnv`.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 33}

    def __init__(
        self,
        task: str = "polish",
        force_n: float = 1.5,
        stiffness_n_per_m: float = 300.0,
        damping_n_s_per_m: float = 2.0,
        surface_z_m: float = 0.25,
        surface_range_m: float = 0.01,
        start_xy: tuple[float, float] | list[float] = (0.5, -0.05),
        start_gap_m: float = 0.05,
        path_length_m: float = 0.1,
        approach_speed_mps: float = 0.015,
        task_duration_s: float = 8.0,
        timestep: float = 5e-4,
        control_dt: float = 0.03,
        latency_steps: int = 0,
        ft_noise_n: float = 0.05,
        ft_noise_nm: float = 0.002,
        ft_bias_n: float = 0.05,
        ft_bias_nm: float = 0.002,
        ft_cutoff_hz: float = 10.0,
        max_time_s: float = 30.0,
        w_force: float = 1.0,
        w_pos: float = 0.1,
        w_progress: float = 1.0,
        max_contact_force_n: float = 200.0,
        hole_half_width_m: float = 0.0105,
        hole_depth_m: float = 0.04,
        insert_depth_m: float = 0.03,
        hole_offset_range_m: float = 0.001,
        hole_tilt_range_deg: float = 2.0,
        randomize: str = "none",
        burr_count: tuple[int, int] | list[int] = (3, 5),
        burr_height_m: tuple[float, float] | list[float] = (2e-4, 8e-4),
        burr_width_m: tuple[float, float] | list[float] = (0.006, 0.012),
        burr_resistance: float = 2.0,
        burr_preston: float = 0.08,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
    ) -> None:
        self._kwargs = constructor_kwargs(locals())
        check_arguments(render_mode, timestep, control_dt)
        self._init_rendering(render_mode, width, height, camera, control_dt)
        if task not in ("polish", "deburr", "insert"):
            raise ValueError(f"unknown task {task!r}; choose 'polish', 'deburr' or 'insert'")
        self.burr_params = BurrParams.from_kwargs(burr_count, burr_height_m, burr_width_m, burr_resistance, burr_preston)
        self.burrs: Burrs | None = None
        self.task_name = task
        self.robot = irb140(peg=task == "insert")
        self.force_n = float(force_n)
        self.hole = (float(hole_half_width_m), float(hole_depth_m)) if task == "insert" else None
        self.insert_depth_m = float(insert_depth_m)
        self.hole_offset_range_m, self.hole_tilt_range_rad = float(hole_offset_range_m), np.radians(hole_tilt_range_deg)
        self.surface_z_m, self.surface_range_m = float(surface_z_m), float(surface_range_m)
        self.start_xy = (float(start_xy[0]), float(start_xy[1]))
        self.start_gap_m, self.path_length_m = float(start_gap_m), float(path_length_m)
        self.approach_speed_mps, self.task_duration_s = float(approach_speed_mps), float(task_duration_s)
        self.control_dt, self.max_time_s = float(control_dt), float(max_time_s)
        self.w_force, self.w_pos, self.w_progress = float(w_force), float(w_pos), float(w_progress)
        center = self.start_xy if self.hole else (self.start_xy[0], self.start_xy[1] + self.path_length_m / 2)
        self.plant = Irb140Plant(
            self.robot, scene="irb140_insert.xml" if task == "insert" else "irb140_polish.xml", timestep=float(timestep), control_dt=self.control_dt,
            surface_z_m=self.surface_z_m, workpiece_center_xy=center, hole=self.hole,
            stiffness_n_per_m=float(stiffness_n_per_m), damping_n_s_per_m=float(damping_n_s_per_m),
            contact=ContactParams(friction=0.1), latency_steps=int(latency_steps),
            max_contact_force_n=float(max_contact_force_n),
        )
        self.sensor = WrenchSensor(
            WrenchSensorParams(ft_noise_n, ft_noise_nm, ft_bias_n, ft_bias_nm, ft_cutoff_hz), self.control_dt
        )
        self.pin_model = build_pinocchio(self.robot)
        self._pin_data = self.pin_model.createData()
        self.tcp_frame = self.pin_model.getFrameId(TOOL_FRAME)
        x0, y0 = self.start_xy
        self.start_pose = pin.SE3(TOOL_DOWN_IRB140, np.array([x0, y0, self.surface_z_m + self.start_gap_m]))
        self.q_start = solve_ik(self.pin_model, self._pin_data, self.tcp_frame, self.start_pose,
                                np.array(self.robot.ik_seed), max_iters=200)
        self.randomize = check_level(randomize)
        self.randomization: dict[str, float] = {}
        m = self.plant.model
        self._nominal = {"jnt_stiffness": m.jnt_stiffness.copy(), "pair_friction": m.pair_friction.copy()}
        self._sensor_std = self.sensor.std.copy()
        self.q_mid = 0.5 * (self.plant.lower + self.plant.upper)
        self.q_half = 0.5 * (self.plant.upper - self.plant.lower)
        self.action_space = spaces.Box(-1.0, 1.0, (N_JOINTS,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (IRB140_OBS_SIZE,), np.float64)
        self.policy_info: dict[str, Any] = {}
        self._done = True
        self._k = 0
        self._obs = np.zeros(IRB140_OBS_SIZE)
        self._phase = "approach"
        self._at_end_steps = 0
        self._progress = 0.0
        self._wrench = np.zeros(6)
        self.surface_offset_m = 0.0
        self.hole_offset = np.zeros(3)
        self.hole_tilt_rad = 0.0

    # ------------------------------------------------------------------ helpers
    def normalize(self, q: np.ndarray) -> np.ndarray:
        """Joint angles [rad] → actions in [-1, 1]."""
        return ((np.asarray(q) - self.q_mid) / self.q_half).astype(np.float32)

    def report(self, **values: Any) -> None:
        """Lets a policy publish its internal state (e.g. ``fsm_state``); it appears in the next ``info``."""
        self.policy_info.update(values)

    def _observe(self) -> np.ndarray:
        self._obs = np.concatenate((self.plant.setpoint, self._wrench, [self.plant.time_s]))
        return self._obs.copy()

    def _progress_and_lateral(self, tcp: np.ndarray) -> tuple[float, float]:
        """Advance along the task (polish: along +y; insert: depth below the hole's top along its axis) and the
        lateral deviation from the task line or the hole axis [m] (ground truth)."""
        if self.hole is None:
            return float(tcp[1] - self.start_xy[1]), abs(float(tcp[0] - self.start_xy[0]))
        top = self.data.xpos[self.plant.workpiece_body]
        axis = self.data.xmat[self.plant.workpiece_body].reshape(3, 3)[:, 2]
        rel = np.asarray(tcp) - top
        depth = -float(rel @ axis)
        return depth, float(np.linalg.norm(rel + depth * axis))

    def _signals(self, progress_before: float) -> dict[str, Any]:
        p = self.plant
        _, normal, _ = p.contact_force()
        tcp = p.tcp_position()
        progress, lateral = self._progress_and_lateral(tcp)
        in_contact = normal > 0.0
        if self._phase == "approach" and in_contact:
            self._phase = "contact"
        if self._phase == "contact" and (in_contact or self.hole is not None) and progress > 0.002:
            self._phase = "task"
        force_d = self.force_n if self._phase != "approach" else 0.0
        force_err = normal - force_d
        r_force = -self.w_force * abs(force_err) / 0.5 if self._phase != "approach" else 0.0
        r_pos = -self.w_pos * lateral * 1e3
        r_progress = self.w_progress * (progress - progress_before) / self.path_length_m
        self._progress = progress
        return {
            "time_s": p.time_s,
            "phase": self._phase,
            "fsm_state": self.policy_info.get("fsm_state"),
            "force_n": normal,
            "force_d_n": force_d,
            "force_err_n": force_err,
            "contact": in_contact,
            "pos_err_m": lateral,
            "progress_m": progress,
            "surface_offset_m": self.surface_offset_m,
            "joint_err_deg": np.degrees(p.q - p.setpoint),
            "moment_err_nm": float(p.raw_wrench()[4] - self.sensor.tare[4]),  # true μ_y (μ_d = 0)
            "wrist_wrench": self._wrench.copy(),
            **({"insert_depth_m": progress, "task_success": progress >= self.insert_depth_m - 1e-3,
                "hole_offset_m": self.hole_offset.copy(), "hole_tilt_deg": float(np.degrees(self.hole_tilt_rad))}
               if self.hole is not None else {}),
            "reward_force": r_force,
            "reward_pos": r_pos,
            "reward_progress": r_progress,
            "diverged": False,
        }

    def _apply_randomization(self, values: dict[str, float] | None = None) -> None:
        """Draws (or takes) this episode's parameters (:data:`fpgym.randomization.IRB140_RANGES`): workpiece or
        fixture stiffness, friction, sensor noise and bias; applied to the plant and the sensor model."""
        m, nom = self.plant.model, self._nominal
        if values is None:
            values = draw_all(IRB140_RANGES, self.randomize, self.np_random)
        robot_joints = self.robot.dof
        m.jnt_stiffness[:] = nom["jnt_stiffness"]
        m.jnt_stiffness[robot_joints:] *= values["stiffness_scale"]  # the workpiece's springs
        m.pair_friction[:, :2] = values["friction"]
        self.sensor.std = self._sensor_std * values["sensor_noise_scale"]
        self.randomization = values

    # ---------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Probe above the workpiece, whose height is drawn within ±surface_range_m (seeded)."""
        super().reset(seed=seed)
        self._apply_randomization()
        if self.hole is None:
            self.surface_offset_m = float(self.np_random.uniform(-self.surface_range_m, self.surface_range_m))
        self.plant.reset(self.q_start, self.surface_offset_m)
        if self.hole is not None:  # the hole's position and tilt are unknown to the controller
            r = self.hole_offset_range_m
            self.hole_offset = np.array([*self.np_random.uniform(-r, r, 2), 0.0])
            self.hole_tilt_rad = float(self.np_random.uniform(-self.hole_tilt_range_rad, self.hole_tilt_range_rad))
            self.plant.place_workpiece(self.hole_offset, self.hole_tilt_rad)
        self.plant.command(self.q_start)  # settle the servos on the start pose
        self.sensor.reset(self.np_random, self.plant.raw_wrench())
        self.sensor.bias = self.sensor.bias * self.randomization["sensor_bias_scale"]
        self._wrench = self.sensor.sample(self.plant.raw_wrench(), self.np_random)
        self._k, self._done, self._phase, self._at_end_steps = 0, False, "approach", 0
        if self.task_name == "deburr":
            self.burrs = Burrs.draw(self.burr_params, self.path_length_m, self.np_random)
            self.plant.data.xfrc_applied[:] = 0.0
        self.policy_info = {}
        self.plant.mark_healthy()
        info = self._signals(0.0)
        info.update(reward_force=0.0, reward_pos=0.0, reward_progress=0.0, randomization=dict(self.randomization))
        if self.burrs is not None:
            info.update(process_force_n=0.0, burr_residual_max_m=self.burrs.residual_max_m)
        return self._observe(), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Sends one joint target (normalised) and runs one link period."""
        if self._done:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        a = check_action(action, N_JOINTS)
        before = self._progress
        self.plant.command(self.q_mid + np.clip(a, -1.0, 1.0) * self.q_half)
        self._k += 1
        self._wrench = self.sensor.sample(self.plant.raw_wrench(), self.np_random)
        info = self._signals(before)
        if self.burrs is not None:  # burr resistance (opposing the feed along +y) and removal, fpgym.tasks.deburr
            speed = (info["progress_m"] - before) / self.control_dt
            force = self.burrs.step(info["progress_m"], speed, info["force_n"], self.control_dt)
            direction = -np.sign(speed) if abs(speed) > 1e-4 else 0.0
            self.plant.data.xfrc_applied[self.plant.tool_body, :3] = [0.0, direction * force, 0.0]
            info.update(process_force_n=force, burr_residual_max_m=self.burrs.residual_max_m)
        reason = self.plant.divergence(info["force_n"])
        if reason is not None:
            self._done = True
            info.update(reward_force=0.0, reward_pos=0.0, reward_progress=0.0, diverged=True, diverged_reason=reason)
            return self._obs.copy(), 0.0, False, True, info
        reward = info["reward_force"] + info["reward_pos"] + info["reward_progress"]
        # covered the path (within 3 mm: the force law's speed adaptation may shorten it) / inserted to the target
        # depth (within 1 mm), and at rest, for 0.3 s
        moving = abs(info["progress_m"] - before) > 1e-3 * self.control_dt
        if self.hole is None:
            at_end = info["contact"] and info["progress_m"] >= self.path_length_m - 3e-3 and not moving
        else:
            at_end = info["progress_m"] >= self.insert_depth_m - 1e-3 and not moving
        self._at_end_steps = self._at_end_steps + 1 if at_end else 0
        terminated = self._at_end_steps * self.control_dt >= 0.3
        truncated = not terminated and self.plant.time_s >= self.max_time_s - 1e-9
        self._done = terminated or truncated
        if self.render_mode == "human":
            self.render()
        return self._observe(), reward, terminated, truncated, info

    def _decorate(self, scene: mujoco.MjvScene) -> None:
        x0, y0 = self.start_xy
        z = self.surface_z_m + self.plant.surface_height_m
        if self.hole is None:
            draw_path(scene, np.array([[x0, y0, z], [x0, y0 + self.path_length_m, z]]))
        force, normal, _ = self.plant.contact_force()
        if normal > 0:
            draw_force(scene, self.plant.contact_point(), force * 20.0)  # 1.5 N is small: drawn 20× longer

    # --------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, Any]:
        d = self.data
        return {
            "kwargs": self._kwargs,
            "physics": self._physics_state(),
            "plant": (self.plant.setpoint.copy(), self.plant.pending.copy(), self.model.qpos_spring.copy()),
            "sensor": (self.sensor.tare.copy(), self.sensor.bias.copy(), self.sensor.value.copy()),
            "env": (self._k, self._done, self._obs.copy(), self._phase, self.surface_offset_m,
                    dict(self.policy_info), self._wrench.copy() if hasattr(self, "_wrench") else np.zeros(6),
                    self._at_end_steps, self._progress, self.hole_offset.copy(), self.hole_tilt_rad),
            "rng": self._np_random,
            "randomization": dict(self.randomization),
            "burrs": self.burrs,
            "xfrc": d.xfrc_applied.copy(),
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])
        if state["randomization"]:
            self._apply_randomization(state["randomization"])
        self.burrs = state["burrs"]
        d = self.data
        d.xfrc_applied[:] = state["xfrc"]
        self._restore_physics(state["physics"])
        self.plant.setpoint, self.plant.pending, self.model.qpos_spring[:] = state["plant"]
        mujoco.mj_forward(self.model, d)
        self.sensor.tare, self.sensor.bias, self.sensor.value = state["sensor"]
        (self._k, self._done, self._obs, self._phase, self.surface_offset_m, self.policy_info,
         self._wrench, self._at_end_steps, self._progress, self.hole_offset, self.hole_tilt_rad) = state["env"]
        self._np_random = state["rng"]
        self.plant.mark_healthy()
