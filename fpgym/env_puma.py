"""The PUMA envs (``fpgym/PumaPolish-v0``, ``PumaDeburr-v0``, ``PumaInsert-v0``): their kwargs → a
:class:`~fpgym.interfaces.puma.PumaDrives` interface and a timed task, in the :class:`~fpgym.env.ContactEnv`
skeleton."""

from __future__ import annotations

import numpy as np

from fpgym.env import ContactEnv
from fpgym.interfaces.puma import OBS_LAYOUT, PumaDrives
from fpgym.interfaces.reference import Reference
from fpgym.plant.puma import DRIVE_FRICTION, PumaPlant
from fpgym.plant.scene import ContactParams
from fpgym.plant.sensors import WrenchSensorParams
from fpgym.randomization import PUMA_SURFACE_OFFSET, tilt_range
from fpgym.rendering import RENDER_MODES, check_arguments, constructor_kwargs
from fpgym.robots.kinematics import check_reach
from fpgym.robots.model import RobotParams
from fpgym.robots.puma import make_robot
from fpgym.tasks.deburr import BurrParams, burr_kwargs, surface_task
from fpgym.tasks.insert import InsertSpec, InsertTask
from fpgym.validation import (
    choice, flag, interval, non_negative, number, positive, solver_params, task_kwarg, vector,
)

__all__ = ["OBS_LAYOUT", "PumaEnv"]

TASKS = ("polish", "deburr", "insert")


class PumaEnv(ContactEnv):
    """PUMA 560 on DC-motor drives pressing a tool on a rigid workpiece (``fpgym/PumaPolish-v0``), over burrs
    (``fpgym/PumaDeburr-v0``), or inserting a peg into a hole (``fpgym/PumaInsert-v0``).

    The arm of Filaretov & Zuev (2013) (or the standard PUMA 560, ``robot="puma560"``) has one MuJoCo
    ``<dcmotor>`` per joint with the paper's motor values (armature inductance, back-EMF, gear 100, rotor
    inertia, viscous and Coulomb friction). Polishing: a rounded tool tip slides on the workpiece's flat top
    (friction ζ = 0.12, elliptic cone); the path is run forward in 3 s and back in 3 s while the desired normal
    force (100 N) is held, after a ramp-in from zero with the tool already touching. The task is timed: its plan
    is the joint reference the policy observes.

    ## Action Space
    ``Box(-1, 1, (6,), float32)``: amplifier-input voltages Ũ per joint, normalised: ``Ũ = u_max·a`` with
    u_max = 1 V, so the armature voltage is ``ku·Ũ = 100·a`` V (``ku = 100``). Actions outside [-1, 1] (however
    large, if finite) are clipped; NaN/inf or a wrong shape raises ``ValueError``. The voltage is held for
    ``control_dt`` (zero-order hold over ``control_dt / timestep`` physics steps).

    ## Observation Space
    ``Box(-inf, inf, (45,), float64)``, SI units (:data:`~fpgym.interfaces.puma.OBS_LAYOUT`, also
    ``env.unwrapped.obs_layout``):

    | index | signal | unit |
    |---|---|---|
    | 0–5 | joint angles α (encoders) | rad |
    | 6–11 | motor speeds ω = ri·α' (tachometers) | rad/s |
    | 12–17 | armature currents I (current sensors) | A |
    | 18–23 | desired joint angles α_d | rad |
    | 24–29 | desired motor speeds ω_d = ri·α_d' | rad/s |
    | 30–35 | desired motor accelerations ω_d' | rad/s² |
    | 36–41 | desired joint external torques n_d = Jᵀ(α_d)·f_d, joint side | N·m |
    | 42–44 | task phase one-hot (polish/deburr: ramp, out, back; insert: approach, task, press) | – |

    No force sensor reading is observed: the paper's controller estimates the external torque from current,
    speed and acceleration. The ground truth is in ``info`` (for scoring only).

    ## Rewards
    ``reward = reward_pos + reward_force + reward_progress + reward_ctrl`` (each term is in ``info``; they add up
    exactly): ``reward_pos = −w_pos·e/1 mm`` with e the task-frame position error ``pos_err_m`` (polish/deburr:
    the error along the surface, e1; position-only mode: the 3-D error e2; insert: the peg's distance from the
    hole's axis), ``reward_force = −w_force·|F − F_d|/10 N``, ``reward_progress = w_progress·Δ`` with Δ the burr
    height removed this step / 1 mm (deburr), the depth gained / ``insert_depth_m`` (insert), 0 (polish: the
    path is timed), and ``reward_ctrl = −w_ctrl·mean(a²)``.

    ## Episode End
    ``terminated`` when the plan is complete (``ramp_s + duration_s`` of simulated time; insert: descent +
    press). ``truncated`` when the simulation diverges (non-finite state, a MuJoCo warning, or a normal force
    above ``max_contact_force_n``): then ``info["diverged"]`` is ``True``, ``info["diverged_reason"]`` says why,
    and the observation returned is the last finite one.

    ## Info (every step)
    From the task (``docs/scorecard.md``): ``time_s``, ``phase``, ``pos_err_m`` (e1 along the surface in force
    mode, e2 in position-only mode, the lateral offset from the hole's axis for insert), ``normal_offset_m``
    (offset along the surface normal from the planned surface: penetration plus the unknown surface error; insert:
    axial offset from the plan), ``progress_m``, ``force_n`` (the mean normal force on the workpiece over the
    period's physics steps, ground truth), ``force_d_n``, ``force_err_n``, ``contact`` (the tool touched during
    the period); deburr adds ``process_force_n`` and ``burr_residual_max_m``, insert ``insert_depth_m`` and
    ``lateral_offset_m``. From the drives: ``joint_err_deg`` (α − α_d, 6), ``tau_ext_nm`` (joint torques of the
    mean contact force) and ``torque_err_nm`` (− n_d, 6). The reward terms; ``diverged``. The plan is compared
    with the measurements at their instants (the TCP one physics step before the control instant, the mean
    force at the mean of its samples).

    ## Arguments
    Every argument is a ``gym.make`` kwarg; the spec ``envs/PumaPolish-v0.toml`` holds the defaults. A bad value
    is a ``ValueError`` that names the kwarg.

    Args:
        robot: ``"paper"`` (the arm of [FZ]'s simulation) or ``"puma560"`` (Corke/AKB PUMA 560).
        task: ``"polish"``, ``"deburr"`` (burrs across the line resist the tool with a process force opposing its
            motion and wear away by Preston's law, :mod:`fpgym.tasks.deburr`) or ``"insert"`` (a Ø 20 mm peg
            plunged into a rigid square hole at ``path_center`` and pressed home with ``force_n``,
            :mod:`fpgym.tasks.insert`).
        path: ``"line"`` or ``"circle"`` (polish; deburr and insert run along a line).
        force_n: desired normal force (insert: press force) [N], ≥ 0.
        friction: tool–workpiece dry friction ζ, ≥ 0.
        duration_s: out + back time [s] (insert: the descent takes half of it, the press a quarter, at least
            three ramps).
        ramp_s: force ramp-in time at the start point [s] (insert: at the bottom).
        contact: ``False`` for position tracking only (no workpiece collision, zero desired force).
        surface_z_m: planned workpiece top height (insert: the hole's mouth) [m].
        surface_tilt_deg: (train max, test max) of the workpiece's unknown tilt about x through the path's start
            [deg]: ``train`` draws θ uniformly in ±train max, ``test`` in train max–test max of either sign,
            ``none`` level (polish/deburr; default (0, 0): none; docs/benchmark.md, "A tilted workpiece").
        path_center: (x, y) of the path centre (insert: of the hole's axis) [m]; refused if out of reach.
        timestep: physics step [s].
        control_dt: control period [s] (a multiple of ``timestep``).
        scene: scene template: a name in ``envs/scenes`` or the path of your own template file (default: the
            task's, ``puma_polish.xml`` or ``puma_insert.xml``).
        solref, solimp, solreffriction: MuJoCo parameters of the tool–workpiece contact pair (normal time
            constant/damping ratio, impedance, tangential time constant/damping ratio); the defaults keep a
            30–150 N sliding contact steady and free of single-step drop-outs (``docs/plant.md``).
        impratio: MuJoCo's frictional-to-normal impedance ratio (``<option impratio>``), > 0; with the default
            ``solreffriction`` (10× ``solref``'s time constant) and 10, the contact carries ζ·F_n from ≈ 1 mm/s of
            sliding up (``docs/plant.md``, "Surface friction").
        drive_friction: the drives' Coulomb friction ri·Mdf in the plant: ``"frictionloss"`` (MuJoCo's joint
            friction loss, a soft constraint that sticks and creeps at low speed — what a real drive does
            and the torque-split controller does not model), ``"smooth"`` (exactly the controller's own model
            ri·Mdf·tanh(ω/0.1 rad/s) of the motor speed ω, applied at every physics step; the paper's assumption
            that the friction is known; needs ``timestep`` < 0.167 ms) or ``"none"`` (``docs/plant.md``, "Drive
            friction").
        w_pos, w_force, w_progress, w_ctrl: reward weights.
        max_contact_force_n: divergence threshold on the normal force [N], > 0.
        init_qpos_noise_rad: std of Gaussian noise on the initial joint angles [rad] (seeded).
        burr_count, burr_height_m, burr_width_m: (min, max) of the burrs drawn per episode (deburr only; default
            3–5 burrs, 0.2–0.8 mm high, 6–12 mm wide).
        burr_resistance, burr_preston: μ_b and k_p of the process model (deburr only; default 0.3, 1e-3 /N).
        insert_depth_m, hole_clearance_m: depth of the hole (= insertion depth) and radial clearance of the peg
            (insert only; default 30 mm, 0.5 mm) [m].
        wrist_sensor: add the wrist F/T reading to the observation (6 floats, ``obs_layout["wrist_wrench"]``): for
            learned policies; the torque-split expert stays sensorless.
        ft_noise_n, ft_noise_nm, ft_bias_n, ft_bias_nm, ft_cutoff_hz: the wrist sensor's white-noise std, bias
            range and low-pass cut-off (with ``wrist_sensor=True`` only; default 0.5 N, 0.02 N·m, 0.5 N, 0.02 N·m,
            200 Hz).

    A kwarg of another task (e.g. ``burr_count`` with ``task="polish"``) is refused, not ignored.
        randomize: ``"none"``, ``"train"`` or ``"test"``: per episode the workpiece's height (up to 2 mm lower
            than planned, unknown to the controller) and the plant's parameters as factors of these kwargs
            (:data:`fpgym.randomization.PUMA_RANGES`: friction, contact stiffness, link masses and joint friction
            against the controller's nominal model; train and test ranges are disjoint). The draws are in the
            reset ``info["randomization"]``.
        render_mode: ``None``, ``"rgb_array"`` (offscreen; headless with ``MUJOCO_GL=egl``) or ``"human"``
            (MuJoCo's passive viewer). Frames show the path (green) and the contact force (red arrow, 0.15 m at
            the target force); ``metadata["render_fps"]`` is the control rate (one frame per step).
        width, height: ``rgb_array`` image size [px].
        camera: ``"overview"``, ``"closeup"`` (tracks the tool), or any camera of the scene.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 1000}
    interface_kind = "drives"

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
        scene: str | None = None,
        solref: tuple[float, float] | list[float] = (0.002, 1.0),
        solimp: tuple[float, float, float] | list[float] = (0.05, 0.95, 5e-5),
        solreffriction: tuple[float, float] | list[float] = (0.02, 1.0),
        impratio: float = 10.0,
        drive_friction: str = "frictionloss",
        w_pos: float = 1.0,
        w_force: float = 1.0,
        w_progress: float = 1.0,
        w_ctrl: float = 0.01,
        max_contact_force_n: float = 5000.0,
        init_qpos_noise_rad: float = 0.0,
        randomize: str = "none",
        burr_count: tuple[int, int] | list[int] | None = None,
        burr_height_m: tuple[float, float] | list[float] | None = None,
        burr_width_m: tuple[float, float] | list[float] | None = None,
        burr_resistance: float | None = None,
        burr_preston: float | None = None,
        insert_depth_m: float | None = None,
        hole_clearance_m: float | None = None,
        surface_tilt_deg: tuple[float, float] | None = None,
        wrist_sensor: bool = False,
        ft_noise_n: float | None = None,
        ft_noise_nm: float | None = None,
        ft_bias_n: float | None = None,
        ft_bias_nm: float | None = None,
        ft_cutoff_hz: float | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
    ) -> None:
        self._kwargs = constructor_kwargs(locals())
        task = choice("task", task, TASKS)
        path = choice("path", path, ("line", "circle"))
        burrs = burr_kwargs(task, burr_count, burr_height_m, burr_width_m, burr_resistance, burr_preston, BurrParams())
        insert_depth_m = task_kwarg("insert_depth_m", insert_depth_m, task, ("insert",), 0.03)
        hole_clearance_m = task_kwarg("hole_clearance_m", hole_clearance_m, task, ("insert",), 5e-4)
        surface_tilt_deg = task_kwarg("surface_tilt_deg", surface_tilt_deg, task, ("polish", "deburr"), (0.0, 0.0))
        scene = scene if scene is not None else ("puma_insert.xml" if task == "insert" else "puma_polish.xml")
        if task != "polish" and path != "line":
            raise ValueError(f"path must be 'line' for task={task!r} (deburring runs along an edge; insertion "
                             "plunges along the hole's axis)")
        timestep, control_dt = positive("timestep", timestep), positive("control_dt", control_dt)
        substeps = check_arguments(render_mode, timestep, control_dt)
        contact = flag("contact", contact)
        if task == "insert" and not contact:
            raise ValueError("contact=False is position-only tracking; task='insert' needs the hole's contact")
        center = vector("path_center", path_center, 2)
        weights = dict(w_pos=non_negative("w_pos", w_pos), w_force=non_negative("w_force", w_force),
                       w_progress=non_negative("w_progress", w_progress))
        common = dict(force_n=non_negative("force_n", force_n), friction=non_negative("friction", friction),
                      surface_z_m=number("surface_z_m", surface_z_m), path_center=center,
                      surface_offset=PUMA_SURFACE_OFFSET, force_scale_n=10.0, **weights)
        duration_s, ramp_s = positive("duration_s", duration_s), non_negative("ramp_s", ramp_s)
        robot_params = make_robot(robot, peg=task == "insert")
        if task == "insert":
            depth = positive("insert_depth_m", insert_depth_m)
            clearance = positive("hole_clearance_m", hole_clearance_m)
            spec = InsertSpec(timed=True, insert_depth_m=depth, hole_depth_m=depth, peg_radius_m=robot_params.tool_radius_m,
                              hole_half_width_m=robot_params.tool_radius_m + clearance, descend_s=duration_s / 2,
                              press_ramp_s=ramp_s, press_s=max(3 * ramp_s, duration_s / 4), **common)
            the_task = InsertTask(spec)
            points = np.array([spec.tool_start, spec.tool_start - np.array([0.0, 0.0, spec.start_gap_m + depth])])
            hole = (spec.hole_half_width_m, depth)
        else:
            tilt = tilt_range(*interval("surface_tilt_deg", surface_tilt_deg))
            the_task = surface_task(task, burrs, timed=True, path=path, contact=contact, duration_s=duration_s,
                                    ramp_s=ramp_s, surface_tilt=tilt, **common)
            spec = the_task.spec
            route = spec.make_path()
            points = np.array([route(s)[0] for s in np.linspace(0.0, 1.0, 33)])
            hole = None
        check_reach(robot_params, points, "path_center" if task != "insert" else "path_center (the hole)")
        impratio = positive("impratio", impratio)
        contact_params = ContactParams(
            friction=spec.friction, solref=solver_params("solref", solref, 2),
            solimp=solver_params("solimp", solimp, 3), solreffriction=solver_params("solreffriction", solreffriction, 2),
            impratio=impratio,
        ) if spec.contact else None
        plant = PumaPlant(
            robot_params, scene=str(scene), timestep=timestep, substeps=substeps, surface_z_m=spec.surface_z_m,
            workpiece_center_xy=spec.path_center, contact=contact_params,
            max_contact_force_n=positive("max_contact_force_n", max_contact_force_n), hole=hole,
            drive_friction=choice("drive_friction", drive_friction, DRIVE_FRICTION),
        )
        sensor = None
        if flag("wrist_sensor", wrist_sensor):
            sensor = WrenchSensorParams(non_negative("ft_noise_n", 0.5 if ft_noise_n is None else ft_noise_n),
                                        non_negative("ft_noise_nm", 0.02 if ft_noise_nm is None else ft_noise_nm),
                                        non_negative("ft_bias_n", 0.5 if ft_bias_n is None else ft_bias_n),
                                        non_negative("ft_bias_nm", 0.02 if ft_bias_nm is None else ft_bias_nm),
                                        positive("ft_cutoff_hz", 200.0 if ft_cutoff_hz is None else ft_cutoff_hz))
        else:
            for name, value in (("ft_noise_n", ft_noise_n), ("ft_noise_nm", ft_noise_nm), ("ft_bias_n", ft_bias_n),
                                ("ft_bias_nm", ft_bias_nm), ("ft_cutoff_hz", ft_cutoff_hz)):
                if value is not None:
                    raise ValueError(f"{name} sets the wrist sensor: give wrist_sensor=True too")
        interface = PumaDrives(robot_params, plant, control_dt, w_ctrl=non_negative("w_ctrl", w_ctrl),
                               init_qpos_noise_rad=non_negative("init_qpos_noise_rad", init_qpos_noise_rad),
                               sensor=sensor)
        self._setup(interface, the_task, randomize, render_mode, width, height, camera)

    @property
    def robot(self) -> RobotParams:
        """The robot's nominal parameters."""
        return self.interface.robot

    @property
    def reference(self) -> Reference:
        """The joint reference of the task's plan (:class:`~fpgym.interfaces.reference.Reference`)."""
        return self.interface.reference
