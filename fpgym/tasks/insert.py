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
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fpgym.randomization import Range, Uniform
from fpgym.tasks.base import MM, Measurement, Task
from fpgym.tasks.paths import LinePath, quintic, smooth_ramp

TIMED_PHASES = ("approach", "task", "press")
"""Timed phases: ``approach`` (the peg's end above the hole's mouth), ``task`` (in the hole, descending),
``press`` (at the bottom, pressing). ``task`` and ``press`` are scored."""
EVENT_PHASES = ("approach", "contact", "task")
"""Event phases, from the ground truth: ``approach`` (no contact yet), ``contact`` (touching, less than 2 mm in),
``task`` (inserting: scored)."""


@dataclass(frozen=True)
class InsertSpec:
    """Parameters of an insertion task (frozen: also the description the experts plan with).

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
        descend_s, press_ramp_s, press_s: timed: the timeline [s].
        approach_speed_mps: event: average approach speed (planning data) [m/s].
        max_time_s: event: episode time limit [s].
        settle_s: event: the peg must rest seated this long to end the episode [s].
        surface_offset: draw of the mouth's height offset per level [m].
        hole_offset_range_m: the hole's (x, y) drawn uniformly in ± this at every level [m].
        hole_tilt_range_rad: (min, max) of the magnitude of the hole's tilt about y, drawn uniformly at every level
            with a random sign [rad].
        w_pos, w_force, w_progress: reward weights.
        force_scale_n: the force error that costs ``w_force`` per step [N].
        depth_tolerance_m: success: |depth − insert_depth_m| ≤ this [m].
        contact: always True (the hole is there).
        friction_speed_eps: regularisation of the friction direction [m/s].
    """

    timed: bool = True
    force_n: float = 30.0
    friction: float = 0.12
    surface_z_m: float = 0.3
    path_center: tuple[float, float] = (0.65, 0.0)
    start_gap_m: float = 0.015
    insert_depth_m: float = 0.03
    hole_depth_m: float = 0.03
    hole_half_width_m: float = 0.0105
    peg_radius_m: float = 0.01
    descend_s: float = 3.0
    press_ramp_s: float = 0.5
    press_s: float = 1.5
    approach_speed_mps: float = 0.015
    max_time_s: float = 20.0
    settle_s: float = 0.3
    surface_offset: Range | Uniform = field(default_factory=lambda: Uniform(0.0, 0.0))
    hole_offset_range_m: float = 0.0
    hole_tilt_range_rad: tuple[float, float] = (0.0, 0.0)
    w_pos: float = 1.0
    w_force: float = 1.0
    w_progress: float = 1.0
    force_scale_n: float = 10.0
    depth_tolerance_m: float = 1e-3
    contact: bool = True
    friction_speed_eps: float = 1e-3

    def __post_init__(self) -> None:
        if self.hole_half_width_m <= self.peg_radius_m:
            raise ValueError(f"hole_half_width_m ({self.hole_half_width_m}) must exceed the peg's radius "
                             f"({self.peg_radius_m}): no clearance")
        if self.insert_depth_m > self.hole_depth_m + 1e-12:
            raise ValueError(f"insert_depth_m ({self.insert_depth_m}) must not exceed hole_depth_m "
                             f"({self.hole_depth_m})")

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

    def __init__(self, spec: InsertSpec) -> None:
        super().__init__(spec)
        self.phases = spec.phases
        self.scored_phases = frozenset({"task", "press"} if spec.timed else {"task"})
        self._reset_episode()

    def bind(self, control_dt: float, tcp_lag_s: float, force_lag_s: float) -> None:
        super().bind(control_dt, tcp_lag_s, force_lag_s)
        if not self.spec.timed:
            return
        spec = self.spec
        n = int(round(spec.total_s / control_dt))
        t = np.arange(n + 1) * control_dt
        self.steps = n
        self._z = [spec.sample(max(tk - tcp_lag_s, 0.0))[0][2] for tk in t]
        self._f = [spec.sample(max(tk - force_lag_s, 0.0))[3] for tk in t]
        self._phase_at = [self.phases[spec.sample(tk)[4]] for tk in t]
        self._z[0], self._f[0] = spec.sample(0.0)[0][2], spec.sample(0.0)[3]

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

    def placement(self) -> dict[str, Any]:
        d = self.draws
        return {"surface_offset_m": d.get("surface_offset_m", 0.0),
                "offset_m": (d.get("hole_offset_x_m", 0.0), d.get("hole_offset_y_m", 0.0), d.get("surface_offset_m", 0.0)),
                "tilt_y_rad": math.radians(d.get("hole_tilt_deg", 0.0))}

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
        force = meas.force_n
        force_err = force - force_d
        if k == 0:
            r_pos = r_force = r_progress = 0.0
        else:
            r_pos = -spec.w_pos * lateral / MM
            r_force = -spec.w_force * abs(force_err) / spec.force_scale_n if scored_force else 0.0
            r_progress = spec.w_progress * (depth - before) / spec.insert_depth_m
        return {
            "time_s": meas.time_s,
            "phase": self.phase,
            "pos_err_m": lateral,
            "normal_offset_m": axial,
            "progress_m": depth,
            "insert_depth_m": depth,
            "lateral_offset_m": lateral,
            "force_n": force,
            "force_d_n": force_d,
            "force_err_n": force_err,
            "contact": contact,
            "reward_pos": r_pos,
            "reward_force": r_force,
            "reward_progress": r_progress,
        }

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
