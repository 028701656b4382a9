"""Jam-aware insertion: detecting a wedged peg from the wrist wrench and re-aligning it (a pure supervisor).

A peg that enters its hole at an angle to the hole's axis touches the walls at two points once it is deeper than
about ``clearance / angle``; from there the wall forces make a moment about the lateral axes, and with Coulomb
walls the friction they carry can balance the whole axial push: the peg **wedges** (its depth stalls while the
axial force is at its target; Whitney 1982, "Quasi-static assembly of compliantly supported rigid parts", the
wedging and jamming conditions). Pushing harder does not help; rotating the peg towards the hole's axis does.

:class:`JamSupervisor` watches, once per control period, the peg's insertion depth as the controller commands it,
the measured axial force and the measured moment about the tool's lateral axes. It

* **waits** — holds the wrapped controller's plan (its clock) while the plan runs ahead of the peg by more than
  :attr:`JamConfig.lag_m` and the peg is short of its target depth: a stalled peg must not let the plan end (the
  IRB140 expert stops commanding once its task motion is over) nor wind its force integral up;
* **detects a jam** (:class:`JamDetector`) — over the last :attr:`JamConfig.window_s` the depth advanced less than
  :attr:`JamConfig.stall_m`, the mean axial force is at least :attr:`JamConfig.force_fraction` of the desired one
  and steady (its standard deviation at most :attr:`JamConfig.steady_fraction` of it: a wedge is quasi-static, a
  ringing force loop is no jam), and the mean lateral moment is at least :attr:`JamConfig.moment_nm` (the wedging
  signature);
* **backs off** — for :attr:`JamConfig.backoff_s`, or until the peg has risen :attr:`JamConfig.backoff_m`, the
  force set point is lowered to −:attr:`JamConfig.backoff_n` (at 0 the force law unloads the two-point contact, below
  0 it lifts the peg off it);
* **re-aligns** — a tilt search: each jam adds one tilt step of :attr:`JamConfig.tilt_step_rad` about the lateral
  axis the moment is about, in the direction that unloads it (the sign of the measured moment tells which way the
  hole is tilted), ramped in over :attr:`JamConfig.ramp_s`, the total bounded by :attr:`JamConfig.max_tilt_rad`
  (Chhatpar & Branicky 2001, "Search strategies for peg-in-hole assemblies with position uncertainty"; Park et al.
  2017, "Compliant peg-in-hole assembly using partial spiral force trajectory with tilted peg posture"). With
  ``search="spiral"`` the re-alignment is a lateral search instead: each jam moves the peg's commanded position to
  the next point of an Archimedean spiral (:func:`spiral_point`), bounded by :attr:`JamConfig.spiral_max_m`;
* then resumes, the tilt (or offset) kept, and re-arms the detector after :attr:`JamConfig.rearm_s`.

Before its first jam it changes nothing (its command is :data:`IDLE`): wrapped around a controller, it is that
controller until the wrench says the peg is wedged. The numbers of :data:`JAM_CONFIG` are tuned by
``baselines/tune_jam.py`` (docs/deburr_insert.md, "Jam-aware insertion").
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

SEARCHES = ("tilt", "spiral")
"""The re-alignment patterns of :class:`JamSupervisor`: a tilt search (default) or a lateral spiral search."""


@dataclass(frozen=True)
class JamConfig:
    """The supervisor's thresholds and search (module docstring).

    Attributes:
        window_s: the detection window [s].
        stall_m: the depth advance below which the peg counts as stalled over the window [m].
        force_fraction: the mean axial force must be at least this fraction of the desired one [-].
        steady_fraction: the axial force's standard deviation over the window must be at most this fraction of the
            desired force [-].
        moment_nm: the mean lateral moment magnitude at and above which a stall is a wedge [N·m].
        lag_m: the plan waits while it runs ahead of the peg by more than this [m].
        depth_margin_m: the peg counts as home within this of the target depth (no jam, no wait) [m].
        backoff_s: how long the force set point is lowered after a jam [s].
        backoff_n: the set point during the back-off: −this [N] (the peg is lifted off its contact).
        backoff_m: the back-off ends once the peg has risen this far [m].
        ramp_s: the re-alignment step is ramped in over this [s].
        rearm_s: the detector waits this long after a re-alignment [s].
        tilt_step_rad: the tilt search's step [rad].
        max_tilt_rad: the tilt search's bound on the total tilt about each axis [rad].
        spiral_pitch_m: the spiral search's radius growth per turn [m].
        spiral_step_rad: the spiral search's angle between successive points [rad].
        spiral_max_m: the spiral search's bound on the radius [m].
        search: ``"tilt"`` or ``"spiral"`` (:data:`SEARCHES`).
    """

    window_s: float = 0.6  # 20 link periods: longer than the force law's settling after the impact (ours)
    stall_m: float = 0.5e-3  # < 1 mm/s: a tenth of the expert's mean insertion speed (35 mm in 4 s) (ours)
    force_fraction: float = 0.5  # (ours)
    steady_fraction: float = 0.5  # (ours): wedged IRB140 pegs ≤ 0.1 N at 1 N; its ringing loop on stiff fixtures ≈ 2 N
    moment_nm: float = 0.03  # wedged IRB140 pegs: 0.06-0.2 N·m; clean ones below 0.01 (measured; tune_jam.py)
    lag_m: float = 3e-3  # (ours): twelve times the IRB140 hole's 0.25 mm clearance
    depth_margin_m: float = 1e-3  # the task's depth tolerance (fpgym.tasks.insert.InsertSpec.depth_tolerance_m)
    backoff_s: float = 0.5  # (ours)
    backoff_n: float = 0.5  # the default; JAM_CONFIG's (0: unload only) is tuned
    backoff_m: float = 2e-3  # (ours): well inside the 30 mm hole, never out of it
    ramp_s: float = 0.5  # (ours)
    rearm_s: float = 1.0  # (ours)
    tilt_step_rad: float = math.radians(1.0)  # the default; JAM_CONFIG's is tuned
    max_tilt_rad: float = math.radians(6.0)  # beyond the holes' 3-5° (the description's hole_tilt_range_deg)
    spiral_pitch_m: float = 2.5e-4  # the IRB140 hole's clearance per side: no gap skipped (Chhatpar & Branicky)
    spiral_step_rad: float = math.pi / 2
    spiral_max_m: float = 1e-3  # the hole's drawn offset range
    search: str = "tilt"

    def __post_init__(self) -> None:
        if self.search not in SEARCHES:
            raise ValueError(f"unknown search {self.search!r}; choose one of {SEARCHES}")
        for name in ("window_s", "stall_m", "lag_m", "ramp_s", "tilt_step_rad", "spiral_pitch_m", "spiral_step_rad"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")


def spiral_point(k: int, pitch_m: float, step_rad: float, max_radius_m: float) -> np.ndarray:
    """The k-th point (k ≥ 0) of an Archimedean spiral r = pitch·θ/(2π) sampled every ``step_rad``, its radius capped
    at ``max_radius_m`` (then it circles at that radius) [m]: the lateral offsets of a spiral search
    (Chhatpar & Branicky 2001)."""
    theta = (k + 1) * step_rad
    r = min(pitch_m * theta / (2.0 * math.pi), max_radius_m)
    return np.array([r * math.cos(theta), r * math.sin(theta)])


class JamDetector:
    """The wedging signature over a sliding window (module docstring): the depth stalled, the axial force at its
    target and a lateral moment.

    Args:
        config: the thresholds.
        dt: the control period [s].
    """

    def __init__(self, config: JamConfig, dt: float) -> None:
        self.config = config
        self.n = max(2, round(config.window_s / dt) + 1)
        self.reset()

    def reset(self) -> None:
        """An empty window."""
        self._depth: deque[float] = deque(maxlen=self.n)
        self._force: deque[float] = deque(maxlen=self.n)
        self._moment: deque[np.ndarray] = deque(maxlen=self.n)

    def update(self, depth_m: float, axial_force_n: float, moment_nm: np.ndarray, force_d_n: float) -> bool:
        """One period: the commanded depth [m], the measured axial force [N], the lateral moment (about the tool's
        x and y) [N·m] and the desired axial force [N]; whether the window holds a jam."""
        c = self.config
        self._depth.append(float(depth_m))
        self._force.append(float(axial_force_n))
        self._moment.append(np.asarray(moment_nm, dtype=float)[:2])
        if len(self._depth) < self.n:
            return False
        stalled = self._depth[-1] - self._depth[0] < c.stall_m
        pressed = float(np.mean(self._force)) >= c.force_fraction * force_d_n
        steady = float(np.std(self._force)) <= c.steady_fraction * force_d_n
        return bool(stalled and pressed and steady and np.linalg.norm(self.mean_moment_nm) >= c.moment_nm)

    @property
    def mean_moment_nm(self) -> np.ndarray:
        """The window's mean lateral moment (about the tool's x, y) [N·m] (zeros before any sample)."""
        return np.mean(self._moment, axis=0) if self._moment else np.zeros(2)


@dataclass(frozen=True)
class JamCommand:
    """What the supervisor asks of the controller it wraps this period.

    Attributes:
        hold: hold the controller's plan (its clock) this period.
        force_offset_n: added to the desired axial force [N].
        tilt_rad: rotation of the commanded orientation about the tool's x and y axes [rad].
        lateral_m: offset of the commanded position along the tool's x and y axes [m].
    """

    hold: bool = False
    force_offset_n: float = 0.0
    tilt_rad: tuple[float, float] = (0.0, 0.0)
    lateral_m: tuple[float, float] = (0.0, 0.0)

    @property
    def idle(self) -> bool:
        """No change to the controller at all."""
        return self == IDLE


IDLE = JamCommand()
"""The command that changes nothing."""


@dataclass
class JamSupervisor:
    """The detect / back off / re-align state machine (module docstring): RUN → BACKOFF → REALIGN → RUN.

    Args:
        config: thresholds and search.
        dt: the control period [s].
        target_depth_m: the depth the peg must reach [m].
    """

    config: JamConfig
    dt: float
    target_depth_m: float
    detector: JamDetector = field(init=False)

    def __post_init__(self) -> None:
        self.detector = JamDetector(self.config, self.dt)
        self.reset()

    def reset(self) -> None:
        """A new episode: no jam seen, nothing changed."""
        self.detector.reset()
        self.mode = "run"
        self.jams = 0
        self.held_s = 0.0  # how long the wrapped plan has been held [s]
        self._t_mode = 0.0
        self._jam_depth_m = 0.0  # the commanded depth at the last jam [m]
        self._armed_at = -math.inf
        self._tilt = np.zeros(2)  # the tilt kept so far [rad]
        self._tilt_from = np.zeros(2)
        self._tilt_to = np.zeros(2)
        self._lateral = np.zeros(2)  # the lateral offset kept so far [m]
        self._lateral_from = np.zeros(2)
        self._lateral_to = np.zeros(2)

    def step(
        self,
        t: float,
        depth_m: float,
        axial_force_n: float,
        moment_nm: np.ndarray,
        force_d_n: float,
        lag_m: float,
        engaged: bool,
    ) -> JamCommand:
        """One control period.

        Args:
            t: time [s].
            depth_m: the peg's depth as commanded, along the planned axis below the planned mouth [m].
            axial_force_n: the measured force along the peg [N].
            moment_nm: the measured moment about the tool's x and y [N·m].
            force_d_n: the desired axial force [N].
            lag_m: how far the wrapped plan runs ahead of the commanded peg along its axis [m].
            engaged: the wrapped controller's force loop acts (in contact).
        """
        c = self.config
        short = depth_m < self.target_depth_m - c.depth_margin_m
        if self.mode == "run":
            jam = self.detector.update(depth_m, axial_force_n, moment_nm, force_d_n)
            if engaged and short and jam and t - self._armed_at >= c.rearm_s:
                self._start_search(t, depth_m)
            else:
                hold = engaged and short and lag_m > c.lag_m
                return self._command(hold, 0.0)
        if self.mode == "backoff":
            if t - self._t_mode >= c.backoff_s or depth_m <= self._jam_depth_m - c.backoff_m:
                self.mode, self._t_mode = "realign", t
            return self._command(True, -force_d_n - c.backoff_n)
        frac = min(1.0, (t - self._t_mode + self.dt) / c.ramp_s)  # realign
        self._tilt = self._tilt_from + frac * (self._tilt_to - self._tilt_from)
        self._lateral = self._lateral_from + frac * (self._lateral_to - self._lateral_from)
        if frac >= 1.0:
            self.mode, self._armed_at = "run", t
            self.detector.reset()
        return self._command(True, -force_d_n - c.backoff_n)

    def _start_search(self, t: float, depth_m: float) -> None:
        """A jam at time t [s] and commanded depth [m]: the next search point, then back off."""
        c = self.config
        self.jams += 1
        self.mode, self._t_mode, self._jam_depth_m = "backoff", t, depth_m
        self._tilt_from, self._lateral_from = self._tilt.copy(), self._lateral.copy()
        self._tilt_to, self._lateral_to = self._tilt.copy(), self._lateral.copy()
        if c.search == "tilt":
            # unload the moment: rotate about the axis it acts about, against it (the moment law's direction)
            mx, my = self.detector.mean_moment_nm
            axis = 0 if abs(mx) > abs(my) else 1
            moment = mx if axis == 0 else my
            step = -math.copysign(c.tilt_step_rad, moment)
            self._tilt_to[axis] = float(np.clip(self._tilt[axis] + step, -c.max_tilt_rad, c.max_tilt_rad))
        else:
            self._lateral_to = spiral_point(self.jams - 1, c.spiral_pitch_m, c.spiral_step_rad, c.spiral_max_m)

    def _command(self, hold: bool, force_offset_n: float) -> JamCommand:
        if hold:
            self.held_s += self.dt
        if not hold and force_offset_n == 0.0 and not self._tilt.any() and not self._lateral.any():
            return IDLE
        return JamCommand(
            hold,
            force_offset_n,
            (float(self._tilt[0]), float(self._tilt[1])),
            (float(self._lateral[0]), float(self._lateral[1])),
        )


JAM_CONFIG = JamConfig(tilt_step_rad=math.radians(2.0), backoff_n=0.0)
"""The IRB140 supervisor's settings: the tilt step of 2° and the back-off to a set point of 0 N (unload, do not lift)
tuned by ``baselines/tune_jam.py`` on the ``-v1`` ``train`` tuning seeds (all seven candidates inserted all six; this
one the fastest, 9.9 s against 12.4 s for the defaults, and its e3 max 1.8 N against 2.8 N with the −0.5 N
back-off), the rest the defaults of :class:`JamConfig` (docs/deburr_insert.md, "Jam-aware insertion")."""

__all__ = ["IDLE", "JAM_CONFIG", "SEARCHES", "JamCommand", "JamConfig", "JamDetector", "JamSupervisor", "spiral_point"]
