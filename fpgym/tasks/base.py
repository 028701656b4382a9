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

Reward terms have the same names on every task and robot: ``reward_pos``, ``reward_force``, ``reward_progress``
(from the task) and ``reward_ctrl`` (from the robot interface); they are in ``info`` and add up to the reward.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

MM = 1e-3  # [m]
Z = np.array([0.0, 0.0, 1.0])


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
    """Base of the three tasks (polish, deburr, insert). Subclasses set :attr:`name`, :attr:`phases`,
    :attr:`scored_phases` and implement the abstract methods.

    Attributes:
        spec: the frozen parameters (planning data the experts may read).
        terminated: the goal is reached (event) or the plan is over (timed) — set by :meth:`update`.
    """

    name: str = ""
    phases: tuple[str, ...] = ()
    scored_phases: frozenset[str] = frozenset()

    def __init__(self, spec: Any) -> None:
        self.spec = spec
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

    def bind(self, control_dt: float, tcp_lag_s: float, force_lag_s: float) -> None:
        """Called once by the env: the control period and how long before each control instant the interface
        measures the TCP and (on average) the force, so that a timed task compares them with its plan at the
        same instants."""
        self.control_dt = float(control_dt)
        self.tcp_lag_s, self.force_lag_s = float(tcp_lag_s), float(force_lag_s)

    @abstractmethod
    def reset(self, rng: np.random.Generator, level: str) -> dict[str, float]:
        """A new episode: draws where the workpiece really is (unknown to the controller) and clears the episode
        state. Returns the draws (they go to the reset ``info["randomization"]``)."""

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
