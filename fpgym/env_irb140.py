"""The IRB140 envs (``fpgym/Irb140Polish-v0``, ``Irb140Deburr-v0``, ``Irb140Insert-v0``): their kwargs → an
:class:`~fpgym.interfaces.irb140.Irb140Link` interface and an event-driven task, in the
:class:`~fpgym.env.ContactEnv` skeleton."""

from __future__ import annotations

import numpy as np

from fpgym.env import ContactEnv
from fpgym.interfaces.irb140 import IRB140_OBS_LAYOUT, TOOL_DOWN_IRB140, Irb140Link
from fpgym.plant.hole import HOLE_WALL_FRICTION
from fpgym.plant.irb140 import Irb140Plant
from fpgym.plant.scene import ContactParams
from fpgym.plant.sensors import WrenchSensorParams
from fpgym.randomization import Uniform, tilt_range
from fpgym.rendering import RENDER_MODES, check_arguments, constructor_kwargs
from fpgym.robots.irb140 import irb140
from fpgym.robots.kinematics import check_reach
from fpgym.robots.model import RobotParams
from fpgym.tasks.deburr import BurrParams, burr_kwargs, surface_task
from fpgym.tasks.insert import InsertSpec, InsertTask
from fpgym.validation import choice, integer, interval, non_negative, number, positive, task_kwarg, vector

__all__ = ["IRB140_OBS_LAYOUT", "TOOL_DOWN_IRB140", "Irb140Env"]

TASKS = ("polish", "deburr", "insert")


class Irb140Env(ContactEnv):
    """ABB IRB140 behind a position-only industrial interface with a wrist force/torque sensor.

    ``task="polish"`` (``fpgym/Irb140Polish-v0``, the thesis' force experiment): press a probe on a compliant
    workpiece whose height is unknown, then move along +y while holding the force. ``task="deburr"``
    (``fpgym/Irb140Deburr-v0``, the thesis' "pressure and speed change" experiment): the same over burrs that
    resist the feed (:mod:`fpgym.tasks.deburr`), so the expert's y integral slows it while the force is held.
    ``task="insert"`` (``fpgym/Irb140Insert-v0``, the moment experiment turned into a task): seat a Ø 20 mm peg
    at the bottom of a 30 mm deep square hole (0.25 mm clearance, 3 mm entry funnel) in a block on a compliant
    fixture (``stiffness_n_per_m`` along x, y, z; 100 N·m/rad about y) whose position (±1 mm) and tilt about y
    (3°–5° either way: a tilt the peg cannot enter without the moment law) are drawn on reset and unknown to the
    controller. The tasks are event-driven: the controller decides
    when to move; phases follow the ground truth (approach → contact → task).

    ## Action Space
    ``Box(-1, 1, (6,), float32)``: joint position targets, normalised to the joint ranges
    (``q = mid + a·half_range``), accepted once per ``control_dt`` (0.03 s, the thesis' 33 Hz RS-232 link),
    interpolated and rate-limited by the controller, tracked by stiff servos
    (:class:`~fpgym.plant.irb140.Irb140Plant`). The policy never commands torque. NaN/inf or a wrong shape
    raises ``ValueError``; values outside [-1, 1] (however large, if finite) are clipped.

    ## Observation Space
    ``Box(-inf, inf, (13,), float64)`` (:data:`~fpgym.interfaces.irb140.IRB140_OBS_LAYOUT`, also
    ``env.unwrapped.obs_layout``): the last accepted joint targets [rad] (indices 0–5; the IRC5 link is one-way:
    no measured pose comes back), the wrist sensor's force [N] (6–8) and moment [N·m] (9–11) in the sensor frame
    (z along the tool, into the surface; tared on the unloaded tool at reset, with noise, bias and a low-pass
    filter), and the time [s] (12).

    ## Rewards
    ``reward = reward_pos + reward_force + reward_progress + reward_ctrl`` (terms in ``info``, adding up
    exactly): ``reward_pos = −w_pos·e/1 mm`` with e the task-frame position error ``pos_err_m`` (polish/deburr:
    the distance from the path in the surface plane; insert: the peg's distance from the hole's axis),
    ``reward_force = −w_force·|F − F_d|/0.5 N`` after the first contact, ``reward_progress = w_progress·Δ`` with
    Δ the advance along the path / its length (plus the burr height removed / 1 mm when deburring) or the depth
    gained / ``insert_depth_m``, and ``reward_ctrl = −w_ctrl·mean((a_k − a_{k−1})²)``.

    ## Episode End
    ``terminated`` once the goal is reached and held for 0.3 s: the probe has covered ``path_length_m`` along +y
    (within 3 mm: the force law slows the motion against friction) in contact and rests, or the peg is seated
    (``insert_depth_m`` within 1 mm) and rests. ``truncated`` at ``max_time_s`` or on divergence
    (``info["diverged"]``).

    ## Info (every step)
    From the task: ``time_s``, ``phase`` (approach / contact / task, from the ground truth), ``pos_err_m``,
    ``normal_offset_m`` (height above the planned surface; insert: how far short of the target depth),
    ``progress_m``, ``force_n`` (the true normal force, mean over the period), ``force_d_n``, ``force_err_n``,
    ``contact``; deburr adds ``process_force_n`` and ``burr_residual_max_m``, insert ``insert_depth_m`` and
    ``lateral_offset_m``. From the link: ``joint_err_deg`` (servo tracking error against the targets),
    ``moment_err_nm`` (the true moment about the sensor's y; desired 0), ``wrist_wrench`` (the sensor reading).
    The reward terms; ``diverged``.

    ## Arguments
    Every argument is a ``gym.make`` kwarg; the specs ``envs/Irb140*.toml`` hold the defaults. A bad value is a
    ``ValueError`` that names the kwarg.

    Args:
        task: ``"polish"``, ``"deburr"`` or ``"insert"``.
        force_n: desired force along the tool axis [N] (thesis: 1.5 N), also the contact threshold, > 0.
        friction: probe/peg–workpiece dry friction ζ, ≥ 0.
        stiffness_n_per_m, damping_n_s_per_m: the workpiece's spring (insert: the fixture's) k_e, c_e, > 0.
        surface_z_m: planned height of the workpiece top (insert: the hole's mouth) [m].
        surface_range_m: the top's real height is drawn uniformly in ±this around the plan on reset [m]
            (polish/deburr; default 10 mm).
        surface_tilt_deg: (train max, test max) of the workpiece's unknown tilt about x through the path's start
            [deg]: ``train`` draws θ uniformly in ±train max, ``test`` in train max–test max of either sign,
            ``none`` level (polish/deburr; default (0, 0): none; docs/benchmark.md, "A tilted workpiece").
        start_xy: (x, y) of the probe over the workpiece at the start (insert: the planned hole axis) [m];
            refused if out of reach.
        start_gap_m: start height of the probe tip above the planned surface [m].
        path_length_m: task motion along +y [m] (polish/deburr; default 0.1 m).
        approach_speed_mps: average approach speed of the thesis' experiment (15 mm/s), for the expert.
        task_duration_s: planned duration of the task motion [s] (for the expert; polish/deburr; default 8 s).
        timestep: physics step [s]; control_dt: link period [s] (a multiple of it).
        latency_steps: 0 or 1 link periods of delay.
        ft_noise_n, ft_noise_nm, ft_bias_n, ft_bias_nm: the sensor's white-noise std and bias range (≥ 0).
        ft_cutoff_hz: the sensor's first-order low-pass cut-off [Hz] (> 0; a large value is unfiltered).
        max_time_s: episode time limit [s].
        w_force, w_pos, w_progress, w_ctrl: reward weights.
        max_contact_force_n: divergence threshold [N], > 0.
        hole_half_width_m, hole_depth_m: the square hole (insert only; default 10.25 mm, 30 mm) [m].
        insert_depth_m: target depth of the peg's end (insert only; ≤ ``hole_depth_m``; default 30 mm) [m].
        hole_offset_range_m, hole_tilt_range_deg: the hole's pose drawn per episode at every level (insert only):
            its (x, y) offset uniformly in ±``hole_offset_range_m`` (default 1 mm), the magnitude of its tilt about y
            uniformly in (min, max) ``hole_tilt_range_deg`` (default 3°–5°) with a random sign.
        burr_count, burr_height_m, burr_width_m, burr_resistance, burr_preston: the burrs and the process model
            (deburr only; :mod:`fpgym.tasks.deburr`; default 3–5 burrs, 0.2–0.8 mm, 6–12 mm, μ_b 2, k_p 0.08 /N).

    A kwarg of another task (e.g. ``hole_depth_m`` with ``task="polish"``) is refused, not ignored.
        randomize: ``"none"``, ``"train"`` or ``"test"``: per-episode workpiece/fixture stiffness, friction,
            sensor noise and bias as factors of these kwargs (:data:`fpgym.randomization.IRB140_RANGES`,
            disjoint train and test ranges; the draws are in the reset ``info["randomization"]``). The surface
            height (polish) and the hole's pose (insert) are drawn at every level.
        render_mode, width, height, camera: as :class:`fpgym.env_puma.PumaEnv`.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 33}
    interface_kind = "link"

    def __init__(
        self,
        task: str = "polish",
        force_n: float = 1.5,
        friction: float = 0.1,
        stiffness_n_per_m: float = 300.0,
        damping_n_s_per_m: float = 2.0,
        surface_z_m: float = 0.25,
        surface_range_m: float | None = None,
        surface_tilt_deg: tuple[float, float] | None = None,
        start_xy: tuple[float, float] | list[float] = (0.5, -0.05),
        start_gap_m: float = 0.05,
        path_length_m: float | None = None,
        approach_speed_mps: float = 0.015,
        task_duration_s: float | None = None,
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
        w_ctrl: float = 1.0,
        max_contact_force_n: float = 200.0,
        hole_half_width_m: float | None = None,
        hole_depth_m: float | None = None,
        insert_depth_m: float | None = None,
        hole_offset_range_m: float | None = None,
        hole_tilt_range_deg: tuple[float, float] | list[float] | None = None,
        randomize: str = "none",
        burr_count: tuple[int, int] | list[int] | None = None,
        burr_height_m: tuple[float, float] | list[float] | None = None,
        burr_width_m: tuple[float, float] | list[float] | None = None,
        burr_resistance: float | None = None,
        burr_preston: float | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
    ) -> None:
        self._kwargs = constructor_kwargs(locals())
        task = choice("task", task, TASKS)
        burrs = burr_kwargs(task, burr_count, burr_height_m, burr_width_m, burr_resistance, burr_preston,
                            BurrParams(resistance=2.0, preston=0.08))  # one pass at 1.5 N wears 0.72 mm off 6 mm
        surface = ("polish", "deburr")
        surface_range_m = task_kwarg("surface_range_m", surface_range_m, task, surface, 0.01)
        surface_tilt_deg = task_kwarg("surface_tilt_deg", surface_tilt_deg, task, ("polish", "deburr"), (0.0, 0.0))
        path_length_m = task_kwarg("path_length_m", path_length_m, task, surface, 0.1)
        task_duration_s = task_kwarg("task_duration_s", task_duration_s, task, surface, 8.0)
        hole_half_width_m = task_kwarg("hole_half_width_m", hole_half_width_m, task, ("insert",), 0.01025)
        hole_depth_m = task_kwarg("hole_depth_m", hole_depth_m, task, ("insert",), 0.03)
        insert_depth_m = task_kwarg("insert_depth_m", insert_depth_m, task, ("insert",), 0.03)
        hole_offset_range_m = task_kwarg("hole_offset_range_m", hole_offset_range_m, task, ("insert",), 0.001)
        hole_tilt_range_deg = task_kwarg("hole_tilt_range_deg", hole_tilt_range_deg, task, ("insert",), (3.0, 5.0))
        timestep, control_dt = positive("timestep", timestep), positive("control_dt", control_dt)
        check_arguments(render_mode, timestep, control_dt)
        robot = irb140(peg=task == "insert")
        x0, y0 = vector("start_xy", start_xy, 2)
        weights = dict(w_pos=non_negative("w_pos", w_pos), w_force=non_negative("w_force", w_force),
                       w_progress=non_negative("w_progress", w_progress))
        common = dict(timed=False, force_n=positive("force_n", force_n), friction=non_negative("friction", friction),
                      surface_z_m=number("surface_z_m", surface_z_m), start_gap_m=positive("start_gap_m", start_gap_m),
                      approach_speed_mps=positive("approach_speed_mps", approach_speed_mps),
                      max_time_s=positive("max_time_s", max_time_s), force_scale_n=0.5, **weights)
        if task == "insert":
            spec = InsertSpec(
                path_center=(x0, y0), insert_depth_m=positive("insert_depth_m", insert_depth_m),
                hole_depth_m=positive("hole_depth_m", hole_depth_m),
                hole_half_width_m=positive("hole_half_width_m", hole_half_width_m), peg_radius_m=robot.tool_radius_m,
                hole_offset_range_m=non_negative("hole_offset_range_m", hole_offset_range_m),
                hole_tilt_range_rad=tuple(float(np.radians(a)) for a in interval("hole_tilt_range_deg", hole_tilt_range_deg)),
                **common,
            )
            the_task = InsertTask(spec)
            hole = (spec.hole_half_width_m, spec.hole_depth_m)
            center = spec.path_center
            points = np.array([spec.tool_start, spec.start_point - np.array([0.0, 0.0, spec.hole_depth_m])])
            scene = "irb140_insert.xml"
        else:
            length = positive("path_length_m", path_length_m)
            r = non_negative("surface_range_m", surface_range_m)
            tilt = tilt_range(*interval("surface_tilt_deg", surface_tilt_deg))
            the_task = surface_task(task, burrs, path="line", path_center=(x0, y0 + length / 2), path_length_m=length,
                                    task_duration_s=positive("task_duration_s", task_duration_s),
                                    surface_offset=Uniform(-r, r), surface_tilt=tilt, **common)
            spec = the_task.spec
            hole, center, scene = None, spec.path_center, "irb140_polish.xml"
            points = np.array([spec.tool_start, spec.start_point + np.array([0.0, length, 0.0])])
        check_reach(robot, points, "start_xy")
        plant = Irb140Plant(
            robot, scene=scene, timestep=timestep, control_dt=control_dt, surface_z_m=spec.surface_z_m,
            workpiece_center_xy=center, hole=hole, stiffness_n_per_m=positive("stiffness_n_per_m", stiffness_n_per_m),
            damping_n_s_per_m=positive("damping_n_s_per_m", damping_n_s_per_m),
            contact=ContactParams(friction=spec.friction, **(HOLE_WALL_FRICTION if hole is not None else {})),
            latency_steps=integer("latency_steps", latency_steps, 0, 1),
            max_contact_force_n=positive("max_contact_force_n", max_contact_force_n),
        )
        sensor = WrenchSensorParams(non_negative("ft_noise_n", ft_noise_n), non_negative("ft_noise_nm", ft_noise_nm),
                                    non_negative("ft_bias_n", ft_bias_n), non_negative("ft_bias_nm", ft_bias_nm),
                                    positive("ft_cutoff_hz", ft_cutoff_hz))
        interface = Irb140Link(robot, plant, sensor, w_ctrl=non_negative("w_ctrl", w_ctrl))
        self._setup(interface, the_task, randomize, render_mode, width, height, camera)

    @property
    def robot(self) -> RobotParams:
        """The robot's nominal parameters."""
        return self.interface.robot

    def normalize(self, q: np.ndarray) -> np.ndarray:
        """Joint angles [rad] → actions in [-1, 1]."""
        return self.interface.normalize(q)
