"""Polishing along a curved surface: a path over the crown of a convex cylinder whose radius the controllers do
not know.

The workpiece is a cylinder section with its axis along x; the path runs along +y over its crown, symmetric about
it, so the surface normal turns along the path (by ± ``path_length_m / (2·radius_m)``). The plan assumes the
nominal radius ``radius_m``; the true one is drawn per episode (``true_radius_m``: the nominal at ``"none"``, a
training range, test ranges disjoint from it). The workpiece's fixture seats it against the tool at the path's
planned start: whatever its radius, the tool's tip touches it there (the PUMA starts at rest on it, as on the
flat workpiece), and a cylinder of another radius has its crown higher (smaller radius) or lower (larger) than
planned — up to the sag difference ``L²/8 · |1/R − 1/R'|`` at the crown. The drawn height offset
(``surface_offset_m``) comes on top, as on the flat polishing task (:mod:`fpgym.tasks.polish`).

The plan (for the nominal radius) is the tool's TCP — the lowest point of its spherical tip, the tool pointing
down — along the arc the tip's centre makes at ``radius_m + tool radius`` from the axis: timed (the PUMA), out
and back with quintic timing after a force ramp-in at rest; event (the IRB140), the displacement along that arc
from where the controller finds the surface (:meth:`CurvedSpec.feed`). The desired force is along the planned
inward normal, plus the friction term along the motion ([FZ] eq. (24) with the normal turned).

Errors are measured in the true surface's frame (``docs/curved.md``): the normal force is the tool's force along
the TRUE normal at the contact (the radial direction from the true axis through the tip's centre), ``pos_err_m``
is e1 — the error within the surface (timed: the component of the TCP's offset from the planned point that is
tangential to the true surface; event: the distance from the path across it, along x) — ``normal_offset_m`` the
offset of the tip from the PLANNED surface along the true normal, and ``progress_m`` the arc length along the true
surface from the path's start. The reward terms and the success rule are the polishing task's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np

from fpgym.randomization import Range, Uniform, offset_draw, parse_draw
from fpgym.tasks.base import (
    Measurement,
    Rig,
    Task,
    Workpiece,
    WorkpieceShape,
    step_info,
    take_kwargs,
)
from fpgym.tasks.paths import out_and_back, smooth_ramp
from fpgym.tasks.polish import (
    EVENT_KWARGS,
    TIMED_KWARGS,
    SurfaceSpec,
    schedule_params,
    surface_score,
)
from fpgym.validation import length, non_negative, point, positive

CURVED_KWARGS = (
    "force_n",
    "friction",
    "surface_z_m",
    "path_center",
    "path_length_m",
    "radius_m",
    "true_radius_m",
    "surface_offset_m",
    "w_pos",
    "w_force",
    "w_progress",
    "force_scale_n",
)
"""The curved task's kwargs on both schedules (then the polishing task's timed or event ones)."""
MAX_HALF_ANGLE_RAD = math.pi / 6
"""The largest turn of the normal from the crown to the path's ends [rad] (ours: the tool points down; at 30° its
tip touches the surface a tip radius × sin 30° beside its lowest point)."""


def seated(radius_m: float, true_radius_m: float, tool_radius_m: float, half_angle_rad: float) -> tuple[float, float]:
    """How a cylinder of ``true_radius_m`` sits when its fixture seats it against the tool's tip at the path's
    planned start (the tip's centre at ``radius_m + tool_radius_m`` from the planned axis, ``half_angle_rad`` before
    the crown), its axis below the planned one's.

    Returns:
        ``(rise, half_angle)``: its crown's height above the planned crown [m] and the angle from its crown at
        which the tip's centre lies at the path's planned ends [rad].
    """
    rho, rho_true = radius_m + tool_radius_m, true_radius_m + tool_radius_m
    y = rho * math.sin(half_angle_rad)  # the tip centre's distance from the crown's plane at the start
    half = math.asin(y / rho_true)
    axis_rise = rho * math.cos(half_angle_rad) - rho_true * math.cos(half)
    return axis_rise + true_radius_m - radius_m, half


def radius_draw(name: str, value: Any, nominal_m: float) -> Range | Uniform:
    """The draw of the true radius [m] from its kwarg (:func:`fpgym.randomization.parse_draw`: a pair drawn at
    every level, or a table of levels — ``train`` and ``test``, or ``train``, ``ood-near`` and ``ood-far`` — with
    ``nominal_m`` at ``"none"``; every radius > 0).

    Raises:
        ValueError: naming ``name``, for another shape, a radius ≤ 0 or overlapping intervals.
    """
    return parse_draw(name, value, nominal_m, positive=True)


def _lows(draw: Range | Uniform) -> float:
    """The smallest value a draw can take."""
    if isinstance(draw, Uniform):
        return draw.low
    return min(draw.nominal, draw.train[0], *(a for intervals in draw.ood.values() for a, _ in intervals))


@dataclass(frozen=True)
class ArcPath:
    """The TCP's path over a cylinder's crown: the tool pointing down, its tip's centre on the arc of radius
    ``rho_m`` about the axis through ``axis`` (along x) from ``−half_angle_rad`` to ``+half_angle_rad`` from the
    crown (s = 0 → 1), the TCP ``tool_radius_m`` below it (world [m])."""

    axis: tuple[float, float, float]
    rho_m: float
    half_angle_rad: float
    tool_radius_m: float

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * self.half_angle_rad
        th = self.half_angle_rad * (2.0 * s - 1.0)
        c, sn, rho = math.cos(th), math.sin(th), self.rho_m
        ax, ay, az = self.axis
        p = np.array([ax, ay + rho * sn, az + rho * c - self.tool_radius_m])
        return p, rho * w * np.array([0.0, c, -sn]), -rho * w * w * np.array([0.0, sn, c])

    @property
    def length_m(self) -> float:
        """The TCP's arc length [m]."""
        return 2.0 * self.half_angle_rad * self.rho_m


@dataclass(frozen=True, kw_only=True)
class CurvedSpec(SurfaceSpec):
    """Parameters of the curved polishing task: a surface task's (:class:`~fpgym.tasks.polish.SurfaceSpec`:
    ``surface_z_m`` is the planned crown's height, ``path_center`` the crown's point at the path's middle — the
    axis runs along x under it —, ``path_length_m`` the arc length on the planned surface) and the cylinder's (the
    task's kwargs, :meth:`CurvedTask.from_kwargs`, and the tool's radius).

    Attributes:
        radius_m: the radius the plan assumes [m] (a privileged controller's spec holds the true one).
        tool_radius_m: the tool tip's radius [m] (the TCP is its lowest point).
        true_radius: the draw of the cylinder's real radius per level [m].
        half_length_m: the cylinder's half length along its axis [m] (constant; the path is on its mid-plane).
    """

    radius_m: float
    tool_radius_m: float
    true_radius: Range | Uniform
    half_length_m: float = 0.1

    @property
    def half_angle_rad(self) -> float:
        """The normal's turn from the crown to either end of the path [rad]."""
        return self.path_length_m / (2.0 * self.radius_m)

    @property
    def axis_point(self) -> np.ndarray:
        """The planned axis's point under the path's middle (world [m])."""
        cx, cy = self.path_center
        return np.array([cx, cy, self.surface_z_m - self.radius_m])

    @cached_property
    def _path(self) -> ArcPath:
        return self.make_path()

    def make_path(self) -> ArcPath:
        """The TCP's planned path (:class:`ArcPath`: s = 0 → 1 from the start over the crown to the end)."""
        return ArcPath(
            tuple(float(x) for x in self.axis_point),
            self.radius_m + self.tool_radius_m,
            self.half_angle_rad,
            self.tool_radius_m,
        )

    @property
    def start_point(self) -> np.ndarray:
        """The TCP where the path starts (its tip touching the planned surface there) [m]."""
        return self._path(0.0)[0]

    @property
    def end_point(self) -> np.ndarray:
        """The TCP where the path ends [m]."""
        return self._path(1.0)[0]

    @property
    def tool_start(self) -> np.ndarray:
        """Event: where the tool's tip starts, ``start_gap_m`` above the path's start [m]."""
        return self.start_point + np.array([0.0, 0.0, self.start_gap_m])

    def normal(self, pos: np.ndarray) -> np.ndarray:
        """The planned surface's outward normal under a TCP position ``pos`` (radial from the planned axis through
        the tip's centre) [-]."""
        a = self.axis_point
        u = np.array([0.0, pos[1] - a[1], pos[2] + self.tool_radius_m - a[2]])
        return u / math.sqrt(float(u @ u))

    def planned_speeds_mps(self, samples: int = 4001) -> np.ndarray:
        """The TCP's planned speed at ``samples`` instants evenly spread over the scored motion (timed: the out and
        back strokes; event: the thesis' cubic timing law over ``task_duration_s``) [m/s]."""
        if self.timed:
            t = np.linspace(self.ramp_s, self.total_s, samples)
            return np.array([float(np.linalg.norm(self.sample(float(tk))[1])) for tk in t])
        tau = np.linspace(0.0, 1.0, samples)
        return 6.0 * self.path_length_m / self.task_duration_s * tau * (1.0 - tau)  # ṡ of eqs. (18)–(20)

    @property
    def slowest_planned_speed_mps(self) -> float:
        """The speed the plan exceeds over 90 % of its scored motion (its 10th percentile) [m/s]."""
        return float(np.percentile(self.planned_speeds_mps(), 10.0))

    def with_truth(self, draws: dict[str, float]) -> CurvedSpec:
        """The spec planned on the episode's true surface (what a privileged controller plans with): its true
        radius, its crown where the fixture seats it (:func:`seated`) raised by the drawn offset, and the path
        between the same ends (its arc length on the true surface)."""
        true_r = draws.get("true_radius_m", self.radius_m)
        rise, half = seated(self.radius_m, true_r, self.tool_radius_m, self.half_angle_rad)
        return replace(
            self,
            radius_m=true_r,
            path_length_m=2.0 * half * true_r,
            surface_z_m=self.surface_z_m + rise + draws.get("surface_offset_m", 0.0),
        )

    def feed(self, s_m: float) -> np.ndarray:
        """Event: the TCP's planned displacement from where it found the surface after ``s_m`` along the arc
        (its arc length on the planned surface) [m]."""
        return self._path(s_m / self.path_length_m)[0] - self._path(0.0)[0]

    def feed_tangent(self, s_m: float) -> np.ndarray:
        """Event: d :meth:`feed` / ds at ``s_m`` (the feed direction; ``(radius + tool radius) / radius`` long) [-]."""
        return self._path(s_m / self.path_length_m)[1] / self.path_length_m

    def desired_wrench(self, force_n: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Timed: the force the tool must exert on the planned surface at ``pos`` moving at ``vel`` [N]: ``F`` along
        the inward normal plus ``ζ F v/√(|v|²+ε²)`` ([FZ] eq. (24), the normal turned with the surface)."""
        eps = self.friction_speed_eps
        v = np.asarray(vel, dtype=float)
        return -force_n * self.normal(pos) + self.friction * force_n * v / math.sqrt(float(v @ v) + eps * eps)

    def force_direction(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Timed: :meth:`desired_wrench` per newton of normal force (what the torque-split expert plans its joint
        torques and its force estimate with)."""
        return self.desired_wrench(1.0, pos, vel)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
        """Timed: ``(p, v, a, F_d, phase)`` of the plan at time t — out and back along the arc after the ramp
        (quintic timing), the desired force ramped in from 0 at rest."""
        s, ds, dds, stroke = out_and_back(t, self.ramp_s, self.duration_s / 2)
        pos, dp, ddp = self._path(s)
        force = self.force_n * smooth_ramp(t, self.ramp_s) if self.contact else 0.0
        return pos, dp * ds, dp * dds + ddp * ds * ds, force, stroke


class CurvedTask(Task):
    """Polishing along a curved surface (see the module docstring). Success, as polishing: the episode completed
    without divergence; in force mode no contact lost while scored, e1 ≤ ``pos_tolerance_m`` and the force-error
    RMS ≤ ``force_rms_fraction`` of the target; in position-only mode e2 ≤ ``pos_tolerance_m``.

    Args:
        spec: the parameters.
    """

    name = "curved"

    @classmethod
    def kwarg_names(cls, schedule: str) -> tuple[str, ...]:
        """:data:`CURVED_KWARGS` and the polishing task's schedule kwargs (:data:`~fpgym.tasks.polish.TIMED_KWARGS`,
        :data:`~fpgym.tasks.polish.EVENT_KWARGS`)."""
        return CURVED_KWARGS + (TIMED_KWARGS if schedule == "timed" else EVENT_KWARGS)

    @classmethod
    def from_kwargs(cls, kwargs: dict[str, Any], rig: Rig) -> CurvedTask:
        """The task from exactly its kwargs (a bad value is a ``ValueError`` naming its kwarg).

        Arguments (defaults: ``envs/*Curved-v0.toml``, ``envs/robots/*.toml``): ``force_n``, ``friction``,
        ``path_center``, ``w_pos``, ``w_force``, ``w_progress``, ``force_scale_n``, ``surface_offset_m`` and the
        schedule's —
        timed ``duration_s``, ``ramp_s``, ``contact``; event ``start_gap_m``, ``approach_speed_mps``,
        ``task_duration_s``, ``max_time_s`` — as the polishing task's; ``surface_z_m`` the planned crown's
        height [m]; ``path_length_m`` the path's arc length [m]; ``radius_m`` the planned radius [m] (the path may
        turn the normal by at most :data:`MAX_HALF_ANGLE_RAD` either way); ``true_radius_m`` the true radius's draw
        (:func:`radius_draw`; every
        radius it can draw must reach under the path's ends).
        """
        kw = take_kwargs(f"task {cls.name!r}", kwargs, cls.kwarg_names(rig.schedule))
        timed = rig.schedule == "timed"
        radius = length("radius_m", kw["radius_m"])
        path_m = length("path_length_m", kw["path_length_m"])
        turn = path_m / (2.0 * radius)  # the normal's turn from the crown to either end [rad]
        if turn > MAX_HALF_ANGLE_RAD:
            raise ValueError(
                f"path_length_m ({path_m}) turns the normal by {math.degrees(turn):.1f}° on radius_m "
                f"{radius} [m]; at most {math.degrees(MAX_HALF_ANGLE_RAD):.0f}° either way"
            )
        true_radius = radius_draw("true_radius_m", kw["true_radius_m"], radius)
        reach = (radius + rig.tool_radius_m) * math.sin(turn)  # the tip's distance from the crown's plane at the ends
        if _lows(true_radius) <= reach:
            raise ValueError(
                f"true_radius_m must stay above {reach:.4g} m (the path's ends must lie over the "
                f"cylinder), got {kw['true_radius_m']!r}"
            )
        params: dict[str, Any] = dict(
            timed=timed,
            force_n=(non_negative if timed else positive)("force_n", kw["force_n"]),
            friction=non_negative("friction", kw["friction"]),
            surface_z_m=length("surface_z_m", kw["surface_z_m"]),
            path_center=point("path_center", kw["path_center"]),
            path_length_m=path_m,
            radius_m=radius,
            tool_radius_m=float(rig.tool_radius_m),
            true_radius=true_radius,
            surface_offset=offset_draw("surface_offset_m", kw["surface_offset_m"]),
            w_pos=non_negative("w_pos", kw["w_pos"]),
            w_force=non_negative("w_force", kw["w_force"]),
            w_progress=non_negative("w_progress", kw["w_progress"]),
            force_scale_n=positive("force_scale_n", kw["force_scale_n"]),
        )
        params.update(schedule_params(kw, timed))
        return cls(CurvedSpec(**params), rig)

    def __init__(self, spec: CurvedSpec, rig: Rig) -> None:
        super().__init__(spec, rig)
        self.phases = spec.phases
        self.scored_phases = frozenset({"out", "back"} if spec.timed else {"task"})
        if spec.timed:  # the plan at the instants the interface measures the TCP and the force, per control step
            self.steps, self._p, self._f, phases = self.timed_plan()
            self._phase_at = list(phases)
        self._axis_planned = spec.axis_point.tolist()
        self._reset_episode()
        self._seat(spec.radius_m)

    # ------------------------------------------------------------------ episode
    def _reset_episode(self) -> None:
        self.terminated = False
        self.phase = self.phases[0]
        self.progress_m = 0.0
        self._settled = 0
        self.tool_force = np.zeros(3)

    def _seat(self, true_radius_m: float) -> None:
        """The episode's true cylinder: its radius, its crown's rise (:func:`seated`), the path's ends on it."""
        spec = self.spec
        self._radius = float(true_radius_m)
        self._rise, self._half = seated(spec.radius_m, self._radius, spec.tool_radius_m, spec.half_angle_rad)
        self._length = 2.0 * self._half * self._radius  # the path's arc length on the true surface [m]

    def reset(self, rng: np.random.Generator, level: str) -> dict[str, float]:
        """Draws the cylinder's real radius (``spec.true_radius``) and height offset (``spec.surface_offset``)."""
        self._reset_episode()
        self.draws = {
            "true_radius_m": self.spec.true_radius.draw(level, rng),
            "surface_offset_m": self.spec.surface_offset.draw(level, rng),
        }
        self._seat(self.draws["true_radius_m"])
        return dict(self.draws)

    def shape(self) -> WorkpieceShape:
        """The true cylinder in the workpiece body (whose origin is the planned crown): its radius, its axis and
        crown (the ``workpiece_top`` site) raised by the seat's rise."""
        rise = self._rise
        return WorkpieceShape(
            (self._radius, self.spec.half_length_m, 0.0), (0.0, 0.0, rise - self._radius), (0.0, 0.0, rise)
        )

    def workpiece(self) -> Workpiece:
        """A cylinder section under the path (scene ``curved``; placeholders ``crown_pos``, ``axis_pos``,
        ``cylinder_size``); the robot must reach the path (timed: 33 points along it; event: the start above it and
        the path's end)."""
        spec = self.spec
        names: tuple[str, ...] = ("path_center", "surface_z_m", "path_length_m", "radius_m")
        if spec.timed:
            route = spec.make_path()
            points = [route(s)[0] for s in np.linspace(0.0, 1.0, 33)]
        else:
            points = [spec.tool_start, spec.end_point]
            names += ("start_gap_m",)
        cx, cy = spec.path_center
        holes = (
            ("crown_pos", f"{cx:.17g} {cy:.17g} {spec.surface_z_m:.17g}"),
            ("axis_pos", f"0 0 {-spec.radius_m:.17g}"),
            ("cylinder_size", f"{spec.radius_m:.17g} {spec.half_length_m:.17g}"),
        )
        return Workpiece(
            "curved",
            spec.surface_z_m,
            spec.path_center,
            spec.friction,
            spec.contact,
            None,
            tuple(tuple(float(x) for x in p) for p in points),
            names,
            holes,
        )

    def placement(self) -> dict[str, Any]:
        """The workpiece's height offset (it is not tilted)."""
        return {"surface_offset_m": self.draws.get("surface_offset_m", 0.0)}

    def update(self, k: int, meas: Measurement) -> dict[str, Any]:
        spec = self.spec
        r, radius = spec.tool_radius_m, self._radius
        x, y, z = meas.tcp_m.tolist()
        cz = z + r  # the tip's centre (the tool points down)
        top, axis = meas.workpiece_top_m.tolist(), meas.workpiece_axis.tolist()
        ay, az = axis[1], axis[2]  # the true crown's normal (the cylinder's axis is along x)
        wy, wz = y - (top[1] - radius * ay), cz - (top[2] - radius * az)  # from the true axis
        rho = math.hypot(wy, wz)
        ny, nz = wy / rho, wz / rho  # the true outward normal at the contact
        lateral = (wy * az - wz * ay) / (radius + r)  # sine of the angle from the crown of the point beneath the tip
        along = radius * (math.asin(min(1.0, max(-1.0, lateral))) + self._half)  # arc length from the path's start
        _, py0, pz0 = self._axis_planned
        vy, vz = y - py0, cz - pz0  # from the planned axis
        vn = vy * ny + vz * nz
        disc = vn * vn - (vy * vy + vz * vz) + (spec.radius_m + r) ** 2
        normal = vn - math.sqrt(disc) if disc >= 0.0 else math.hypot(vy, vz) - spec.radius_m - r  # from the plan
        contact = meas.contact_steps > 0
        before = self.progress_m
        self.progress_m = along
        if spec.timed:
            px, py, pz = self._p[k]
            ex, ey, ez = x - px, y - py, z - pz
            e_n = ey * ny + ez * nz
            square = ex * ex + ey * ey + ez * ez
            pos_err = math.sqrt(max(square - e_n * e_n, 0.0)) if spec.contact else math.sqrt(square)
            force_d = self._f[k]
            self.phase = self._phase_at[k]
            self.terminated = k >= self.steps
            scored_force = True
            r_progress = 0.0
        else:
            pos_err = abs(x - spec.path_center[0])  # across the path, along the cylinder's axis
            if self.phase == "approach" and contact:
                self.phase = "contact"
            if self.phase == "contact" and contact and along > 2e-3:
                self.phase = "task"
            scored_force = self.phase != "approach"
            force_d = spec.force_n if scored_force else 0.0
            moving = abs(along - before) > 1e-3 * self.control_dt
            at_end = contact and along >= self._length - spec.end_tolerance_m and not moving
            self._settled = self._settled + 1 if at_end else 0
            self.terminated = self._settled * self.control_dt >= spec.settle_s - 1e-9
            r_progress = spec.w_progress * (along - before) / spec.path_length_m if k > 0 else 0.0
        fx, fy, fz = meas.force.tolist()
        force = -(fy * ny + fz * nz)  # along the true inward normal
        return step_info(
            spec, k, meas.time_s, self.phase, pos_err, normal, along, force, force_d, contact, scored_force, r_progress
        )

    def score(self, infos: list[dict[str, Any]], card: dict[str, Any]) -> None:
        surface_score(self.spec, self.scored_phases, infos, card)
