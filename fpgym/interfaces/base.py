"""What a robot interface is: the robot side of an env (dm_control's *Physics*, with the robot's I/O).

An interface owns the plant (MuJoCo scene, drives, sensors) and everything robot-specific: the action space and
what an action does for one control period, the observation and its layout, the plant's randomised parameters
(as factors of the kwargs), the robot's own ``info`` signals (joint errors, joint torques, the wrist sensor) and
the control-effort reward term ``reward_ctrl``, and the ground truth the task is scored on (a
:class:`~fpgym.tasks.base.Measurement` per period). It computes no task error: that is the task's.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from fpgym.plant.base import ScenePlant
from fpgym.plant.scene import ContactParams
from fpgym.plant.sensors import WrenchSensorParams
from fpgym.randomization import SCHEMES, Range, check_scheme, draw_all, robot_ranges
from fpgym.robots.model import RobotParams
from fpgym.tasks.base import Measurement, Rig, Task
from fpgym.validation import at_most, solver_imp, solver_ref


def contact_params(kw: dict[str, Any], friction: float) -> ContactParams:
    """The tool–workpiece contact pair from a robot's kwargs (``solref``, ``solimp``, ``solreffriction``,
    ``impratio``; each checked, a bad value a ``ValueError`` naming it) and the task's ``friction``."""
    return ContactParams(
        friction=friction,
        solref=solver_ref("solref", kw["solref"]),
        solimp=solver_imp("solimp", kw["solimp"]),
        solreffriction=solver_ref("solreffriction", kw["solreffriction"]),
        impratio=at_most("impratio", kw["impratio"], MAX_IMPRATIO),
    )


MAX_IMPRATIO = 1000.0
"""The largest ``impratio`` accepted [-] (MuJoCo's examples use up to 100; the shipped one is 1)."""
MAX_FT_N = 1000.0
"""The largest wrist-sensor noise std or bias range accepted [N] (10× the PUMA's 100 N contact)."""
MAX_FT_NM = 100.0
"""The largest wrist-sensor moment noise std or bias range accepted [N·m]."""
MAX_FT_CUTOFF_HZ = 1e6
"""The highest low-pass cut-off accepted [Hz] (far above any control rate: unfiltered)."""


def wrench_sensor_params(kw: dict[str, Any]) -> WrenchSensorParams:
    """The wrist sensor's noise, bias and filter from a robot's kwargs (``ft_noise_n``, ``ft_noise_nm``,
    ``ft_bias_n``, ``ft_bias_nm``, ``ft_cutoff_hz``; each checked, a bad value a ``ValueError`` naming it)."""
    return WrenchSensorParams(
        at_most("ft_noise_n", kw["ft_noise_n"], MAX_FT_N, zero=True),
        at_most("ft_noise_nm", kw["ft_noise_nm"], MAX_FT_NM, zero=True),
        at_most("ft_bias_n", kw["ft_bias_n"], MAX_FT_N, zero=True),
        at_most("ft_bias_nm", kw["ft_bias_nm"], MAX_FT_NM, zero=True),
        at_most("ft_cutoff_hz", kw["ft_cutoff_hz"], MAX_FT_CUTOFF_HZ),
    )


@dataclass(frozen=True)
class RobotSpec:
    """The robot side as a controller may know it (frozen; :attr:`fpgym.env.ContactEnv.description`).

    Attributes:
        interface: ``"drives"`` (the PUMA: motor voltages) or ``"link"`` (the IRB140: joint targets).
        robot: the nominal robot parameters (kinematics, inertia, drives, tool) — the controller's model.
        control_dt: control period [s].
        obs_layout: observation name → slice.
        extra: interface-specific planning data (the PUMA's joint reference; the IRB140's start pose, joint
            ranges and the workpiece's nominal stiffness).
    """

    interface: str
    robot: RobotParams
    control_dt: float
    obs_layout: dict[str, slice]
    extra: dict[str, Any] = field(default_factory=dict)


class ResidualFeatures(ABC):
    """A robot interface's policy features for a residual policy: ``(error, keys) = features(obs, signals)`` — the
    task-frame error (``n_error`` floats) and the history keys (``n_keys`` floats, kept for the last policy steps),
    from the observation and the expert's ``signals()``.

    Attributes:
        n_error: the error's size.
        n_keys: the history keys' size.
    """

    n_error: int
    n_keys: int

    @abstractmethod
    def __call__(self, obs: np.ndarray, signals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The error and the history keys."""


class RobotInterface(ABC):
    """Base of the robot interfaces (module docstring).

    Attributes:
        kind: ``"drives"`` or ``"link"`` (what a policy must speak: :func:`fpgym.policies.registry.applies`).
        plant: the MuJoCo plant.
        robot: the robot's nominal parameters.
        control_dt: control period [s].
        obs_layout: observation name → slice.
        action_space, observation_space: the env's spaces.
        scheme: the level scheme of the robot kwarg ``randomization`` (:data:`fpgym.randomization.SCHEMES`).
        ranges: the plant's randomisation of that scheme (:func:`fpgym.randomization.robot_ranges`).
    """

    kind: str = ""
    spec_file: str = ""
    """The robot's spec file's name, ``envs/robots/<spec_file>.toml`` (its ranges)."""
    schedule: str = ""
    """The tasks' schedule the interface runs: ``"timed"`` or ``"event"`` (:class:`~fpgym.tasks.base.Rig`)."""
    obs_layout: dict[str, slice] = {}
    reward_terms: tuple[str, ...] = ("reward_ctrl",)
    """The reward terms the interface puts in ``info`` (:meth:`signals`)."""

    plant: ScenePlant
    robot: RobotParams
    control_dt: float
    action_space: spaces.Box
    observation_space: spaces.Box
    scheme: str = "v0"
    ranges: dict[str, Range] = {}

    def use_scheme(self, scheme: str) -> None:
        """Draws this episode's plant parameters at the levels of ``scheme`` (the ``randomization`` kwarg): the
        ranges of the robot file's table of it (:func:`fpgym.randomization.robot_ranges`).

        Raises:
            ValueError: an unknown scheme, naming ``randomization``.
        """
        self.scheme = check_scheme(scheme)
        self.ranges = robot_ranges(self.spec_file, self.scheme)

    @property
    def levels(self) -> tuple[str, ...]:
        """The randomisation levels of this interface's scheme (:data:`fpgym.randomization.SCHEMES`)."""
        return SCHEMES[self.scheme]

    @classmethod
    @abstractmethod
    def kwarg_names(cls) -> tuple[str, ...]:
        """The robot's kwargs."""

    @classmethod
    @abstractmethod
    def rig(cls, kwargs: dict[str, Any], tool: str) -> Rig:
        """What a task must know of the robot before it is built: the schedule and the radius of ``tool``
        (``"tip"`` or ``"peg"``), from the robot's kwargs."""

    @classmethod
    @abstractmethod
    def from_kwargs(cls, kwargs: dict[str, Any], task: Task) -> RobotInterface:
        """The interface and its plant for ``task`` from exactly the robot's kwargs."""

    def residual_features(self) -> ResidualFeatures:
        """What a residual policy sees of the task-frame error on this robot (:class:`ResidualFeatures`; the
        residual wrapper asks, :mod:`fpgym.residual.wrapper`)."""
        raise NotImplementedError(f"{type(self).__name__} offers no residual features")

    def command_in_observation(self) -> tuple[slice, np.ndarray, np.ndarray] | None:
        """Where the observation holds the last command the robot accepted, as an action: ``(part, scale,
        offset)`` with ``action ≈ scale · obs[part] + offset`` (``None``: it holds none). A learner may act as a
        change from it (fpgym.learn.bc_training's ``base="command"``)."""
        return None

    # --------------------------------------------------------------- episodes
    def randomize(self, level: str, rng: np.random.Generator) -> dict[str, float]:
        """Draws this episode's plant parameters (factors of the kwargs) from :attr:`ranges`, applies them, returns
        them."""
        values = draw_all(self.ranges, level, rng)
        self.apply_randomization(values)
        return values

    @abstractmethod
    def apply_randomization(self, values: dict[str, float]) -> None:
        """Applies given plant parameters (as :meth:`randomize` drew them)."""

    @abstractmethod
    def reset(self, rng: np.random.Generator, placement: dict[str, Any]) -> None:
        """The robot at rest at its start, the workpiece where the task placed it (``Task.placement``)."""

    @abstractmethod
    def apply(self, action: np.ndarray) -> None:
        """One control period with a checked action (``float64``, right shape, finite; clipped here)."""

    @abstractmethod
    def observe(self, k: int) -> np.ndarray:
        """The observation after control step ``k`` (a fresh array)."""

    @abstractmethod
    def signals(self, k: int, meas: Measurement) -> dict[str, Any]:
        """The robot's own per-step ``info`` (e.g. ``joint_err_deg``) and ``reward_ctrl`` (0 at k = 0)."""

    @property
    @abstractmethod
    def spec(self) -> RobotSpec:
        """The frozen description a controller may plan with."""

    # ---------------------------------------------------------------- ground truth
    @property
    def tcp_lag_s(self) -> float:
        """How long before a control instant the measured TCP position was computed [s] (MuJoCo computes
        positions at the start of a physics step: one physics step)."""
        return float(self.plant.model.opt.timestep)

    @property
    def force_lag_s(self) -> float:
        """The mean instant of a period's force samples before its end [s]: the samples are taken at the start
        of each physics step, so their mean instant is (T + dt)/2 before the control instant."""
        return 0.5 * (self.control_dt + float(self.plant.model.opt.timestep))

    def measure(self) -> Measurement:
        """The ground truth of the last control period."""
        plant = self.plant
        force, normal_n, steps = plant.period_force()
        top, axis = plant.workpiece_frame()
        return Measurement(
            plant.data.time, plant.tcp_position(), force, normal_n, steps, plant.period_samples, top, axis
        )

    def period(self, k: int) -> tuple[Measurement, dict[str, Any], np.ndarray]:
        """After control step ``k``: the period's ground truth, the robot's signals and the observation (what
        :meth:`measure`, :meth:`signals` and :meth:`observe` give; an interface may compute them in one pass)."""
        meas = self.measure()
        return meas, self.signals(k, meas), self.observe(k)

    def divergence(self, meas: Measurement) -> str | None:
        """Why the simulation can no longer be trusted (:meth:`fpgym.plant.base.ScenePlant.divergence`)."""
        return self.plant.divergence(meas.force_n)

    def apply_tool_force(self, force_n: np.ndarray) -> None:
        """A force on the tool over the next period (a task's process force), world axes [N]."""
        self.plant.tool_force[:] = force_n

    # ---------------------------------------------------------------- pickling
    def state(self) -> dict[str, Any]:
        """What a pickled env needs beyond MuJoCo's physics state (interface-specific)."""
        return {"xfrc": self.plant.data.xfrc_applied.copy()}

    def load_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state` (the physics state is restored by the env, then ``mj_forward``)."""
        self.plant.data.xfrc_applied[:] = state["xfrc"]

    def set_rng(self, rng: np.random.Generator) -> None:
        """The generator an interface's sensor noise is drawn from after unpickling (the env's ``np_random``)."""

    def decorate(self, scene: mujoco.MjvScene) -> None:
        """Extra geoms drawn into a rendered scene (the env adds the task's path and the contact force)."""
