"""The polishing task: a path on a flat surface, run while pressing a desired normal force.

Timed ([FZ] §6, the PUMA envs): "the end effector moves forward along the trajectory in 3 s and back in 3 s",
after a force ramp-in at rest with the tool touching; mode 2 adds a constant 100 N normal force with dry friction
ζ = 0.12; ``contact=False`` is the paper's mode 1 (position tracking only). Event ([TH]'s force experiment, the
IRB140 envs): approach a surface whose height is unknown, detect contact, hold the force while moving along the
path; the controller decides when.

Errors are measured in the task frame (``docs/scorecard.md``): in force mode the position error ``pos_err_m`` is
the paper's e1 — the error *along the surface* (the tangential components of the tool's offset from the planned
point, timed; its distance from the path, event) — and ``normal_offset_m`` is the offset along the surface normal
from the planned surface (penetration plus the surface's unknown height error). In position-only mode
``pos_err_m`` is the 3-D error e2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np

from fpgym.controllers.torque_split import friction_deflected_force
from fpgym.randomization import Range, Uniform, offset_draw, tilt_range
from fpgym.tasks.base import (
    MAX_EPISODE_S,
    MAX_PLAN_S,
    MIN_PLAN_S,
    Measurement,
    Rig,
    Task,
    Workpiece,
    flat_wrench,
    step_info,
    take_kwargs,
)
from fpgym.tasks.paths import CirclePath, LinePath, out_and_back, smooth_ramp
from fpgym.validation import (
    at_most,
    choice,
    flag,
    length,
    non_negative,
    point,
    positive,
)

SURFACE_KWARGS = (
    "force_n",
    "friction",
    "surface_z_m",
    "path_center",
    "path_length_m",
    "surface_offset_m",
    "surface_tilt_deg",
    "w_pos",
    "w_force",
    "w_progress",
    "force_scale_n",
)
"""The kwargs of a surface task on both schedules."""
TIMED_KWARGS = ("contact", "duration_s", "ramp_s")
"""The surface tasks' kwargs on the timed schedule (the plan's timeline; ``contact=False`` for position only)."""
EVENT_KWARGS = ("start_gap_m", "approach_speed_mps", "task_duration_s", "max_time_s")
"""The surface tasks' kwargs on the event schedule (the start above the surface, planning data, the time limit)."""

TIMED_PHASES = ("ramp", "out", "back")
"""Timed phases: ``ramp`` (at rest on the start point while the desired force ramps in from 0), ``out`` (forward
stroke), ``back`` (return stroke). The strokes are scored."""
EVENT_PHASES = ("approach", "contact", "task")
"""Event phases, from the ground truth: ``approach`` (before the first contact), ``contact`` (touching, not yet
moving along the path), ``task`` (moving along it: scored)."""


@dataclass(frozen=True, kw_only=True)
class SurfaceSpec:
    """What every surface task's spec has (:class:`PolishSpec`, :class:`~fpgym.tasks.curved.CurvedSpec`; frozen:
    also the description the experts plan with). The fields without a value are the task's kwargs (their defaults
    live in ``envs/``); a field of the other schedule is ``None``.

    Attributes:
        timed: the task plans the motion in time (``sample``); else the controller times it (event).
        force_n: desired normal force [N].
        friction: dry friction ζ between tool and workpiece (its compiled value; randomised around it).
        contact: force mode; ``False`` = position tracking only (the workpiece does not collide).
        surface_z_m: planned height of the workpiece's top face (a cylinder's crown) [m].
        path_center: (x, y) of the path's centre on the surface [m].
        path_length_m: the path's length on the planned surface [m].
        surface_offset: the draw of the surface's real height offset per level [m].
        w_pos, w_force, w_progress: reward weights.
        force_scale_n: the force error that costs ``w_force`` per step [N].
        duration_s: timed: out + back [s].
        ramp_s: timed: force ramp-in at rest [s].
        start_gap_m: event: start height of the tool tip above the planned surface [m].
        approach_speed_mps: event: average approach speed (planning data for the controller) [m/s].
        task_duration_s: event: planned duration of the motion along the path (planning data) [s].
        max_time_s: event: episode time limit [s].
        settle_s: event: the goal must hold this long to end the episode [s] (constant).
        end_tolerance_m: event: the path counts as covered this close to its end [m] (the thesis' force law
            slows the feed against friction, so the planned end may be reached a little short; constant).
        pos_tolerance_m: success: the largest position error (e1 in force mode, e2 without) [m] (constant).
        force_rms_fraction: success: the force-error RMS, as a fraction of ``force_n`` (constant).
        friction_speed_eps: regularises v/|v| in eq. (24) near standstill [m/s] (constant).
    """

    timed: bool
    force_n: float
    friction: float
    contact: bool
    surface_z_m: float
    path_center: tuple[float, float]
    path_length_m: float
    surface_offset: Range | Uniform
    w_pos: float
    w_force: float
    w_progress: float
    force_scale_n: float
    duration_s: float | None = None
    ramp_s: float | None = None
    start_gap_m: float | None = None
    approach_speed_mps: float | None = None
    task_duration_s: float | None = None
    max_time_s: float | None = None
    settle_s: float = 0.3
    end_tolerance_m: float = 3e-3
    pos_tolerance_m: float = 1e-3
    force_rms_fraction: float = 0.1
    friction_speed_eps: float = 1e-3

    @property
    def total_s(self) -> float:
        """Timed: the episode's length [s], ramp + out + back."""
        return self.ramp_s + self.duration_s

    @property
    def phases(self) -> tuple[str, ...]:
        """The phase names (timed or event)."""
        return TIMED_PHASES if self.timed else EVENT_PHASES


@dataclass(frozen=True, kw_only=True)
class PolishSpec(SurfaceSpec):
    """Parameters of a polishing task: a surface task's (:class:`SurfaceSpec`) and its path's (the task's kwargs,
    :meth:`PolishTask.from_kwargs`).

    Attributes:
        path: ``"line"`` (along +y, centred on ``path_center``) or ``"circle"`` (around it; timed only).
        circle_radius_m: timed: radius of the circle [m].
        surface_tilt: the draw of the workpiece's real tilt about the x axis through the path's start, per level
            [rad] (the surface rises ``tan θ`` per metre along +y: a workpiece seated on its fixture out of level —
            unknown to the controllers, which plan on a level surface).
        tilt_rad: the slope the plan assumes (a controller given the true tilt plans with it, :meth:`with_truth`;
            the task's own spec keeps 0, the level surface it was drawn for) [rad].
    """

    path: str
    surface_tilt: Range | Uniform
    circle_radius_m: float | None = None
    tilt_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.path not in ("line", "circle"):
            raise ValueError(f"unknown path {self.path!r}; choose 'line' or 'circle'")
        if not self.timed and self.path != "line":
            raise ValueError("an event-driven polishing task runs along a line")

    @property
    def tilts(self) -> bool:
        """Whether the task draws a tilt of the workpiece (:attr:`surface_tilt` is not the constant 0)."""
        t = self.surface_tilt
        return isinstance(t, Range) or t.high > t.low or t.low != 0.0

    @cached_property
    def _path(self) -> LinePath | CirclePath:
        return self.make_path()

    def make_path(self) -> LinePath | CirclePath:
        """The geometric path on the planned surface."""
        cx, cy = self.path_center
        z = self.surface_z_m
        if self.path == "line":
            h = self.path_length_m / 2
            return LinePath((cx, cy - h, z), (cx, cy + h, z + 2 * h * math.tan(self.tilt_rad)))
        return CirclePath((cx, cy, z), self.circle_radius_m, slope=math.tan(self.tilt_rad))

    @property
    def start_point(self) -> np.ndarray:
        """Where the path starts, on the planned surface [m]."""
        return self._path(0.0)[0]

    @property
    def tool_start(self) -> np.ndarray:
        """Event: where the tool's tip starts, ``start_gap_m`` above the path's start [m]."""
        return self.start_point + np.array([0.0, 0.0, self.start_gap_m])

    def planned_speeds_mps(self, samples: int = 4001) -> np.ndarray:
        """The tool's planned speed along the path at ``samples`` instants evenly spread over the scored motion
        (timed: the out and back strokes; event: the thesis' cubic timing law over ``task_duration_s``) [m/s]."""
        if self.timed:
            t = np.linspace(self.ramp_s, self.total_s, samples)
            return np.array([float(np.linalg.norm(self.sample(float(tk))[1])) for tk in t])
        tau = np.linspace(0.0, 1.0, samples)
        return 6.0 * self.path_length_m / self.task_duration_s * tau * (1.0 - tau)  # ṡ of eqs. (18)–(20)

    @property
    def slowest_planned_speed_mps(self) -> float:
        """The speed the plan exceeds over 90 % of its scored motion (its 10th percentile: the strokes start and
        end at rest, so the minimum is 0) [m/s] — the speed from which the contact must carry Coulomb friction
        (``docs/plant.md``, "Surface friction")."""
        return float(np.percentile(self.planned_speeds_mps(), 10.0))

    def with_truth(self, draws: dict[str, float]) -> PolishSpec:
        """The spec planned on the episode's true surface (its drawn height offset and tilt; what a privileged
        controller plans with)."""
        tilt = {"tilt_rad": draws["surface_tilt_rad"]} if "surface_tilt_rad" in draws else {}
        return replace(self, surface_z_m=self.surface_z_m + draws.get("surface_offset_m", 0.0), **tilt)

    def feed(self, s_m: float) -> np.ndarray:
        """Event: the tool's planned displacement from where it found the surface after ``s_m`` along the line
        (rising with the planned slope) [m]."""
        return s_m * np.array([0.0, 1.0, math.tan(self.tilt_rad)])

    def feed_tangent(self, s_m: float) -> np.ndarray:
        """Event: d :meth:`feed` / ds at ``s_m`` (the feed direction; not normalised on a slope) [-]."""
        return np.array([0.0, 1.0, math.tan(self.tilt_rad)])

    def force_direction(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Timed: the force the tool must exert per newton of normal force, [FZ] eq. (24) (what the torque-split
        expert plans its joint torques with; :func:`fpgym.controllers.torque_split.friction_deflected_force`)."""
        return friction_deflected_force(1.0, self.friction, vel, self.friction_speed_eps)

    def desired_wrench(self, force_n: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Timed: the force the tool must exert on the planned surface at ``pos`` moving at ``vel`` [N]
        (:func:`~fpgym.tasks.base.flat_wrench`)."""
        return flat_wrench(force_n, self.friction, vel, self.friction_speed_eps)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
        """Timed: ``(p, v, a, F_d, phase)`` of the plan at time t — out and back along the path after the ramp
        (quintic timing), the desired force ramped in from 0 at rest."""
        s, ds, dds, stroke = out_and_back(t, self.ramp_s, self.duration_s / 2)
        pos, dp, ddp = self._path(s)
        force = self.force_n * smooth_ramp(t, self.ramp_s) if self.contact else 0.0
        return pos, dp * ds, dp * dds + ddp * ds * ds, force, stroke


class PolishTask(Task):
    """Polishing (see the module docstring). Success: the episode completed without divergence; in force mode
    no contact lost while scored, e1 ≤ ``pos_tolerance_m`` and the force-error RMS ≤ ``force_rms_fraction``
    of the target; in position-only mode e2 ≤ ``pos_tolerance_m``.

    Args:
        spec: the parameters.
    """

    name = "polish"

    @classmethod
    def kwarg_names(cls, schedule: str) -> tuple[str, ...]:
        """The surface kwargs, the schedule's (:data:`TIMED_KWARGS`, :data:`EVENT_KWARGS`) and, timed, ``path``
        and ``circle_radius_m`` (an event-driven polishing task runs along a line)."""
        return SURFACE_KWARGS + (TIMED_KWARGS + ("path", "circle_radius_m") if schedule == "timed" else EVENT_KWARGS)

    @classmethod
    def from_kwargs(cls, kwargs: dict[str, Any], rig: Rig) -> PolishTask:
        """The task from exactly its kwargs (:meth:`kwarg_names`); a bad value is a ``ValueError`` naming it.

        Arguments (every one a ``gym.make`` kwarg; defaults: ``envs/*Polish-v0.toml``, ``envs/robots/*.toml``):
            force_n: desired normal force [N] (≥ 0 timed, > 0 event: also the contact threshold).
            friction: tool–workpiece dry friction ζ, ≥ 0.
            surface_z_m: planned workpiece top height [m], > 0.
            path_center: (x, y) of the path's centre on the surface [m]; a path out of reach is refused.
            path_length_m: the line's length along +y [m].
            surface_offset_m: the workpiece's unknown height offset [m]: a pair (low, high) drawn at every level,
                or a table of levels ``{"train": (low, high), "test": (low, high)}`` (``-v1``: ``"ood-near"``,
                ``"ood-far"`` for ``"test"``; 0 at ``none``; disjoint intervals).
            surface_tilt_deg: (train max, test max) of the workpiece's unknown tilt about x through the path's
                start [deg]: ``train`` draws θ uniformly in ±train max, ``test`` in train max–test max of either
                sign, ``none`` level; (0, 0): none; or a table of levels in degrees (the ``-v1`` ids:
                :func:`fpgym.randomization.tilt_range`; docs/benchmark.md, "A tilted workpiece").
            w_pos, w_force, w_progress: reward weights; force_scale_n: the force error costing ``w_force`` [N].
            path: timed: ``"line"`` or ``"circle"``; circle_radius_m: timed: the circle's radius [m].
            contact: timed: ``False`` for position tracking only ([FZ] mode 1: no collision, zero force).
            duration_s: timed: out + back time [s]; ramp_s: timed: the force ramp-in at the start point [s].
            start_gap_m: event: the tool's start height above the planned surface [m].
            approach_speed_mps: event: average approach speed (planning data) [m/s].
            task_duration_s: event: planned duration of the motion along the path (planning data) [s].
            max_time_s: event: the episode's time limit [s].
        """
        own = take_kwargs(f"task {cls.name!r}", kwargs, cls.kwarg_names(rig.schedule))
        return cls(PolishSpec(**surface_params(own, rig)), rig)

    def __init__(self, spec: PolishSpec, rig: Rig) -> None:
        super().__init__(spec, rig)
        self.phases = spec.phases
        self.scored_phases = frozenset({"out", "back"} if spec.timed else {"task"})
        if spec.timed:  # the plan at the instants the interface measures the TCP and the force, per control step
            self.steps, self._p, self._f, phases = self.timed_plan()
            self._phase_at = list(phases)
        path = spec.make_path()
        self._circle = isinstance(path, CirclePath)
        start = np.asarray(spec.start_point, dtype=float)
        self._start = start.tolist()
        if not self._circle:
            u = np.subtract(path.end, path.start) / path.length_m
            self._u = u.tolist()
        self._reset_episode()

    # ------------------------------------------------------------------ episode
    def _reset_episode(self) -> None:
        self.terminated = False
        self.phase = self.phases[0]
        self.progress_m = 0.0
        self._settled = 0
        self.tool_force = np.zeros(3)

    def reset(self, rng: np.random.Generator, level: str) -> dict[str, float]:
        """Draws the surface's real height offset (``spec.surface_offset``) and, if the spec has one, its tilt
        (``spec.surface_tilt``)."""
        self._reset_episode()
        self.draws = {"surface_offset_m": self.spec.surface_offset.draw(level, rng)}
        if self.spec.tilts:
            self.draws["surface_tilt_rad"] = self.spec.surface_tilt.draw(level, rng)
        return dict(self.draws)

    def workpiece(self) -> Workpiece:
        """A flat workpiece under the path (scene ``polish``); the robot must reach the path (timed: 33 points
        along it; event: the start above it and the line's end)."""
        spec = self.spec
        if spec.timed:
            route = spec.make_path()
            points = [route(s)[0] for s in np.linspace(0.0, 1.0, 33)]
            names: tuple[str, ...] = ("path_center", "surface_z_m", "path_length_m")
        else:
            points = [spec.tool_start, spec.start_point + np.array([0.0, spec.path_length_m, 0.0])]
            names = ("path_center", "surface_z_m", "path_length_m", "start_gap_m")
        return Workpiece(
            "polish",
            spec.surface_z_m,
            spec.path_center,
            spec.friction,
            spec.contact,
            None,
            tuple(tuple(float(x) for x in p) for p in points),
            names,
        )

    def placement(self) -> dict[str, Any]:
        """The workpiece's height offset and its tilt about x through the path's start point (``tilt_pivot_m``)."""
        return {
            "surface_offset_m": self.draws.get("surface_offset_m", 0.0),
            "surface_tilt_rad": self.draws.get("surface_tilt_rad", 0.0),
            "tilt_pivot_m": self._start,
        }

    def _along(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """(coordinate along the path from its start, distance from the path in the surface plane, offset along
        the normal from the planned surface) of a point [m]."""
        sx, sy, sz = self._start
        rx, ry, rz = x - sx, y - sy, z - sz
        if self._circle:
            cx, cy = self.spec.path_center
            dx, dy = x - cx, y - cy
            radius = self.spec.circle_radius_m
            angle = (math.atan2(dy, dx) + math.pi / 2) % (2 * math.pi)  # the circle starts at −90°
            return radius * angle, abs(math.hypot(dx, dy) - radius), rz
        ux, uy, uz = self._u
        along = rx * ux + ry * uy + rz * uz
        cx, cy = rx - along * ux, ry - along * uy
        return along, math.hypot(cx, cy), rz

    def update(self, k: int, meas: Measurement) -> dict[str, Any]:
        spec = self.spec
        x, y, z = meas.tcp_m.tolist()
        along, across, normal = self._along(x, y, z)
        contact = meas.contact_steps > 0
        before = self.progress_m
        self.progress_m = along
        if spec.timed:
            px, py, pz = self._p[k]
            ex, ey, ez = x - px, y - py, z - pz
            normal = ez  # the surface normal is +z
            pos_err = math.sqrt(ex * ex + ey * ey) if spec.contact else math.sqrt(ex * ex + ey * ey + ez * ez)
            force_d = self._f[k]
            self.phase = self._phase_at[k]
            self.terminated = k >= self.steps
            scored_force = True
            r_progress = 0.0
        else:
            pos_err = across if spec.contact else math.sqrt(across * across + normal * normal)
            if self.phase == "approach" and contact:
                self.phase = "contact"
            if self.phase == "contact" and contact and along > 2e-3:
                self.phase = "task"
            scored_force = self.phase != "approach"
            force_d = spec.force_n if scored_force and spec.contact else 0.0
            moving = abs(along - before) > 1e-3 * self.control_dt
            at_end = contact and along >= spec.path_length_m - spec.end_tolerance_m and not moving
            self._settled = self._settled + 1 if at_end else 0
            self.terminated = self._settled * self.control_dt >= spec.settle_s - 1e-9
            r_progress = spec.w_progress * (along - before) / spec.path_length_m if k > 0 else 0.0
        return step_info(
            spec,
            k,
            meas.time_s,
            self.phase,
            pos_err,
            normal,
            along,
            meas.force_n,
            force_d,
            contact,
            scored_force,
            r_progress,
        )

    def score(self, infos: list[dict[str, Any]], card: dict[str, Any]) -> None:
        surface_score(self.spec, self.scored_phases, infos, card)


def surface_score(spec: Any, scored_phases: frozenset[str], infos: list[dict[str, Any]], card: dict[str, Any]) -> None:
    """A surface task's success (``card["success"]``; ``spec``: ``contact``, ``timed``, ``force_n``,
    ``force_rms_fraction``, ``pos_tolerance_m``): the episode complete and, in force mode, no contact lost, e1 max
    ≤ ``pos_tolerance_m`` and e3 RMS ≤ ``force_rms_fraction`` of the target; in position-only mode e2 max ≤
    ``pos_tolerance_m``. Event tasks also get ``impact_peak_n``: the largest force before the scored motion."""
    complete = bool(card["complete"])
    if spec.contact:
        ok = (
            card["contact_loss_s"] == 0.0
            and card["force_err_rms_n"] <= spec.force_rms_fraction * max(spec.force_n, 1e-9)
            and card["pos_err_max_m"] <= spec.pos_tolerance_m
        )
    else:
        ok = card["pos_err_free_max_m"] <= spec.pos_tolerance_m
    if not spec.timed:  # the largest force before the scored motion: the impact of finding the surface
        before = [i["force_n"] for i in infos if i["phase"] not in scored_phases]
        card["impact_peak_n"] = float(max(before)) if before else math.nan
    card["success"] = bool(complete and ok)


def surface_params(kw: dict[str, Any], rig: Rig) -> dict[str, Any]:
    """A surface task's spec fields from its kwargs (already :func:`~fpgym.tasks.base.take_kwargs`-checked), each
    value checked (a bad value is a ``ValueError`` that names its kwarg); without ``path`` a line."""
    timed = rig.schedule == "timed"
    params: dict[str, Any] = dict(
        timed=timed,
        force_n=(non_negative if timed else positive)("force_n", kw["force_n"]),
        friction=non_negative("friction", kw["friction"]),
        surface_z_m=length("surface_z_m", kw["surface_z_m"]),
        path_center=point("path_center", kw["path_center"]),
        path_length_m=length("path_length_m", kw["path_length_m"]),
        surface_offset=offset_draw("surface_offset_m", kw["surface_offset_m"]),
        surface_tilt=tilt_range(kw["surface_tilt_deg"]),
        w_pos=non_negative("w_pos", kw["w_pos"]),
        w_force=non_negative("w_force", kw["w_force"]),
        w_progress=non_negative("w_progress", kw["w_progress"]),
        force_scale_n=positive("force_scale_n", kw["force_scale_n"]),
    )
    params.update(schedule_params(kw, timed))
    if timed and "path" in kw:
        params.update(
            path=choice("path", kw["path"], ("line", "circle")),
            circle_radius_m=length("circle_radius_m", kw["circle_radius_m"]),
        )
    else:
        params["path"] = "line"
    return params


def schedule_params(kw: dict[str, Any], timed: bool) -> dict[str, Any]:
    """A surface task's schedule fields from its kwargs (:data:`TIMED_KWARGS` or :data:`EVENT_KWARGS`), each
    checked (a bad value is a ``ValueError`` naming its kwarg); an event task is always in force mode."""
    if timed:
        return dict(
            contact=flag("contact", kw["contact"]),
            duration_s=at_most("duration_s", kw["duration_s"], MAX_PLAN_S, zero=True, low=MIN_PLAN_S),
            ramp_s=at_most("ramp_s", kw["ramp_s"], MAX_PLAN_S, zero=True),
        )
    return dict(
        contact=True,
        start_gap_m=length("start_gap_m", kw["start_gap_m"]),
        approach_speed_mps=positive("approach_speed_mps", kw["approach_speed_mps"]),
        task_duration_s=at_most("task_duration_s", kw["task_duration_s"], MAX_EPISODE_S),
        max_time_s=at_most("max_time_s", kw["max_time_s"], MAX_EPISODE_S),
    )
