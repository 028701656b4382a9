"""The PUMA's robot interface: motor voltages in, encoders, tachometers and armature currents out, plus the
task's plan as a joint reference (what the torque-split controller of [FZ] consumes)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from fpgym.interfaces.base import ResidualFeatures, RobotInterface, RobotSpec, contact_params, wrench_sensor_params
from fpgym.interfaces.puma_kernels import drive_observation, drive_period, drive_signals
from fpgym.interfaces.reference import Reference, build_reference
from fpgym.plant.puma import DRIVE_FRICTION, PumaPlant
from fpgym.plant.sensors import WrenchSensor, WrenchSensorParams
from fpgym.robots.kinematics import IKError, check_reach
from fpgym.robots.model import RobotParams
from fpgym.robots.puma import make_robot
from fpgym.tasks.base import Measurement, Rig, Task, take_kwargs
from fpgym.validation import choice, flag, non_negative, positive, scene_name, substeps

PUMA_KWARGS = (
    "randomization",
    "arm",
    "timestep",
    "control_dt",
    "scene",
    "solref",
    "solimp",
    "solreffriction",
    "impratio",
    "drive_friction",
    "w_ctrl",
    "max_contact_force_n",
    "init_qpos_noise_rad",
    "wrist_sensor",
    "ft_noise_n",
    "ft_noise_nm",
    "ft_bias_n",
    "ft_bias_nm",
    "ft_cutoff_hz",
)
"""The PUMA's kwargs (:meth:`PumaDrives.from_kwargs`; their defaults live in ``envs/Puma*.toml``)."""

N_JOINTS = 6


def obs_layout(n_phases: int = 3) -> dict[str, slice]:
    """The PUMA observation layout for a task with ``n_phases`` phases (:data:`OBS_LAYOUT`: three)."""
    return {**{k: v for k, v in OBS_LAYOUT.items() if k != "phase"}, "phase": slice(42, 42 + n_phases)}


OBS_LAYOUT: dict[str, slice] = {
    "q": slice(0, 6),  # joint angles α [rad] (encoders)
    "motor_speed": slice(6, 12),  # motor speeds ω = ri·α' [rad/s] (tachometers)
    "current": slice(12, 18),  # armature currents I [A] (current sensors)
    "q_d": slice(18, 24),  # desired joint angles α_d [rad]
    "motor_speed_d": slice(24, 30),  # desired motor speeds ω_d = ri·α_d' [rad/s]
    "motor_accel_d": slice(30, 36),  # desired motor accelerations ω_d' = ri·α_d'' [rad/s²]
    "tau_ext_d": slice(36, 42),  # desired joint external torques n_d, joint side [N·m]
    "phase": slice(42, 45),  # task phase one-hot (the task's three phases)
}
"""PUMA observation layout: name → slice. Everything is what the torque-split controller of [FZ] consumes."""


class PumaDrives(RobotInterface):
    """DC-motor drives at ``control_dt`` (zero-order hold) on a :class:`~fpgym.plant.puma.PumaPlant`.

    Action: 6 normalised amplifier inputs in [-1, 1] (armature voltage ``ku·u_max·a``), clipped. Observation:
    :data:`OBS_LAYOUT`. Signals: ``joint_err_deg`` (α − α_d), ``tau_ext_nm`` (the joint torques of the period's
    mean contact force, ground truth), ``torque_err_nm`` (− n_d), ``reward_ctrl = −w_ctrl·mean(a²)``.
    Randomised: the ranges of the ``randomization`` kwarg's scheme (:attr:`ranges`; ``-v0``:
    :data:`fpgym.randomization.PUMA_RANGES`): friction, contact stiffness, link masses and joint Coulomb friction,
    as factors of the kwargs.

    With a wrist sensor (``sensor``), the observation has 6 more floats (``obs_layout["wrist_wrench"]``): the wrist F/T
    reading in the sensor frame — MuJoCo's force and torque at the flange, tared on the unloaded tool at reset, with
    noise, bias and a low-pass filter — for a learned policy; the torque-split expert ignores it (it stays
    sensorless, as in [FZ]).

    Args:
        robot: the robot parameters (plant and nominal controller model).
        plant: the plant (its scene built for the task).
        control_dt: control period [s].
        w_ctrl: weight of the control-effort reward term.
        init_qpos_noise_rad: std of Gaussian noise on the initial joint angles [rad].
        sensor: the wrist sensor's imperfections, or ``None`` for no sensor in the observation.
    """

    kind = "drives"
    spec_file = "puma"
    schedule = "timed"

    @classmethod
    def kwarg_names(cls) -> tuple[str, ...]:
        return PUMA_KWARGS

    @classmethod
    def rig(cls, kwargs: dict[str, Any], tool: str) -> Rig:
        """Timed tasks; the tool's radius from the ``arm`` kwarg; the control period and the physics step."""
        radius = make_robot(choice("arm", kwargs["arm"], ("paper", "puma560")), peg=tool == "peg").tool_radius_m
        substeps(kwargs["timestep"], kwargs["control_dt"])  # a positive multiple
        return Rig.of("timed", radius, kwargs["timestep"], kwargs["control_dt"])

    @classmethod
    def from_kwargs(cls, kwargs: dict[str, Any], task: Task) -> PumaDrives:
        """The drives, their plant and its scene for ``task`` from exactly :data:`PUMA_KWARGS` (a bad value is a
        ``ValueError`` naming its kwarg; a task point out of reach names the task's kwargs that place it).

        Arguments (every one a ``gym.make`` kwarg; the defaults are in ``envs/robots/puma.toml``):
            randomization: the level scheme (:data:`fpgym.randomization.SCHEMES`): ``"v0"`` (levels ``none``,
                ``train``, ``test``; the robot file's ``[randomization]``) or ``"v1"`` (``none``, ``train``,
                ``ood-near``, ``ood-far``; ``[randomization-v1]``), the ``randomize`` levels the env takes.
            arm: ``"paper"`` (the arm of [FZ]'s simulation) or ``"puma560"`` (Corke/AKB PUMA 560).
            timestep: physics step [s].
            control_dt: control period [s] (a multiple of ``timestep``).
            scene: scene template: ``""`` for the task's (``envs/scenes/puma_<task scene>.xml``), a name in
                ``envs/scenes`` (a string: never a path) or your own template file as a ``pathlib.Path``.
            solref, solimp, solreffriction: MuJoCo parameters of the tool–workpiece contact pair (normal time
                constant/damping ratio, impedance, tangential time constant/damping ratio; time constants in (0, 1]
                s, damping ratios in (0, 100], dmin and dmax in (0, 1), width in (0, 10] m); the defaults keep a
                30–150 N sliding contact steady and free of single-step drop-outs (``docs/plant.md``).
            impratio: MuJoCo's frictional-to-normal impedance ratio (``<option impratio>``), in (0, 1000]; with the
                default ``solreffriction`` (10× ``solref``'s time constant) and 10, the contact carries ζ·F_n from
                ≈ 1 mm/s of sliding up (``docs/plant.md``, "Surface friction").
            drive_friction: the drives' Coulomb friction ri·Mdf in the plant: ``"frictionloss"`` (MuJoCo's joint
                friction loss, a soft constraint that sticks and creeps at low speed — what a real drive does and
                the torque-split controller does not model), ``"smooth"`` (exactly the controller's own model
                ri·Mdf·tanh(ω/0.1 rad/s) of the motor speed ω, applied at every physics step; the paper's
                assumption that the friction is known; needs ``timestep`` < 0.167 ms) or ``"none"``
                (``docs/plant.md``, "Drive friction").
            w_ctrl: reward weight on mean(a²).
            max_contact_force_n: divergence threshold on the normal force [N], > 0.
            init_qpos_noise_rad: std of Gaussian noise on the initial joint angles [rad] (seeded).
            wrist_sensor: add the wrist F/T reading to the observation (6 floats, ``obs_layout["wrist_wrench"]``):
                for learned policies; the torque-split expert stays sensorless.
            ft_noise_n, ft_noise_nm, ft_bias_n, ft_bias_nm, ft_cutoff_hz: the wrist sensor's white-noise std, bias
                range and low-pass cut-off (used with ``wrist_sensor=True``, checked without it too; forces in
                [0, 1000] N, moments in [0, 100] N·m, the cut-off in (0, 1e6] Hz).
        """
        kw = take_kwargs("robot 'puma'", kwargs, PUMA_KWARGS)
        if not task.timed:
            raise ValueError("the PUMA's drives need a timed task (a planned reference)")
        robot = make_robot(choice("arm", kw["arm"], ("paper", "puma560")), peg=task.tool == "peg")
        steps = substeps(kw["timestep"], kw["control_dt"])
        timestep, control_dt = float(kw["timestep"]), float(kw["control_dt"])
        wp = task.workpiece()
        check_reach(robot, np.array(wp.reach_points), ", ".join(wp.reach_kwargs))
        contact = contact_params(kw, wp.friction)
        scene = scene_name(kw["scene"]) or f"puma_{wp.scene}.xml"
        plant = PumaPlant(
            robot,
            scene=scene,
            timestep=timestep,
            substeps=steps,
            surface_z_m=wp.surface_z_m,
            workpiece_center_xy=wp.center_xy,
            contact=contact if wp.contact else None,
            impratio=contact.impratio,
            max_contact_force_n=positive("max_contact_force_n", kw["max_contact_force_n"]),
            hole=wp.hole,
            drive_friction=choice("drive_friction", kw["drive_friction"], DRIVE_FRICTION),
            placeholders=dict(wp.placeholders),
            task=f"the task {task.name!r}",
        )
        sensor = wrench_sensor_params(kw)  # checked with or without the sensor: a bad value is bad either way
        if not flag("wrist_sensor", kw["wrist_sensor"]):
            sensor = None
        drives = cls(
            robot,
            plant,
            control_dt,
            task,
            w_ctrl=non_negative("w_ctrl", kw["w_ctrl"]),
            init_qpos_noise_rad=non_negative("init_qpos_noise_rad", kw["init_qpos_noise_rad"]),
            sensor=sensor,
        )
        drives.use_scheme(kw["randomization"])
        return drives

    def __init__(
        self,
        robot: RobotParams,
        plant: PumaPlant,
        control_dt: float,
        task: Task,
        w_ctrl: float,
        init_qpos_noise_rad: float,
        sensor: WrenchSensorParams | None = None,
    ) -> None:
        n_phases = len(task.phases)
        self.robot, self.plant, self.control_dt = robot, plant, float(control_dt)
        self.w_ctrl = float(w_ctrl)
        self.init_qpos_noise_rad = float(init_qpos_noise_rad)
        self.sensor = WrenchSensor(sensor, self.control_dt) if sensor is not None else None
        base = 42 + n_phases
        wrist = {"wrist_wrench": slice(base, base + 6)}
        self.obs_layout = {**obs_layout(n_phases), **(wrist if sensor is not None else {})}
        size = base + (6 if sensor is not None else 0)
        self.action_space = spaces.Box(-1.0, 1.0, (N_JOINTS,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float64)
        m = plant.model
        names = [f"link{i}" for i in range(1, N_JOINTS + 1)] + ["tool"]
        self._robot_bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
        self._nominal = {
            "pair_friction": m.pair_friction.copy(),
            "pair_solref": m.pair_solref.copy(),
            "body_mass": m.body_mass.copy(),
            "body_inertia": m.body_inertia.copy(),
            "dof_frictionloss": m.dof_frictionloss.copy(),
            "coulomb_nm": plant.coulomb_nm.copy(),
        }
        self._action = np.zeros(N_JOINTS)
        self._obs_size = size
        self._no_wrench = np.zeros(0)
        self._views = plant.views  # views into mjData, made once
        self._follow(task)

    def residual_features(self) -> DriveFeatures:
        """The TCP's offset from the planned point and the force-estimate error (:class:`DriveFeatures`)."""
        return DriveFeatures(self.obs_layout, self.robot)

    def _follow(self, task: Task) -> None:
        """The task's plan as a joint reference (:func:`~fpgym.interfaces.reference.build_reference`)."""
        self.task = task
        try:
            self.reference: Reference = build_reference(task.spec, self.robot, self.control_dt)
        except IKError as exc:  # inside the reach envelope, but not with the tool pointing down all along the path
            raise ValueError(
                f"the arm cannot follow the planned path with its tool down ({exc}); it is placed by "
                f"{', '.join(task.workpiece().reach_kwargs)}"
            ) from None
        ref, gear = self.reference, self.plant.gear
        onehot = np.eye(len(task.phases))[ref.phase]
        table = np.hstack([ref.q, ref.qd * gear, ref.qdd * gear, ref.tau_ext, onehot])
        table.setflags(write=False)
        self._ref_obs = table
        w = self.force_lag_s / self.control_dt  # n_d at the mean instant of the period's force samples
        tau = np.array(ref.tau_ext, dtype=float)
        tau[1:] = ref.tau_ext[1:] - w * (ref.tau_ext[1:] - ref.tau_ext[:-1])
        tau.setflags(write=False)
        self._tau_meas = tau
        self._q_ref = ref.q

    @property
    def spec(self) -> RobotSpec:
        return RobotSpec("drives", self.robot, self.control_dt, dict(self.obs_layout), {"reference": self.reference})

    # --------------------------------------------------------------- episodes
    def apply_randomization(self, values: dict[str, float]) -> None:
        m, nom = self.plant.model, self._nominal
        if m.npair:
            m.pair_friction[:, :2] = nom["pair_friction"][:, :2] * values["friction_scale"]
            m.pair_solref[:, 0] = nom["pair_solref"][:, 0] * values["contact_timeconst_scale"]
        m.body_mass[:] = nom["body_mass"]
        m.body_inertia[:] = nom["body_inertia"]
        m.body_mass[self._robot_bodies] *= values["mass_scale"]
        m.body_inertia[self._robot_bodies] *= values["mass_scale"]
        m.dof_frictionloss[:] = nom["dof_frictionloss"] * values["coulomb_scale"]
        self.plant.coulomb_nm[:] = nom["coulomb_nm"] * values["coulomb_scale"]  # the smooth drive friction, if any

    def reset(self, rng: np.random.Generator, placement: dict[str, Any]) -> None:
        """At rest on the reference's first point (the tool touching the surface, or above the hole), the
        workpiece ``surface_offset_m`` lower or higher than planned and tilted by ``surface_tilt_rad`` about x
        through ``tilt_pivot_m`` (the path's start: the tool starts on the surface whatever the tilt)."""
        m = self.plant.model
        self.plant.place_workpiece_top(
            placement["surface_offset_m"], placement.get("surface_tilt_rad", 0.0), placement.get("tilt_pivot_m")
        )
        mujoco.mj_setConst(m, self.plant.data)
        q0 = np.array(self.reference.q[0])
        if self.init_qpos_noise_rad > 0:
            q0 = q0 + rng.normal(0.0, self.init_qpos_noise_rad, N_JOINTS)
        self.plant.reset(q0)
        self.plant.tool_force[:] = 0.0
        if self.sensor is not None:
            self._rng = rng
            self.sensor.reset(rng, self.plant.wrist_wrench())
            self._wrench = self.sensor.sample(self.plant.wrist_wrench(), rng)

    def apply(self, action: np.ndarray) -> None:
        self.plant.step_normalized(action, self._action)  # clipped into self._action
        if self.sensor is not None:
            self._wrench = self.sensor.sample(self.plant.wrist_wrench(), self._rng)

    def observe(self, k: int) -> np.ndarray:
        obs = np.empty(self._obs_size)  # written in place by one compiled pass (the arm's joints are the model's
        # only dofs and the drives its only activations)
        v = self._views
        drive_observation(v.qpos, v.qvel, self.plant.gear, v.act, self._ref_obs[k], self._wrench_or_none(), obs)
        return obs

    def period(self, k: int) -> tuple[Measurement, dict[str, Any], np.ndarray]:
        """:meth:`measure`, :meth:`signals` and :meth:`observe` in one compiled pass
        (:func:`fpgym.interfaces.puma_kernels.drive_period`)."""
        plant, v = self.plant, self._views
        obs = np.empty(self._obs_size)
        sig = np.empty((3, N_JOINTS))  # fresh rows for this step's info
        steps, sq = drive_period(
            v.period_force,
            v.workpiece_axis,
            v.contact_force,
            v.contact_pos,
            v.tcp,
            v.xaxis,
            v.xanchor,
            v.qpos,
            v.qvel,
            v.act,
            plant.gear,
            self._ref_obs[k],
            self._wrench_or_none(),
            self._q_ref[k],
            self._tau_meas[k],
            self._action,
            v.period_out,
            obs,
            sig,
        )
        out = v.period_out
        top, axis = plant.workpiece_frame()
        meas = Measurement(plant.data.time, v.tcp, out[:3], float(out[3]), steps, plant.period_samples, top, axis)
        return meas, self._signals(k, sig, sq), obs

    def signals(self, k: int, meas: Measurement) -> dict[str, Any]:
        v = self._views
        sig = np.empty((3, N_JOINTS))  # fresh rows for this step's info
        sq = drive_signals(
            v.qpos,
            self._q_ref[k],
            meas.force,
            meas.contact_steps,
            v.contact_force,
            v.contact_pos,
            v.tcp,
            v.xaxis,
            v.xanchor,
            self._tau_meas[k],
            self._action,
            sig,
        )
        return self._signals(k, sig, sq)

    def _signals(self, k: int, sig: np.ndarray, sq: float) -> dict[str, Any]:
        """The info entries of :func:`~fpgym.interfaces.puma_kernels.drive_signals`' rows and a·a."""
        return {
            "joint_err_deg": sig[0],
            "tau_ext_nm": sig[1],
            "torque_err_nm": sig[2],
            "reward_ctrl": -self.w_ctrl * sq / N_JOINTS if k > 0 else 0.0,
        }

    def _wrench_or_none(self) -> np.ndarray:
        return self._wrench if self.sensor is not None else self._no_wrench

    # ---------------------------------------------------------------- pickling
    def state(self) -> dict[str, Any]:
        out = super().state()
        if self.sensor is not None:
            s = self.sensor
            out.update(tare=s.tare.copy(), bias=s.bias.copy(), value=s.value.copy(), wrench=self._wrench.copy())
        return out

    def load_state(self, state: dict[str, Any]) -> None:
        super().load_state(state)
        if self.sensor is not None:
            s = self.sensor
            s.tare, s.bias, s.value = state["tare"].copy(), state["bias"].copy(), state["value"].copy()
            self._wrench = state["wrench"].copy()

    def set_rng(self, rng: np.random.Generator) -> None:
        self._rng = rng


class DriveFeatures(ResidualFeatures):
    """The PUMA drives' residual features (:mod:`fpgym.residual.wrapper`): the TCP's offset from the planned point,
    from the controller's own forward kinematics of α and α_d (world x, y, z) [m]; history keys: F̂ − F_d [N]
    (the expert's signals 0 and 1) and, with a wrist sensor, its normal reading − F_d [N].

    Args:
        layout: the observation layout.
        robot: the nominal robot (the controller's model).
    """

    def __init__(self, layout: dict[str, slice], robot: RobotParams) -> None:
        import pinocchio as pin

        from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio

        self._layout = layout
        self._wrist = "wrist_wrench" in layout
        self.n_error, self.n_keys = 3, 2 if self._wrist else 1
        model = build_pinocchio(robot)
        self._pin = (model, model.createData(), model.getFrameId(TOOL_FRAME))
        self._fk = pin.framesForwardKinematics

    def __call__(self, obs: np.ndarray, signals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lay = self._layout
        model, data, fid = self._pin
        self._fk(model, data, obs[lay["q"]])
        p = data.oMf[fid].translation.copy()
        self._fk(model, data, obs[lay["q_d"]])
        error = p - data.oMf[fid].translation
        keys = [signals[0] - signals[1] if len(signals) >= 2 else 0.0]
        if self._wrist:
            keys.append(float(obs[lay["wrist_wrench"]][2]) - (signals[1] if len(signals) >= 2 else 0.0))
        return error, np.array(keys)
