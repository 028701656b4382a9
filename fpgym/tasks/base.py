"""What every task shares: the ground truth it is given each control period, and the contract it fulfils.

A task (dm_control's *Task*, in Gymnasium form) owns its goal: its parameters (a frozen *spec*, which is also the
description the experts plan with), what it draws per episode (where the workpiece really is), its phases, the
errors it measures in its own frame, its reward terms, when it ends and whether it succeeded. The env gives it a
:class:`Measurement` per control period; the robot interface (PUMA drives, IRB140 link) never computes task
errors and the task never touches MuJoCo.

Two schedules:

* **timed** (the PUMA envs): the task plans the motion in time (``spec.sample(t)``); the robot interface turns it
  into a joint reference and observes it; the episode ends with the plan.
* **event** (the IRB140 envs): the task says where and what (a path on a surface of unknown height, a hole of
  unknown pose), the controller times the motion; phases follow the ground truth (approach → contact → task);
  the episode ends when the goal is reached and held, or at ``max_time_s``.

Which schedule a task runs on is a fact of the robot interface (:attr:`Rig.schedule`). A task builds itself from
its own kwargs (:meth:`Task.from_kwargs`: it takes exactly :meth:`Task.kwarg_names` for the schedule, refuses
others by name, and has no defaults of its own — they live in ``envs/*.toml``), says what the robot's plant must
build for it (:meth:`Task.workpiece`), and declares its phases, reward terms and scorecard fields.

Reward terms have the same names on every task and robot: ``reward_pos``, ``reward_force``, ``reward_progress``
(from the task, :attr:`Task.reward_terms`) and ``reward_ctrl`` (from the robot interface); they are in ``info``
and add up to the reward.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from fpgym.validation import UnknownKwargError, unknown_names

MM = 1e-3  # [m]
Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Rig:
    """What a task is told of the robot it is built for (by the robot interface, from the robot's kwargs, before
    the task exists): everything the task needs of the robot, so that nothing is handed to it afterwards.

    Attributes:
        schedule: ``"timed"`` (the robot follows a planned reference: the PUMA's drives) or ``"event"`` (the
            controller times the motion: the IRB140's link).
        tool_radius_m: the radius of the tool the task asked for (:attr:`Task.tool`) [m].
        control_dt: the control period [s].
        tcp_lag_s: how long before each control instant the interface measures the TCP [s] (MuJoCo computes
            positions at the start of a physics step: one physics step).
        force_lag_s: how long before it the mean instant of the period's force samples is [s] (one sample at the
            start of each physics step: (control_dt + timestep) / 2). A timed task compares the TCP and the force
            with its plan at these instants.
    """

    schedule: str
    tool_radius_m: float
    control_dt: float
    tcp_lag_s: float
    force_lag_s: float

    @classmethod
    def of(cls, schedule: str, tool_radius_m: float, timestep: float, control_dt: float) -> Rig:
        """The rig of a robot stepping its physics every ``timestep`` [s] and its control every ``control_dt``
        [s] (checked by the caller: a positive multiple)."""
        timestep, control_dt = float(timestep), float(control_dt)
        return cls(schedule, float(tool_radius_m), control_dt, timestep, 0.5 * (control_dt + timestep))


@dataclass(frozen=True)
class Workpiece:
    """What a robot's plant builds for a task: the scene and the workpiece's planned geometry.

    Attributes:
        scene: the scene's stem: the robot's template is ``envs/scenes/<robot>_<scene>.xml`` (unless the
            robot's ``scene`` kwarg names another).
        surface_z_m: planned height of the workpiece's top face (a hole's mouth) [m].
        center_xy: planned (x, y) of the workpiece's reference point [m].
        friction: tool–workpiece dry friction ζ [-].
        contact: whether the tool collides with the workpiece (``False``: position tracking only).
        hole: ``(half width, depth)`` of a square hole at the reference point [m], or ``None``.
        reach_points: points the tool must reach (the path's ends, the start above it) [m].
        reach_kwargs: the kwargs that place them (named when a point is out of reach).
        placeholders: further scene-template placeholders the task's own scene needs.
    """

    scene: str
    surface_z_m: float
    center_xy: tuple[float, float]
    friction: float
    contact: bool
    hole: tuple[float, float] | None
    reach_points: tuple[tuple[float, float, float], ...]
    reach_kwargs: tuple[str, ...]
    placeholders: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class WorkpieceShape:
    """An episode's shape of the workpiece, for a task that draws it (:meth:`Task.shape`): the ``workpiece_top``
    geom's MuJoCo size and position and the ``workpiece_top`` site's position, in the workpiece body's frame.

    Attributes:
        size: the geom's size (MuJoCo's three numbers for its type) [m].
        pos: the geom's position in the body [m].
        site_pos: the site's position in the body (the reference point a :class:`Measurement` reports) [m].
    """

    size: tuple[float, float, float]
    pos: tuple[float, float, float]
    site_pos: tuple[float, float, float]


def flat_wrench(force_n: float, friction: float, vel: np.ndarray, eps: float) -> np.ndarray:
    """[FZ] eq. (24): the force the tool must exert on a horizontal surface moving at ``vel``,
    ``F·(−z) + ζ F v/√(|v|²+ε²)`` (its tangential part in the horizontal plane) [N]."""
    tangential = friction * force_n * vel / np.sqrt(vel @ vel + eps * eps)
    return np.array([tangential[0], tangential[1], -force_n])


def take_kwargs(owner: str, kwargs: dict[str, Any], names: tuple[str, ...]) -> dict[str, Any]:
    """``kwargs`` checked to be exactly ``names`` (a part's own kwargs, none missing, none foreign).

    Raises:
        UnknownKwargError: one line naming the kwargs that are not the owner's (a ``TypeError`` and a
            ``ValueError``).
        ValueError: one line naming the kwargs that are missing.
    """
    foreign = sorted(set(kwargs) - set(names))
    if foreign:
        raise UnknownKwargError(f"{owner} takes no kwarg {unknown_names(foreign, names)}; it takes {', '.join(names)}")
    missing = [n for n in names if n not in kwargs]
    if missing:
        raise ValueError(f"{owner} needs {', '.join(map(repr, missing))} (the defaults are in envs/*.toml)")
    return dict(kwargs)


STEP_INFO_KEYS = (
    "time_s",
    "phase",
    "pos_err_m",
    "normal_offset_m",
    "progress_m",
    "force_n",
    "force_d_n",
    "force_err_n",
    "contact",
    "reward_pos",
    "reward_force",
    "reward_progress",
)
"""The keys of every task's per-step ``info`` (:func:`step_info`; a task adds its own after them)."""


def step_info(
    spec: Any,
    k: int,
    time_s: float,
    phase: str,
    pos_err_m: float,
    normal_offset_m: float,
    progress_m: float,
    force_n: float,
    force_d_n: float,
    contact: bool,
    scored_force: bool,
    reward_progress: float,
    **extra: Any,
) -> dict[str, Any]:
    """A task's ``info`` of control step ``k`` from its errors in the task frame — the one builder, so every task's
    info has :data:`STEP_INFO_KEYS` (then the task's ``extra``) by construction.

    The reward terms are ``reward_pos = −w_pos·pos_err_m / 1 mm`` and ``reward_force = −w_force·|force_n −
    force_d_n| / force_scale_n`` (``spec``'s weights; both 0 at step 0, the force term 0 while not ``scored_force``)
    beside the task's own ``reward_progress``.

    Args:
        spec: the task's spec (``w_pos``, ``w_force``, ``force_scale_n``).
        k: the control step (0 after reset).
        time_s: the control instant [s]; phase: the task's phase.
        pos_err_m: the position error the task scores (e1 along a surface; the lateral offset in a hole) [m].
        normal_offset_m: the offset along the normal / the axis from the plan [m].
        progress_m: how far along the task is (along the path; the peg's depth) [m].
        force_n, force_d_n: the measured and the desired force along the normal / the axis [N].
        contact: the tool touched the workpiece in the period.
        scored_force: the force error counts in the reward (not while approaching).
        reward_progress: the task's progress term.
        **extra: the task's own entries (after the common ones).
    """
    force_err = force_n - force_d_n
    if k == 0:
        r_pos = r_force = 0.0
    else:
        r_pos = -spec.w_pos * pos_err_m / MM
        r_force = -spec.w_force * abs(force_err) / spec.force_scale_n if scored_force else 0.0
    return {
        "time_s": time_s,
        "phase": phase,
        "pos_err_m": pos_err_m,
        "normal_offset_m": normal_offset_m,
        "progress_m": progress_m,
        "force_n": force_n,
        "force_d_n": force_d_n,
        "force_err_n": force_err,
        "contact": contact,
        "reward_pos": r_pos,
        "reward_force": r_force,
        "reward_progress": reward_progress,
        **extra,
    }


MAX_PLAN_S = 60.0
"""The longest timed motion (``duration_s``) and force ramp (``ramp_s``) a task accepts [s]. The PUMA's joint
reference is solved by IK at every control step of the plan when the env is built (≈ 0.2 s of construction per
planned second at 1 kHz, measured): a bound keeps ``gym.make`` to well under a minute."""
MIN_PLAN_S = 0.01
"""The shortest timed motion (``duration_s``) a task accepts [s] (its timing law divides by it)."""
MAX_EPISODE_S = 3600.0
"""The longest event episode (``max_time_s``) and planned motion (``task_duration_s``) a task accepts [s]."""


MAX_PLAN_STEPS = 65_000
"""The most control steps a timed plan may have. The plan, and the PUMA's joint reference along it, are computed
before the first step, at ≈ 80 µs per control step: the longest shipped plan, 60.5 s at 1 kHz (60 500 steps), takes
≈ 5 s. A longer one (e.g. 60 s at ``control_dt=1e-5``: 6 million steps, minutes of work) is refused up front."""


def plan_steps(total_s: float, control_dt: float) -> int:
    """The control steps of a timed plan of ``total_s`` [s] (at least one, at most :data:`MAX_PLAN_STEPS`).

    Raises:
        ValueError: naming ``control_dt``, when it is longer than the plan; naming ``duration_s`` and
            ``control_dt``, with the figure and the limit, when the plan has too many steps.
    """
    n = int(round(total_s / control_dt))
    if n < 1:
        raise ValueError(
            f"control_dt ({control_dt:g} s) must not be longer than the plan (ramp_s + duration_s = {total_s:g} s)"
        )
    if n > MAX_PLAN_STEPS:
        raise ValueError(
            f"the plan has {n} control steps (ramp_s + duration_s = {total_s:g} s at control_dt = "
            f"{control_dt:g} s), more than the {MAX_PLAN_STEPS} computed before the first step "
            f"(≈ 5 s of work): shorten duration_s or lengthen control_dt"
        )
    return n


def timed_samples(
    spec: Any, control_dt: float, tcp_lag_s: float, force_lag_s: float
) -> tuple[int, tuple[tuple[float, float, float], ...], tuple[float, ...], tuple[int, ...]]:
    """A timed task's plan (``spec.total_s``, ``spec.sample(t)``) at each control step k = 0..N, where the interface
    measures it: the TCP ``tcp_lag_s`` before the instant [m], the desired force ``force_lag_s`` before it (the
    period's mean) [N], the phase index at the instant; step 0 is the plan's start (nothing is measured before).

    The plan is a pure function of its arguments (a frozen spec), so it is computed once per distinct set of them in
    a process (:func:`_timed_samples`; thousands of Python samples per episode plan, most of the time a PUMA env's
    construction took): envs built alike, as a vector env's are, share it. A spec that cannot be hashed is sampled
    afresh.

    Returns:
        ``(N, tcp, force, phase)``, immutable.

    Raises:
        ValueError: naming ``control_dt``, when it is longer than the plan.
    """
    args = (spec, float(control_dt), float(tcp_lag_s), float(force_lag_s))
    try:
        hash(args)
    except TypeError:
        return _timed_samples.__wrapped__(*args)
    if plan_steps(spec.total_s, control_dt) > CACHED_PLAN_STEPS:
        return _timed_samples.__wrapped__(*args)
    return _timed_samples(*args)


CACHED_PLAN_STEPS = 20_000
"""The longest plan :func:`timed_samples` keeps (≈ 4 MB; a 6 s PUMA plan at 1 kHz has 6 001 steps): a longer one
is sampled afresh for each env, not held for the process's life."""


@functools.lru_cache(maxsize=16)
def _timed_samples(
    spec: Any, control_dt: float, tcp_lag_s: float, force_lag_s: float
) -> tuple[int, tuple[tuple[float, float, float], ...], tuple[float, ...], tuple[int, ...]]:
    n = plan_steps(spec.total_s, control_dt)
    t = np.arange(n + 1) * control_dt
    tcp = [tuple(spec.sample(max(tk - tcp_lag_s, 0.0))[0].tolist()) for tk in t]
    force = [spec.sample(max(tk - force_lag_s, 0.0))[3] for tk in t]
    phase = [spec.sample(tk)[4] for tk in t]
    tcp[0] = tuple(spec.sample(0.0)[0].tolist())
    force[0] = spec.sample(0.0)[3]
    return n, tuple(tcp), tuple(force), tuple(phase)


@dataclass(slots=True)
class Measurement:
    """Ground truth of one control period, measured by the robot interface (for scoring and rewards only).

    Attributes:
        time_s: the control instant at the end of the period [s].
        tcp_m: TCP position [m], at ``time_s − tcp_lag_s`` (where MuJoCo last computed it; a view, copy to keep).
        force: mean force exerted by the tool on the workpiece over the period's physics steps, world [N].
        force_n: its component along the workpiece's inward normal (−``workpiece_axis``) [N].
        contact_steps: physics steps of the period in which the tool touched the workpiece.
        substeps: physics steps per period.
        workpiece_top_m: the workpiece's reference point (centre of the top face / of the hole's mouth), world [m].
        workpiece_axis: the workpiece's outward normal (the hole's axis, pointing out), world.
    """

    time_s: float
    tcp_m: np.ndarray
    force: np.ndarray
    force_n: float
    contact_steps: int
    substeps: int
    workpiece_top_m: np.ndarray
    workpiece_axis: np.ndarray

    @property
    def contact(self) -> bool:
        """The tool touched the workpiece during the period (a period without any contact is a real lift-off:
        the tool was clear of the surface at every physics step)."""
        return self.contact_steps > 0


class Task(ABC):
    """Base of the tasks (:data:`fpgym.tasks.TASKS`). Subclasses set the class attributes below, build themselves
    in :meth:`from_kwargs` and implement the abstract methods.

    Attributes:
        name: the task's registry name (``"polish"``, ...).
        tool: the tool it needs: ``"tip"`` (a rounded tip) or ``"peg"``.
        mode: what a controller does on it: ``"surface"`` (press along the normal while moving along a path) or
            ``"insertion"`` (press along an axis, regulate the moment).
        reward_terms: the reward terms the task puts in ``info`` (the robot adds its own).
        scorecard_fields: the scorecard keys the task adds in :meth:`score` (beyond the generic ones).
        spec: the frozen parameters (planning data the experts may read).
        terminated: the goal is reached (event) or the plan is over (timed) — set by :meth:`update`.
    """

    name: str = ""
    tool: str = "tip"
    mode: str = "surface"
    reward_terms: tuple[str, ...] = ("reward_pos", "reward_force", "reward_progress")
    scorecard_fields: tuple[str, ...] = ()
    phases: tuple[str, ...] = ()
    scored_phases: frozenset[str] = frozenset()

    @classmethod
    @abstractmethod
    def kwarg_names(cls, schedule: str) -> tuple[str, ...]:
        """The kwargs the task takes on a schedule (``"timed"`` or ``"event"``)."""

    @classmethod
    @abstractmethod
    def from_kwargs(cls, kwargs: dict[str, Any], rig: Rig) -> Task:
        """The task from exactly its own kwargs (:meth:`kwarg_names`; :func:`take_kwargs`), checked: a bad value is
        a ``ValueError`` naming its kwarg."""

    @abstractmethod
    def workpiece(self) -> Workpiece:
        """What the robot's plant builds for the task."""

    def __init__(self, spec: Any, rig: Rig) -> None:
        self.spec = spec
        self.control_dt = float(rig.control_dt)
        self.tcp_lag_s, self.force_lag_s = float(rig.tcp_lag_s), float(rig.force_lag_s)
        self.terminated = False
        self.draws: dict[str, float] = {}
        self.tool_force = np.zeros(3)  # force applied to the tool over the next period (process forces) [N]

    # ------------------------------------------------------------------ the contract
    @property
    def timed(self) -> bool:
        """Whether the task plans the motion in time (``spec.sample(t)``)."""
        return bool(self.spec.timed)

    @property
    def force_n(self) -> float:
        """The target normal/axial force [N] (0 in position-only mode)."""
        return float(self.spec.force_n) if self.spec.contact else 0.0

    @property
    def contact(self) -> bool:
        """Force mode (the tool touches the workpiece) or position-only mode."""
        return bool(self.spec.contact)

    def timed_plan(self) -> tuple[int, tuple[tuple[float, float, float], ...], tuple[float, ...], tuple[str, ...]]:
        """A timed task's plan per control step, at the instants the interface measures it (:func:`timed_samples`
        of the rig's period and lags): ``(N, tcp, force, phase name)``."""
        steps, tcp, force, phase = timed_samples(self.spec, self.control_dt, self.tcp_lag_s, self.force_lag_s)
        return steps, tcp, force, tuple(self.phases[i] for i in phase)

    @abstractmethod
    def reset(self, rng: np.random.Generator, level: str) -> dict[str, float]:
        """A new episode: draws where the workpiece really is (unknown to the controller) and clears the episode
        state. Returns the draws (they go to the reset ``info["randomization"]``)."""

    def shape(self) -> WorkpieceShape | None:
        """This episode's shape of the workpiece (a task that draws it, e.g. a radius), applied by the env before
        the robot places the workpiece (:meth:`placement`); ``None`` (the default): as the scene compiled it."""
        return None

    @abstractmethod
    def placement(self) -> dict[str, Any]:
        """This episode's workpiece pose for the plant: ``surface_offset_m`` [m] and, for a hole,
        ``offset_m`` (x, y, z) [m] and ``tilt_y_rad``."""

    @abstractmethod
    def update(self, k: int, meas: Measurement) -> dict[str, Any]:
        """The task's per-step ``info`` for control step ``k`` (0 after reset): ``time_s``, ``phase``, the
        errors in the task frame (``pos_err_m``, ``normal_offset_m``, ``force_n``, ``force_d_n``,
        ``force_err_n``, ``contact``, ``progress_m``, task extras) and ``reward_pos``, ``reward_force``,
        ``reward_progress`` (zero at k = 0). Sets :attr:`terminated` and :attr:`tool_force`."""

    def truncated(self, time_s: float) -> bool:
        """The task's time limit (event tasks: ``max_time_s``; a timed task ends by :attr:`terminated`)."""
        return not self.timed and time_s >= self.spec.max_time_s - 1e-9

    def score(self, infos: list[dict[str, Any]], card: dict[str, Any]) -> None:
        """Adds the task's own scorecard fields to ``card`` and sets ``card["success"]`` (see the subclasses).
        ``card`` holds the generic fields already (:func:`fpgym.wrappers.scorecard.summarize`)."""
        card["success"] = False

    def state(self) -> dict[str, Any]:
        """The episode state (for pickling): every attribute but the spec and bound constants."""
        return {k: _copy(v) for k, v in self.__dict__.items() if k not in self._static}

    def load_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state`."""
        for k, v in state.items():
            setattr(self, k, _copy(v))

    _static = frozenset({"spec", "control_dt", "tcp_lag_s", "force_lag_s"})


def _copy(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, (list, dict)):
        import copy

        return copy.deepcopy(value)
    return value
