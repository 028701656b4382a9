"""The insertion task: a cylindrical peg into a square hole, seated at its bottom.

Timed (the PUMA): ``descend_s`` of a rest-to-rest quintic from ``start_gap_m`` above the hole's mouth down to
``insert_depth_m`` (phases ``approach`` above the mouth, ``task`` in the hole), then ``press_s`` at the bottom
with the desired axial force ramped in over ``press_ramp_s`` (phase ``press``). The desired wrench has no
moment: the wrist moment is regulated to zero. Event (the IRB140): approach the hole, whose position and tilt are
unknown, make contact, insert; the episode ends once the peg is seated and at rest for ``settle_s``.

**Success means inserted** (the same on both robots): the episode completed without divergence, and at its end
the peg is in the hole — its end within ``lateral_tolerance_m`` of the hole's axis (the clearance, at the
square hole's corner √2 × it, plus 0.5 mm for the walls' contact compliance) and its depth along the axis
within ``depth_tolerance_m`` of ``insert_depth_m``. Depth and axis are the hole's true pose (ground truth), not
the planned one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fpgym.controllers.torque_split import friction_deflected_force
from fpgym.randomization import Range, Uniform, offset_draw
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
from fpgym.tasks.paths import LinePath, quintic, smooth_ramp
from fpgym.validation import at_most, interval, length, non_negative, point, positive

INSERT_KWARGS = (
    "force_n",
    "friction",
    "surface_z_m",
    "path_center",
    "start_gap_m",
    "insert_depth_m",
    "hole_depth_m",
    "hole_clearance_m",
    "surface_offset_m",
    "w_pos",
    "w_force",
    "w_progress",
    "force_scale_n",
)
"""The insertion task's kwargs on both schedules (``path_center``: the hole's planned axis)."""
MAX_HOLE_HALF_WIDTH_M = 0.04
"""The widest hole's half width [m]: the block (``fpgym.plant.hole``: 0.1 m square) keeps walls ≥ 10 mm thick."""
TIMED_INSERT_KWARGS = ("duration_s", "ramp_s")
"""On the timed schedule: the timeline (the descent half of ``duration_s``, the press a quarter, at least three
``ramp_s``)."""
EVENT_INSERT_KWARGS = ("approach_speed_mps", "max_time_s", "hole_offset_range_m", "hole_tilt_range_deg")
"""On the event schedule: planning data, the time limit, and the hole's unknown pose drawn at every level."""

TIMED_PHASES = ("approach", "task", "press")
"""Timed phases: ``approach`` (the peg's end above the hole's mouth), ``task`` (in the hole, descending),
``press`` (at the bottom, pressing). ``task`` and ``press`` are scored."""
EVENT_PHASES = ("approach", "contact", "task")
"""Event phases, from the ground truth: ``approach`` (no contact yet), ``contact`` (touching, less than 2 mm in),
``task`` (inserting: scored)."""


@dataclass(frozen=True, kw_only=True)
class InsertSpec:
    """Parameters of an insertion task (frozen: also the description the experts plan with). The fields without a
    value come from the task's kwargs (:meth:`InsertTask.from_kwargs`; their defaults live in ``envs/*.toml``); a
    field of the other schedule is ``None``; the hole's pose draws are the event schedule's (0 on the timed one).

    Attributes:
        timed: the task plans the motion in time (:meth:`sample`); else the controller times it.
        force_n: desired axial force: the press force at the bottom (timed), the contact threshold and insertion
            force (event) [N].
        friction: peg–hole friction ζ (its compiled value).
        surface_z_m: planned height of the hole's mouth [m].
        path_center: planned (x, y) of the hole's axis [m].
        start_gap_m: start height of the peg's end above the mouth [m].
        insert_depth_m: target depth of the peg's end below the mouth [m].
        hole_depth_m: the hole's depth [m] (≥ insert_depth_m; equal: the peg is seated at the bottom).
        hole_half_width_m: half the square hole's side [m].
        peg_radius_m: the peg's radius [m] (the robot's tool).
        descend_s, press_ramp_s, press_s: timed: the timeline [s] (from the kwargs ``duration_s``: the descent
            takes half of it, the press a quarter, at least three ramps; ``ramp_s``: the press-force ramp).
        approach_speed_mps: event: average approach speed (planning data) [m/s].
        max_time_s: event: episode time limit [s].
        settle_s: event: the peg must rest seated this long to end the episode [s] (constant).
        surface_offset: draw of the mouth's height offset per level [m].
        hole_offset_range_m: the hole's (x, y) drawn uniformly in ± this at every level [m].
        hole_tilt_range_rad: (min, max) of the magnitude of the hole's tilt about y, drawn uniformly at every level
            with a random sign [rad].
        w_pos, w_force, w_progress: reward weights.
        force_scale_n: the force error that costs ``w_force`` per step [N].
        depth_tolerance_m: success: |depth − insert_depth_m| ≤ this [m] (constant).
        contact: always True (the hole is there).
        friction_speed_eps: regularisation of the friction direction [m/s] (constant).
    """

    timed: bool
    force_n: float
    friction: float
    surface_z_m: float
    path_center: tuple[float, float]
    start_gap_m: float
    insert_depth_m: float
    hole_depth_m: float
    hole_half_width_m: float
    peg_radius_m: float
    surface_offset: Range | Uniform
    w_pos: float
    w_force: float
    w_progress: float
    force_scale_n: float
    hole_offset_range_m: float = 0.0
    hole_tilt_range_rad: tuple[float, float] = (0.0, 0.0)
    descend_s: float | None = None
    press_ramp_s: float | None = None
    press_s: float | None = None
    approach_speed_mps: float | None = None
    max_time_s: float | None = None
    settle_s: float = 0.3
    depth_tolerance_m: float = 1e-3
    contact: bool = True
    friction_speed_eps: float = 1e-3

    def __post_init__(self) -> None:
        if self.hole_half_width_m <= self.peg_radius_m:
            raise ValueError(
                f"hole_half_width_m ({self.hole_half_width_m}) must exceed the peg's radius "
                f"({self.peg_radius_m}): no clearance"
            )
        if self.insert_depth_m > self.hole_depth_m + 1e-12:
            raise ValueError(
                f"insert_depth_m ({self.insert_depth_m}) must not exceed hole_depth_m ({self.hole_depth_m})"
            )

    @property
    def clearance_m(self) -> float:
        """Radial clearance of the peg in the hole (per side) [m]."""
        return self.hole_half_width_m - self.peg_radius_m

    @property
    def lateral_tolerance_m(self) -> float:
        """Success: the peg's end within this of the hole's axis [m] (module docstring)."""
        return math.sqrt(2.0) * self.clearance_m + 5e-4

    @property
    def phases(self) -> tuple[str, ...]:
        """The phase names (timed or event)."""
        return TIMED_PHASES if self.timed else EVENT_PHASES

    @property
    def total_s(self) -> float:
        """Timed: the episode's length [s]."""
        return self.descend_s + self.press_s

    @property
    def start_point(self) -> np.ndarray:
        """The planned centre of the hole's mouth [m]."""
        cx, cy = self.path_center
        return np.array([cx, cy, self.surface_z_m])

    @property
    def tool_start(self) -> np.ndarray:
        """Where the peg's end starts: ``start_gap_m`` above the planned mouth [m]."""
        return self.start_point + np.array([0.0, 0.0, self.start_gap_m])

    def make_path(self) -> LinePath:
        """The planned path of the peg's end: from its start down the planned axis to the target depth."""
        end = self.start_point - np.array([0.0, 0.0, self.insert_depth_m])
        return LinePath(tuple(self.tool_start.tolist()), tuple(end.tolist()))

    def with_truth(self, draws: dict[str, float]) -> InsertSpec:
        """The spec planned at the episode's true mouth height (what a privileged timed controller plans with)."""
        return replace(self, surface_z_m=self.surface_z_m + draws.get("surface_offset_m", 0.0))

    def desired_wrench(self, force_n: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Timed: the force the peg must exert, down the planned axis [N] (:func:`~fpgym.tasks.base.flat_wrench`)."""
        return flat_wrench(force_n, self.friction, vel, self.friction_speed_eps)

    def force_direction(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Timed: the force per newton the torque-split expert plans with
        (:func:`fpgym.controllers.torque_split.friction_deflected_force`)."""
        return friction_deflected_force(1.0, self.friction, vel, self.friction_speed_eps)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
        """Timed: ``(p, v, a, F_d, phase)`` of the plan at time t."""
        cx, cy = self.path_center
        travel = self.start_gap_m + self.insert_depth_m
        s, ds, dds = quintic(t / self.descend_s)
        z = self.surface_z_m + self.start_gap_m - travel * s
        pos = np.array([cx, cy, z])
        vel = np.array([0.0, 0.0, -travel * ds / self.descend_s])
        acc = np.array([0.0, 0.0, -travel * dds / self.descend_s**2])
        if t < self.descend_s:
            return pos, vel, acc, 0.0, 0 if z > self.surface_z_m else 1
        return pos, vel, acc, self.force_n * smooth_ramp(t - self.descend_s, self.press_ramp_s), 2


class InsertTask(Task):
    """Insertion (see the module docstring). ``info`` adds ``insert_depth_m`` (depth of the peg's end along the
    hole's true axis below its true mouth) and ``lateral_offset_m`` (its distance from that axis), which is also
    ``pos_err_m``; ``normal_offset_m`` is the axial offset from the plan (timed) or from the target depth
    (event). The scorecard adds the final ``insert_depth_m`` and ``lateral_offset_m``.

    Args:
        spec: the parameters.
    """

    name = "insert"
    tool = "peg"
    mode = "insertion"
    scorecard_fields = ("insert_depth_m", "lateral_offset_m")

    @classmethod
    def kwarg_names(cls, schedule: str) -> tuple[str, ...]:
        return INSERT_KWARGS + (TIMED_INSERT_KWARGS if schedule == "timed" else EVENT_INSERT_KWARGS)

    @classmethod
    def from_kwargs(cls, kwargs: dict[str, Any], rig: Rig) -> InsertTask:
        """The task from exactly its kwargs (:meth:`kwarg_names`); a bad value is a ``ValueError`` naming it.

        Arguments (every one a ``gym.make`` kwarg; defaults: ``envs/*Insert-v0.toml``, ``envs/robots/*.toml``):
            force_n: the press force at the bottom (timed) / the contact threshold and insertion force (event) [N].
            friction: peg–hole dry friction ζ.
            surface_z_m: planned height of the hole's mouth [m]; path_center: planned (x, y) of its axis [m].
            start_gap_m: the peg's end starts this far above the mouth [m].
            insert_depth_m, hole_depth_m: the target depth of the peg's end and the hole's depth [m] (target ≤ hole).
            hole_clearance_m: radial clearance of the peg per side [m], > 0 (the hole's half width is the robot's
                peg radius plus it).
            surface_offset_m: the mouth's unknown height offset [m] (as polishing's: a pair or a train/test table).
            w_pos, w_force, w_progress: reward weights; force_scale_n: the force error costing ``w_force`` [N].
            duration_s, ramp_s: timed: the descent takes half of ``duration_s``, the press a quarter (at least
                three ramps); ``ramp_s`` ramps the press force in [s].
            approach_speed_mps: event: average approach speed (planning data) [m/s]; max_time_s: event: the
                episode's time limit [s].
            hole_offset_range_m, hole_tilt_range_deg: event: the hole's pose drawn per episode at every level: its
                (x, y) offset uniformly in ± ``hole_offset_range_m``, the magnitude of its tilt about y uniformly in
                (min, max) ``hole_tilt_range_deg`` with a random sign.
        """
        kw = take_kwargs(f"task {cls.name!r}", kwargs, cls.kwarg_names(rig.schedule))
        timed = rig.schedule == "timed"
        params: dict[str, Any] = dict(
            timed=timed,
            force_n=positive("force_n", kw["force_n"]),
            friction=non_negative("friction", kw["friction"]),
            surface_z_m=length("surface_z_m", kw["surface_z_m"]),
            path_center=point("path_center", kw["path_center"]),
            start_gap_m=length("start_gap_m", kw["start_gap_m"]),
            insert_depth_m=length("insert_depth_m", kw["insert_depth_m"]),
            hole_depth_m=length("hole_depth_m", kw["hole_depth_m"]),
            hole_half_width_m=rig.tool_radius_m
            + at_most("hole_clearance_m", kw["hole_clearance_m"], MAX_HOLE_HALF_WIDTH_M - rig.tool_radius_m),
            peg_radius_m=rig.tool_radius_m,
            surface_offset=offset_draw("surface_offset_m", kw["surface_offset_m"]),
            w_pos=non_negative("w_pos", kw["w_pos"]),
            w_force=non_negative("w_force", kw["w_force"]),
            w_progress=non_negative("w_progress", kw["w_progress"]),
            force_scale_n=positive("force_scale_n", kw["force_scale_n"]),
        )
        if timed:
            duration_s = at_most("duration_s", kw["duration_s"], MAX_PLAN_S, zero=True, low=MIN_PLAN_S)
            ramp_s = at_most("ramp_s", kw["ramp_s"], MAX_PLAN_S, zero=True)
            params.update(descend_s=duration_s / 2, press_ramp_s=ramp_s, press_s=max(3 * ramp_s, duration_s / 4))
        else:
            params.update(
                approach_speed_mps=positive("approach_speed_mps", kw["approach_speed_mps"]),
                max_time_s=at_most("max_time_s", kw["max_time_s"], MAX_EPISODE_S),
                hole_offset_range_m=length("hole_offset_range_m", kw["hole_offset_range_m"], zero=True),
                hole_tilt_range_rad=tuple(
                    float(np.radians(a)) for a in interval("hole_tilt_range_deg", kw["hole_tilt_range_deg"])
                ),
            )
        try:
            spec = InsertSpec(**params)
        except ValueError as exc:
            raise ValueError(str(exc).replace("hole_half_width_m", "hole_clearance_m")) from None
        return cls(spec, rig)

    def __init__(self, spec: InsertSpec, rig: Rig) -> None:
        super().__init__(spec, rig)
        self.phases = spec.phases
        self.scored_phases = frozenset({"task", "press"} if spec.timed else {"task"})
        if spec.timed:  # the plan at the instants the interface measures the TCP and the force, per control step
            self.steps, tcp, self._f, phases = self.timed_plan()
            self._z = [p[2] for p in tcp]
            self._phase_at = list(phases)
        self._reset_episode()

    def _reset_episode(self) -> None:
        self.terminated = False
        self.phase = self.phases[0]
        self.depth_m = -self.spec.start_gap_m
        self._settled = 0
        self.tool_force = np.zeros(3)

    def reset(self, rng: np.random.Generator, level: str) -> dict[str, float]:
        """Draws the mouth's height offset, then (where the ranges are not zero) the hole's (x, y) offset and its
        tilt about y."""
        self._reset_episode()
        spec = self.spec
        draws = {"surface_offset_m": spec.surface_offset.draw(level, rng)}
        low, high = spec.hole_tilt_range_rad
        if spec.hole_offset_range_m > 0 or high > 0:
            r = spec.hole_offset_range_m
            dx, dy = rng.uniform(-r, r, 2)
            tilt = rng.uniform(low, high) * (1.0 if rng.uniform() < 0.5 else -1.0)
            draws.update(hole_offset_x_m=float(dx), hole_offset_y_m=float(dy), hole_tilt_deg=math.degrees(tilt))
        self.draws = draws
        return dict(draws)

    def workpiece(self) -> Workpiece:
        """A square hole at the planned axis (scene ``insert``); the robot must reach the start above it and the
        bottom of the hole."""
        spec = self.spec
        bottom = spec.start_point - np.array([0.0, 0.0, spec.hole_depth_m])
        points = (spec.tool_start, bottom)
        return Workpiece(
            "insert",
            spec.surface_z_m,
            spec.path_center,
            spec.friction,
            True,
            (spec.hole_half_width_m, spec.hole_depth_m),
            tuple(tuple(float(x) for x in p) for p in points),
            ("path_center", "surface_z_m", "start_gap_m", "hole_depth_m"),
        )

    def placement(self) -> dict[str, Any]:
        d = self.draws
        return {
            "surface_offset_m": d.get("surface_offset_m", 0.0),
            "offset_m": (d.get("hole_offset_x_m", 0.0), d.get("hole_offset_y_m", 0.0), d.get("surface_offset_m", 0.0)),
            "tilt_y_rad": math.radians(d.get("hole_tilt_deg", 0.0)),
        }

    def update(self, k: int, meas: Measurement) -> dict[str, Any]:
        spec = self.spec
        rel = meas.tcp_m - meas.workpiece_top_m
        axis = meas.workpiece_axis
        depth = -float(rel @ axis)
        lateral = float(np.linalg.norm(rel + depth * axis))
        contact = meas.contact_steps > 0
        before = self.depth_m
        self.depth_m = depth
        if spec.timed:
            axial = float(meas.tcp_m[2]) - self._z[k]  # from the planned position (the plan runs along −z)
            force_d = self._f[k]
            self.phase = self._phase_at[k]
            self.terminated = k >= self.steps
            scored_force = True
        else:
            axial = spec.insert_depth_m - depth  # > 0: not yet as deep as the target
            if self.phase == "approach" and contact:
                self.phase = "contact"
            if self.phase == "contact" and depth > 2e-3:
                self.phase = "task"
            scored_force = self.phase != "approach"
            force_d = spec.force_n if scored_force else 0.0
            moving = abs(depth - before) > 1e-3 * self.control_dt
            seated = depth >= spec.insert_depth_m - spec.depth_tolerance_m and not moving
            self._settled = self._settled + 1 if seated else 0
            self.terminated = self._settled * self.control_dt >= spec.settle_s - 1e-9
        r_progress = spec.w_progress * (depth - before) / spec.insert_depth_m if k > 0 else 0.0
        return step_info(
            spec,
            k,
            meas.time_s,
            self.phase,
            lateral,
            axial,
            depth,
            meas.force_n,
            force_d,
            contact,
            scored_force,
            r_progress,
            insert_depth_m=depth,
            lateral_offset_m=lateral,
        )

    def inserted(self, depth_m: float, lateral_m: float) -> bool:
        """The peg is in the hole at the target depth (module docstring)."""
        spec = self.spec
        return abs(depth_m - spec.insert_depth_m) <= spec.depth_tolerance_m and lateral_m <= spec.lateral_tolerance_m

    def score(self, infos: list[dict[str, Any]], card: dict[str, Any]) -> None:
        last = infos[-1]
        card["insert_depth_m"] = float(last["insert_depth_m"])
        card["lateral_offset_m"] = float(last["lateral_offset_m"])
        if not self.spec.timed:
            before = [i["force_n"] for i in infos if i["phase"] not in self.scored_phases]
            card["impact_peak_n"] = float(max(before)) if before else math.nan
        card["success"] = bool(card["complete"] and self.inserted(card["insert_depth_m"], card["lateral_offset_m"]))
