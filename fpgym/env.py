"""The Gymnasium environment of the PUMA contact tasks (built from an ``envs/*.toml`` spec)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from fpgym.plant.overlay import draw_force, draw_path
from fpgym.plant.puma import PumaPlant
from fpgym.plant.scene import ContactParams
from fpgym.randomization import PUMA_RANGES, check_level, draw_all
from fpgym.rendering import RENDER_MODES, RenderMixin, check_action, check_arguments, constructor_kwargs
from fpgym.robots.puma import make_robot
from fpgym.tasks.deburr import BurrParams, Burrs
from fpgym.tasks.insert import InsertTask
from fpgym.tasks.polish import PolishTask, build_reference

N_JOINTS = 6
OBS_LAYOUT: dict[str, slice] = {
    "q": slice(0, 6),  # joint angles α [rad] (encoders)
    "motor_speed": slice(6, 12),  # motor speeds ω = ri·α' [rad/s] (tachometers)
    "current": slice(12, 18),  # armature currents I [A] (current sensors)
    "q_d": slice(18, 24),  # desired joint angles α_d [rad]
    "motor_speed_d": slice(24, 30),  # desired motor speeds ω_d = ri·α_d' [rad/s]
    "motor_accel_d": slice(30, 36),  # desired motor accelerations ω_d' = ri·α_d'' [rad/s²]
    "tau_ext_d": slice(36, 42),  # desired joint external torques n_d, joint side [N·m]
    "phase": slice(42, 45),  # task phase one-hot: ramp, out, back
}
"""Observation layout: name → slice. Everything is what the torque-split controller of [FZ] consumes."""
OBS_SIZE = 45
_DEG = 180.0 / np.pi


class PumaEnv(RenderMixin, gym.Env):
    """PUMA 560 on DC-motor drives pressing a tool on a rigid workpiece while following a path
    (``fpgym/PumaPolish-v0``).

    The arm of Filaretov & Zuev (2013) (or the standard PUMA 560, ``robot="puma560"``) has one MuJoCo
    ``<dcmotor>`` per joint with the paper's motor values (armature inductance, back-EMF, gear 100, rotor
    inertia, viscous and Coulomb friction). A rounded tool tip slides on the workpiece's flat top (friction
    ζ = 0.12, elliptic cone); the task runs a path on that surface forward in 3 s and back in 3 s while the
    desired normal force (100 N) is held, after a ramp-in from zero with the tool already touching.

    ## Action Space
    ``Box(-1, 1, (6,), float32)``: amplifier-input voltages Ũ per joint, normalised: ``Ũ = u_max·a`` with
    u_max = 1 V, so the armature voltage is ``ku·Ũ = 100·a`` V (``ku = 100``). Actions outside [-1, 1] are
    clipped; NaN/inf or a wrong shape raises ``ValueError``. The voltage is held for ``control_dt`` (zero-order
    hold over ``control_dt / timestep`` physics steps).

    ## Observation Space
    ``Box(-inf, inf, (45,), float64)``, SI units (:data:`OBS_LAYOUT`):

    | index | signal | unit |
    |---|---|---|
    | 0–5 | joint angles α (encoders) | rad |
    | 6–11 | motor speeds ω = ri·α' (tachometers) | rad/s |
    | 12–17 | armature currents I (current sensors) | A |
    | 18–23 | desired joint angles α_d | rad |
    | 24–29 | desired motor speeds ω_d = ri·α_d' | rad/s |
    | 30–35 | desired motor accelerations ω_d' | rad/s² |
    | 36–41 | desired joint external torques n_d = Jᵀ(α_d)·f_d, joint side | N·m |
    | 42–44 | task phase one-hot (ramp, out, back) | – |

    No force sensor reading is observed: the paper's controller estimates the external torque from current,
    speed and acceleration. The ground-truth contact force is in ``info`` (for scoring only).

    ## Rewards
    ``reward = reward_pos + reward_force + reward_ctrl + reward_task`` (each term is in ``info``, and they add
    up exactly): ``reward_pos = −w_pos·|p − p_d|/1 mm``, ``reward_force = −w_force·|F − F_d|/10 N``,
    ``reward_ctrl = −w_ctrl·mean(a²)``, and the task progress ``reward_task = w_task·Δ`` with Δ the burr height
    removed this step / 1 mm (deburr), the depth gained / ``insert_depth_m`` (insert), 0 (polish: the path is
    timed, the tracking error is its progress measure); weights are the kwargs ``w_pos``, ``w_force``, ``w_ctrl``,
    ``w_task``.

    ## Episode End
    ``terminated`` when the trajectory is complete (``ramp_s + duration_s`` of simulated time). ``truncated``
    when the simulation diverges (non-finite state, a MuJoCo warning, or a normal force above
    ``max_contact_force_n``): then ``info["diverged"]`` is ``True``, ``info["diverged_reason"]`` says why, and
    the observation returned is the last finite one.

    ## Info (every step)
    Ground-truth signals are taken where MuJoCo computed them, at the start of the step's last physics step
    (``timestep`` before ``time_s``), and compared with the reference interpolated to that instant; joint
    errors use the joint angles at ``time_s``. ``time_s``, ``phase``; ``pos_err_m`` (|TCP − p_d|);
    ``force_n`` (ground-truth normal force on the workpiece), ``force_d_n``, ``force_err_n``
    (= force_n − force_d_n), ``contact`` (bool); ``joint_err_deg`` (α − α_d, 6); ``tau_ext_nm`` (ground-truth
    joint torques of the contact force) and ``torque_err_nm`` (= tau_ext_nm − n_d, 6); the reward terms;
    ``diverged``. The TCP position and the wrist F/T sensor are ``env.unwrapped.plant.tcp_position()`` and
    ``.wrist_wrench()``.

    ## Arguments
    Every argument is a ``gym.make`` kwarg; the spec ``envs/PumaPolish-v0.toml`` holds the defaults.

    Args:
        robot: ``"paper"`` (the arm of [FZ]'s simulation) or ``"puma560"`` (Corke/AKB PUMA 560).
        task: ``"polish"``, ``"deburr"`` (``fpgym/PumaDeburr-v0``: burrs across the line resist the tool with
            a process force opposing its motion and wear away by Preston's law, :mod:`fpgym.tasks.deburr`;
            ``info`` adds ``process_force_n`` and ``burr_residual_max_m``) or ``"insert"``
            (``fpgym/PumaInsert-v0``: a Ø 20 mm peg plunged into a rigid square hole at ``path_center`` and
            pressed home with ``force_n``, :mod:`fpgym.tasks.insert`; ``info`` adds ``insert_depth_m`` and
            ``task_success``).
        path: ``"line"`` or ``"circle"``.
        force_n: desired normal force [N].
        friction: tool–workpiece dry friction ζ.
        duration_s: out + back time [s] (insert: the descent takes half of it, the press a quarter).
        ramp_s: force ramp-in time at the start point [s] (insert: at the bottom).
        contact: ``False`` for position tracking only (no workpiece collision, zero desired force).
        surface_z_m: workpiece top height [m].
        path_center: (x, y) of the path centre [m].
        timestep: physics step [s].
        control_dt: control period [s] (a multiple of ``timestep``).
        scene: scene template in ``envs/scenes``.
        solref, solimp, solreffriction: MuJoCo parameters of the tool–workpiece contact pair (normal time
            constant/damping ratio, impedance, tangential time constant/damping ratio); the defaults keep a
            100 N sliding contact steady (MuJoCo's defaults make it hop, ``tests/test_plant.py``).
        w_pos, w_force, w_ctrl, w_task: reward weights.
        max_contact_force_n: divergence threshold on the normal force [N].
        init_qpos_noise_rad: std of Gaussian noise on the initial joint angles [rad] (seeded).
        burr_count, burr_height_m, burr_width_m: (min, max) of the burrs drawn per episode (deburr).
        burr_resistance, burr_preston: μ_b and k_p of the process model (deburr).
        insert_depth_m, hole_clearance_m: depth of the hole and radial clearance of the peg (insert) [m].
        randomize: ``"none"``, ``"train"`` or ``"test"``: per-episode plant parameters drawn from
            :data:`fpgym.randomization.PUMA_RANGES` (surface height, friction, contact stiffness, link masses and
            joint friction against the controller's nominal model; train and test ranges are disjoint). The
            draws are in the reset ``info["randomization"]``.
        render_mode: ``None``, ``"rgb_array"`` (offscreen; headless with ``MUJOCO_GL=egl``) or ``"human"``
            (MuJoCo's passive viewer). Frames show the reference path (green) and the contact force (red arrow,
            1.5 mm per N); ``metadata["render_fps"]`` is the control rate (one frame per step).
        width, height: ``rgb_array`` image size [px].
        camera: camera name: ``"overview"`` or ``"closeup"`` (tracks the tool), or any camera of the scene.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 1000}

    def __init__(
        self,
        robot: str = "paper",
        task: str = "polish",
        path: str = "line",
        force_n: float = 100.0,
        friction: float = 0.12,
        duration_s: float = 6.0,
        ramp_s: float = 0.5,
        contact: bool = True,
        surface_z_m: float = 0.3,
        path_center: tuple[float, float] | list[float] = (0.65, 0.0),
        timestep: float = 1e-4,
        control_dt: float = 1e-3,
        scene: str = "puma_polish.xml",
        solref: tuple[float, float] | list[float] = (0.002, 1.0),
        solimp: tuple[float, float, float] | list[float] = (0.7, 0.95, 0.001),
        solreffriction: tuple[float, float] | list[float] = (0.05, 1.0),
        w_pos: float = 1.0,
        w_force: float = 1.0,
        w_ctrl: float = 0.01,
        w_task: float = 1.0,
        max_contact_force_n: float = 5000.0,
        init_qpos_noise_rad: float = 0.0,
        randomize: str = "none",
        burr_count: tuple[int, int] | list[int] = (3, 5),
        burr_height_m: tuple[float, float] | list[float] = (2e-4, 8e-4),
        burr_width_m: tuple[float, float] | list[float] = (0.006, 0.012),
        burr_resistance: float = 0.3,
        burr_preston: float = 5e-4,
        insert_depth_m: float = 0.03,
        hole_clearance_m: float = 5e-4,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
    ) -> None:
        self._kwargs = constructor_kwargs(locals())
        substeps = check_arguments(render_mode, timestep, control_dt)
        self._init_rendering(render_mode, width, height, camera, control_dt)
        if task not in ("polish", "deburr", "insert"):
            raise ValueError(f"unknown task {task!r}; choose 'polish', 'deburr' or 'insert'")
        if task == "deburr" and path != "line":
            raise ValueError("deburring runs along an edge: path must be 'line'")
        self.task_name = task
        self.burr_params = BurrParams.from_kwargs(burr_count, burr_height_m, burr_width_m, burr_resistance, burr_preston)
        self.burrs: Burrs | None = None
        self._depth_prev = 0.0
        self.robot = make_robot(robot, peg=task == "insert")
        center = (float(path_center[0]), float(path_center[1]))
        if task == "insert":
            self.task: PolishTask | InsertTask = InsertTask(  # timing: descend in duration_s/2, press ramp ramp_s
                force_n=float(force_n), friction=float(friction), surface_z_m=float(surface_z_m), path_center=center,
                depth_m=float(insert_depth_m), descend_s=float(duration_s) / 2, press_ramp_s=float(ramp_s),
                press_s=max(3 * float(ramp_s), float(duration_s) / 4),
            )
            hole = (self.robot.tool_radius_m + float(hole_clearance_m), float(insert_depth_m))
        else:
            self.task = PolishTask(
                path=path, force_n=float(force_n), friction=float(friction), duration_s=float(duration_s),
                ramp_s=float(ramp_s), contact=bool(contact), surface_z_m=float(surface_z_m), path_center=center,
            )
            hole = None
        self.control_dt = float(control_dt)
        self.plant = PumaPlant(
            self.robot,
            scene=scene,
            timestep=float(timestep),
            substeps=substeps,
            surface_z_m=self.task.surface_z_m,
            workpiece_center_xy=self.task.path_center,
            contact=ContactParams(
                friction=self.task.friction, solref=tuple(solref), solimp=tuple(solimp),
                solreffriction=tuple(solreffriction),
            ) if self.task.contact else None,
            max_contact_force_n=max_contact_force_n,
            hole=hole,
        )
        self.reference = build_reference(self.task, self.robot, self.control_dt)
        self._ref_obs = self._reference_observations()
        self._ref_meas = self._reference_at_measurement()
        self._path_points = self.reference.p[:: max(1, len(self.reference.p) // 200)]
        self._times = self.reference.t.tolist()  # Python floats for info (cheaper than numpy scalars per step)
        self._phases = [self.task.phases[i] for i in self.reference.phase]
        self._force_meas = self._ref_meas[1].tolist()
        self.w_pos, self.w_force, self.w_ctrl, self.w_task = float(w_pos), float(w_force), float(w_ctrl), float(w_task)
        self.randomize = check_level(randomize)
        self.randomization: dict[str, float] = {}
        m = self.plant.model
        self._nominal = {
            "workpiece_pos": m.body_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "workpiece")].copy(),
            "pair_friction": m.pair_friction.copy(), "pair_solref": m.pair_solref.copy(),
            "body_mass": m.body_mass.copy(), "body_inertia": m.body_inertia.copy(),
            "dof_frictionloss": m.dof_frictionloss.copy(),
        }
        self.init_qpos_noise_rad = float(init_qpos_noise_rad)
        self.action_space = spaces.Box(-1.0, 1.0, (N_JOINTS,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float64)
        self._k = 0
        self._obs = np.zeros(OBS_SIZE)
        self._action = np.zeros(N_JOINTS)
        self._done = True

    # ------------------------------------------------------------------ helpers
    @property
    def step_index(self) -> int:
        """Control steps taken in this episode (index into :attr:`reference`)."""
        return self._k

    def _reference_observations(self) -> np.ndarray:
        ref, gear = self.reference, self.plant.gear
        onehot = np.eye(len(self.task.phases))[ref.phase]
        table = np.hstack([ref.q, ref.qd * gear, ref.qdd * gear, ref.tau_ext, onehot])
        table.setflags(write=False)
        return table

    def _reference_at_measurement(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """TCP position, normal force and external torques of the reference at the instant the ground-truth
        signals describe after a step (one physics step before the control instant, :meth:`PumaPlant.step`),
        linearly interpolated between control samples; exact at k = 0 (after reset)."""
        ref = self.reference
        w = self.plant.measurement_lag_s / self.control_dt
        out = []
        for x in (ref.p, ref.force_n, ref.tau_ext):
            y = np.array(x, dtype=float)
            y[1:] = x[1:] - w * (x[1:] - x[:-1])
            y.setflags(write=False)
            out.append(y)
        return out[0], out[1], out[2]

    def _observe(self) -> np.ndarray:
        d = self.plant.data  # the arm's joints are the model's only dofs and the drives its only activations
        self._obs = np.concatenate((d.qpos, d.qvel * self.plant.gear, d.act, self._ref_obs[self._k]))
        return self._obs  # a fresh array every step

    def _signals(self, reward: tuple[float, float, float] | None) -> dict[str, Any]:
        """The per-step info (see the class docstring); ``reward`` = (w_pos, w_force, w_ctrl·mean(a²)) weights
        with the control term, or ``None`` for zero reward terms."""
        k, p = self._k, self.plant
        e = p.tcp_position() - self._ref_meas[0][k]
        pos_err = math.sqrt(e @ e)
        if self.task.contact:
            _, normal, tau_ext = p.contact_force()
        else:
            normal, tau_ext = 0.0, np.zeros(N_JOINTS)
        force_err = normal - self._force_meas[k]
        if reward is None:
            r_pos = r_force = r_ctrl = 0.0
        else:
            r_pos = -reward[0] * pos_err * 1e3  # per mm
            r_force = -reward[1] * abs(force_err) * 0.1  # per 10 N
            r_ctrl = -reward[2]
        return {
            "time_s": self._times[k],
            "phase": self._phases[k],
            "pos_err_m": pos_err,
            "force_n": normal,
            "force_d_n": self._force_meas[k],
            "force_err_n": force_err,
            "contact": normal > 0.0,
            "joint_err_deg": (p.q - self.reference.q[k]) * _DEG,
            "tau_ext_nm": tau_ext,
            "torque_err_nm": tau_ext - self._ref_meas[2][k],
            "reward_pos": r_pos,
            "reward_force": r_force,
            "reward_ctrl": r_ctrl,
            "reward_task": 0.0,
            "diverged": False,
        }

    def _insertion(self, info: dict[str, Any]) -> None:
        """Depth of the peg's end below the hole's (actual) top, and the goal: ``insert_depth_m`` within 1 mm."""
        top = self.plant.data.xpos[self.plant.model.body("workpiece").id][2]
        depth = float(top - self.plant.tcp_position()[2])
        if "reward_task" in info and self._k > 0:
            info["reward_task"] = self.w_task * (depth - self._depth_prev) / self.task.depth_m
        self._depth_prev = depth
        info["insert_depth_m"] = depth
        info["task_success"] = depth >= self.task.depth_m - 1e-3

    def _edge_coordinate(self) -> float:
        return float(self.plant.tcp_position() @ self._edge_dir) - self._edge_offset

    def _deburr(self, info: dict[str, Any]) -> None:
        """Burr resistance and removal (:mod:`fpgym.tasks.deburr`) for the last step; the process force acts on
        the tool, opposing its motion along the edge, over the next step."""
        s = self._edge_coordinate()
        speed = (s - self._s_prev) / self.control_dt
        self._s_prev = s
        force = self.burrs.step(s, speed, info["force_n"], self.control_dt)
        info["reward_task"] = self.w_task * self.burrs.removed_m / 1e-3
        along = math.copysign(force, -speed) if abs(speed) > 1e-4 else 0.0  # force ≥ 0, against the motion
        np.multiply(self._edge_dir, along, out=self.plant.tool_force)
        info["process_force_n"] = force
        info["burr_residual_max_m"] = self.burrs.residual_max_m

    def _apply_randomization(self, values: dict[str, float] | None = None) -> None:
        """Draws this episode's plant parameters (:data:`fpgym.randomization.PUMA_RANGES`), or takes ``values``,
        and applies them to the MuJoCo model; the controller's model and the reference stay nominal."""
        m, nom = self.plant.model, self._nominal
        if values is None:
            values = draw_all(PUMA_RANGES, self.randomize, self.np_random)
        wp = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "workpiece")
        m.body_pos[wp] = nom["workpiece_pos"] + np.array([0.0, 0.0, values["surface_offset_m"]])
        if m.npair:
            m.pair_friction[:, :2] = values["friction"]
            m.pair_solref[:, 0] = values["contact_timeconst_s"]
        names = [f"link{i}" for i in range(1, N_JOINTS + 1)] + ["tool"]
        robot_bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
        m.body_mass[:] = nom["body_mass"]
        m.body_inertia[:] = nom["body_inertia"]
        m.body_mass[robot_bodies] *= values["mass_scale"]
        m.body_inertia[robot_bodies] *= values["mass_scale"]
        m.dof_frictionloss[:] = nom["dof_frictionloss"] * values["coulomb_scale"]
        mujoco.mj_setConst(m, self.plant.data)
        self.randomization = values

    # ---------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Starts an episode at rest on the path's start point, tool touching the surface with zero force."""
        super().reset(seed=seed)
        self._apply_randomization()
        q0 = np.array(self.reference.q[0])
        if self.init_qpos_noise_rad > 0:
            q0 = q0 + self.np_random.normal(0.0, self.init_qpos_noise_rad, N_JOINTS)
        self.plant.reset(q0)
        self._k = 0
        self._done = False
        if self.task_name == "deburr":
            line = self.task.make_path()
            self._edge_start = np.asarray(line.start, dtype=float)
            self._edge_dir = np.subtract(line.end, line.start) / line.length_m
            self._edge_offset = float(self._edge_start @ self._edge_dir)
            self.burrs = Burrs.draw(self.burr_params, line.length_m, self.np_random)
            self._s_prev = self._edge_coordinate()
        info = self._signals(None)
        info["randomization"] = dict(self.randomization)
        if self.burrs is not None:
            info.update(process_force_n=0.0, burr_residual_max_m=self.burrs.residual_max_m)
        if self.task_name == "insert":
            self._insertion(info)
        return self._observe(), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Applies normalised voltages for one control period (see the class docstring)."""
        if self._done:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        a = check_action(action, N_JOINTS)
        act = np.minimum(np.maximum(a, -1.0, out=self._action), 1.0, out=self._action)  # clip (np.clip is slower)
        plant = self.plant
        plant.step_normalized(act)
        self._k += 1
        info = self._signals((self.w_pos, self.w_force, self.w_ctrl * float(act @ act) / N_JOINTS))
        if self.burrs is not None:
            self._deburr(info)
        if self.task_name == "insert":
            self._insertion(info)
        reason = plant.divergence(info["force_n"])
        if reason is not None:
            self._done = True
            info.update(reward_pos=0.0, reward_force=0.0, reward_ctrl=0.0, reward_task=0.0, diverged=True,
                        diverged_reason=reason)
            return self._obs.copy(), 0.0, False, True, info  # the last finite observation
        reward = info["reward_pos"] + info["reward_force"] + info["reward_ctrl"] + info["reward_task"]
        terminated = self._k >= self.reference.steps
        self._done = terminated
        if self.render_mode == "human":
            self.render()
        return self._observe(), reward, terminated, False, info

    def _decorate(self, scene: mujoco.MjvScene) -> None:
        """Reference path and contact-force arrow (``fpgym.plant.overlay``)."""
        draw_path(scene, self._path_points)
        if self.task.contact:
            force, _, _ = self.plant.contact_force()
            draw_force(scene, self.plant.contact_point(), force)

    # --------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, Any]:
        d = self.data
        return {
            "kwargs": self._kwargs,
            "physics": self._physics_state(),
            "xfrc": d.xfrc_applied.copy(),
            "depth_prev": self._depth_prev,
            "k": self._k,
            "done": self._done,
            "obs": self._obs.copy(),
            "rng": self._np_random,
            "randomization": dict(self.randomization),
            "burrs": None if self.burrs is None else (self.burrs, self._s_prev, self._edge_start, self._edge_dir),
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])
        if state["randomization"]:
            self._apply_randomization(state["randomization"])
        if state["burrs"] is not None:
            self.burrs, self._s_prev, self._edge_start, self._edge_dir = state["burrs"]
            self._edge_offset = float(self._edge_start @ self._edge_dir)
        d = self.data
        self._restore_physics(state["physics"])
        d.xfrc_applied[:] = state["xfrc"]
        self._depth_prev = state["depth_prev"]
        mujoco.mj_forward(self.model, d)
        self._k, self._done, self._obs = state["k"], state["done"], state["obs"]
        self._np_random = state["rng"]
        self.plant.mark_healthy()
