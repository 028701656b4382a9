"""The one env of fpgym: a robot interface and a task, composed by name and stepped the same way for every id.

:class:`ContactEnv` owns the step loop — check the action → the robot interface runs one control period of the
plant → the task scores the period's ground truth → divergence → the reward terms summed → render — and
pickling and rendering. What differs between ids lives in the two parts it is made of, each built from its own
kwargs:

* the **robot interface** (:data:`fpgym.interfaces.ROBOTS`): the PUMA's DC-motor drives (voltages, the 45-float
  observation with its joint reference; timed tasks) or the IRB140's position-only link (joint targets, the
  wrist sensor, the 13-float observation; event tasks);
* the **task** (:data:`fpgym.tasks.TASKS`): polish, deburr or insert, owning its parameters, per-episode draws,
  phases, errors, reward terms, scorecard fields, termination and success.

``ContactEnv(robot=..., task=..., **kwargs)`` (or :func:`make_env`) splits the kwargs between the two (and the
env's own: :data:`ENV_KWARGS`) and refuses, in one line naming them, what none of them takes. A kwarg not given
takes its value from the spec file of that robot and task in ``envs/`` (the registered ids are these
compositions; their defaults live only there). Consumers read ``env.unwrapped.task``, ``env.unwrapped.interface``
and the frozen :attr:`ContactEnv.description`; nothing branches on an id.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from fpgym.interfaces import robot_class
from fpgym.interfaces.base import RobotInterface, RobotSpec
from fpgym.plant.overlay import draw_force, draw_path, simplify_polyline
from fpgym.plant.scene import SceneCompileError
from fpgym.randomization import Range, check_level
from fpgym.registration import ENV_KWARGS, check_kwargs, composition_defaults, plain
from fpgym.rendering import RENDER_MODES, RenderMixin, check_render_mode
from fpgym.tasks import task_class
from fpgym.tasks.base import Task, take_kwargs
from fpgym.validation import UnknownKwargError, check_action, integer, plain_numbers, unknown_names

REWARD_TERMS = ("reward_pos", "reward_force", "reward_progress", "reward_ctrl")
"""The reward terms of the shipped tasks and robots, in the order they are summed (each is in ``info``; an env's
own are :attr:`ContactEnv.reward_terms`: its task's, then its robot's)."""


@dataclass(frozen=True)
class EnvDescription:
    """What a controller may know of an env (frozen; taken once per episode by the experts).

    Attributes:
        task: the task's name (``"polish"``, ``"deburr"``, ``"insert"``).
        task_spec: the task's frozen parameters (planned geometry, targets, timing).
        robot: the robot side (:class:`~fpgym.interfaces.base.RobotSpec`).
        mode: what a controller does on the task: ``"surface"`` or ``"insertion"``
            (:attr:`fpgym.tasks.base.Task.mode`).
    """

    task: str
    task_spec: Any
    robot: RobotSpec
    mode: str = "surface"


OBS_LIMIT = 1e9
"""The largest magnitude an observation entry may reach (SI units): beyond it the step is a divergence. A max-abs
test, not ``obs @ obs``, which overflows to ``inf`` for finite entries above ≈ 1e154."""


def observation_fault(obs: np.ndarray) -> str | None:
    """What is wrong with an observation (a non-finite entry, or one beyond :data:`OBS_LIMIT`), or ``None``."""
    peak = float(np.max(np.abs(obs))) if obs.size else 0.0
    if peak <= OBS_LIMIT:
        return None
    return "non-finite observation" if not math.isfinite(peak) else f"observation beyond ±{OBS_LIMIT:g} ({peak:.3g})"


def check_task_levels(spec: Any, levels: tuple[str, ...], scheme: str, kwargs: Any = ()) -> None:
    """Every table of levels among a task spec's draws (:class:`~fpgym.randomization.Range` fields) has the levels of
    the robot's scheme, so that no level fails at a reset.

    Args:
        spec: the task's spec (a dataclass).
        levels: the scheme's levels; scheme: its name.
        kwargs: the task's kwarg names, to name the one a draw comes from (``surface_tilt_deg`` for the field
            ``surface_tilt``: the kwarg is the field's name or starts with it and ``_``).

    Raises:
        ValueError: naming the kwarg (or the field), its levels and the scheme's.
    """
    for f in fields(spec) if is_dataclass(spec) else ():
        draw = getattr(spec, f.name)
        if isinstance(draw, Range) and set(draw.levels) != set(levels):
            name = next((k for k in kwargs if k == f.name or k.startswith(f"{f.name}_")), f.name)
            raise ValueError(
                f"{name}: the task's {f.name} draw has the levels {', '.join(draw.levels)}, the randomization scheme "
                f"{scheme!r} {', '.join(levels)}: write it as a table of the scheme's levels "
                '(docs/benchmark.md, "Levels")'
            )


class ContactEnv(RenderMixin, gym.Env):
    """A robot pressing a tool on a workpiece: any robot of :data:`fpgym.interfaces.ROBOTS` with any task of
    :data:`fpgym.tasks.TASKS` (module docstring). The registered ids are compositions (``envs/*.toml``):
    ``fpgym/PumaPolish-v0`` is ``ContactEnv(robot="puma", task="polish")`` with that file's kwargs.

    ## Action Space
    The robot's (``env.unwrapped.interface``): PUMA (``robot="puma"``): ``Box(-1, 1, (6,), float32)``, the
    normalised amplifier-input voltages, armature voltage ``ku·u_max·a = 100·a`` V, held for ``control_dt``
    (:class:`~fpgym.interfaces.puma.PumaDrives`); IRB140: ``Box(-1, 1, (6,), float32)``, joint targets normalised
    to the joint ranges, accepted once per link period (:class:`~fpgym.interfaces.irb140.Irb140Link`). Actions
    outside [-1, 1] (however large, if finite) are clipped; NaN/inf or a wrong shape raises ``ValueError``.

    ## Observation Space
    The robot's, SI units, named slices in ``env.unwrapped.obs_layout``: PUMA ``Box(-inf, inf, (45,))`` (joint
    angles, motor speeds, armature currents, the task's joint reference and desired joint external torques, the
    phase one-hot; with ``wrist_sensor=True`` 6 more floats: the wrist F/T reading); IRB140
    ``Box(-inf, inf, (13,))`` (the joint targets accepted, the wrist force and moment in the sensor frame, the
    time). No true contact force is observed: it is in ``info``, for scoring only (``docs/puma_polish.md``,
    ``docs/irb140.md``).

    ## Rewards
    ``reward = sum(info[t] for t in env.unwrapped.reward_terms)``: the task's ``reward_pos`` (−``w_pos`` × the
    task-frame position error / 1 mm), ``reward_force`` (−``w_force`` × |F − F_d| / ``force_scale_n``),
    ``reward_progress`` (``w_progress`` × the task's progress: burr height removed / 1 mm, depth gained /
    ``insert_depth_m``, the path covered / its length on the event schedule, 0 on a timed surface path) and the
    robot's ``reward_ctrl`` (−``w_ctrl`` × mean(a²) on the PUMA, × the mean squared target rate on the IRB140).
    The terms are in ``info`` and add up to the reward exactly.

    ## Episode End
    ``terminated`` when the task is done: timed (PUMA), when its plan is complete; event (IRB140), when its goal is
    reached and held (the path's end, the peg seated). ``truncated`` at the task's ``max_time_s`` (event), or when
    the simulation diverges (a MuJoCo warning — it checks the state every step —, a normal force above
    ``max_contact_force_n``, an observation entry non-finite or beyond ±:data:`OBS_LIMIT`, a non-finite reward term):
    then ``info["diverged"]`` is ``True``, ``info["diverged_reason"]`` says why, the reward and its terms are 0 and
    the observation returned is the last finite one. A ``reset`` whose observation would be such is a
    ``ValueError`` (the kwargs build a state no episode can start from).

    ## Info (every step)
    The task's (``time_s``, ``phase``, ``pos_err_m``, ``normal_offset_m``, ``progress_m``, ``force_n`` — the
    mean normal force over the period, ground truth — ``force_d_n``, ``force_err_n``, ``contact`` and the task's
    extras; ``docs/scorecard.md``), the robot's (PUMA: ``joint_err_deg``, ``tau_ext_nm``, ``torque_err_nm``;
    IRB140: ``joint_err_deg``, ``moment_err_nm``, ``wrist_wrench``), the reward terms and ``diverged``.

    ## Arguments
    ``robot`` (``"puma"``, ``"irb140"``) and ``task`` (``"polish"``, ``"deburr"``, ``"insert"``) choose the parts;
    every other argument is the robot's (:meth:`PumaDrives.from_kwargs <fpgym.interfaces.puma.PumaDrives.from_kwargs>`,
    :meth:`Irb140Link.from_kwargs <fpgym.interfaces.irb140.Irb140Link.from_kwargs>`), the task's (its
    ``from_kwargs``: :class:`~fpgym.tasks.polish.PolishTask`, :class:`~fpgym.tasks.deburr.DeburrTask`,
    :class:`~fpgym.tasks.insert.InsertTask`) or the env's own:

    Args:
        robot: the robot.
        task: the task.
        randomize: a level of the robot kwarg ``randomization``'s scheme (:data:`fpgym.randomization.SCHEMES`):
            ``"none"``, ``"train"`` or ``"test"`` on the ``-v0`` ids; ``"none"``, ``"train"`` (the headline
            distribution), ``"ood-near"`` or ``"ood-far"`` on the ``-v1`` ids. Per episode the plant's parameters
            as factors of the robot's kwargs (the robot file's ranges of the scheme; training and
            out-of-distribution ranges disjoint) and the task's unknowns (the workpiece's height and tilt, the
            hole's pose) are drawn at that level. The draws are in the reset ``info["randomization"]``.
        render_mode: ``None``, ``"rgb_array"`` (offscreen; without a display on EGL or OSMesa, picked at the
            first frame, :mod:`fpgym.rendering`) or ``"human"`` (MuJoCo's passive viewer; a ``ValueError`` here
            without a display). Frames show the path (green) and the contact force (red arrow, 0.15 m at the target
            force); ``metadata["render_fps"]`` is the control rate (one frame per step), ``metadata["render_modes"]``
            the modes this process can serve.
        width, height: ``rgb_array`` image size [px].
        camera: ``"overview"``, ``"closeup"`` (tracks the tool), or any camera of the scene.
        **kwargs: the robot's and the task's; missing ones from ``envs/*.toml``.

    Raises:
        ValueError: one line naming it: an unknown robot or task, a kwarg none of the parts takes, a bad value.

    Attributes:
        interface: the robot interface.
        task: the task.
        plant: the interface's MuJoCo plant (``model``, ``data`` are its).
        obs_layout: observation name → slice.
        reward_terms: the reward terms summed (the task's, then the robot's).
        randomize: the randomisation level.
        randomization: this episode's draws (plant factors and the task's placement), as in the reset ``info``.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 1000}

    def __init__(
        self,
        robot: str = "puma",
        task: str = "polish",
        randomize: str = "none",
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
        **kwargs: Any,
    ) -> None:
        kwargs = {k: plain_numbers(v) for k, v in kwargs.items()}  # NumPy numbers and arrays as Python's, once
        robot, task, randomize, width, height = (plain_numbers(v) for v in (robot, task, randomize, width, height))
        defaults = composition_defaults(robot, task)
        self._overrides = sorted(k for k, v in kwargs.items() if k not in defaults or plain(v) != plain(defaults[k]))
        kwargs = {**defaults, **kwargs}
        self._kwargs = {
            k: tuple(v) if isinstance(v, list) else v
            for k, v in dict(
                robot=robot,
                task=task,
                randomize=randomize,
                render_mode=render_mode,
                width=width,
                height=height,
                camera=camera,
                **kwargs,
            ).items()
        }
        robot_cls, robot_kwargs, the_task = compose(robot, task, kwargs)
        try:
            interface = robot_cls.from_kwargs(robot_kwargs, the_task)
        except SceneCompileError as exc:  # a workpiece or contact the kwargs make impossible
            raise SceneCompileError(
                f"{exc} (changed from the spec file: {', '.join(self._overrides) or 'none'})"
            ) from None
        self.robot_name = robot
        self.interface_kind = interface.kind
        self.randomize = check_level(randomize, interface.levels, interface.scheme)
        check_task_levels(the_task.spec, interface.levels, interface.scheme, kwargs)
        self.interface, self.task, self.plant = interface, the_task, interface.plant
        rig = (interface.control_dt, interface.tcp_lag_s, interface.force_lag_s)
        if rig != (the_task.control_dt, the_task.tcp_lag_s, the_task.force_lag_s):  # the rig the task was built on
            raise RuntimeError(
                f"robot {robot!r} built a period and lags {rig} other than its rig's "
                f"{(the_task.control_dt, the_task.tcp_lag_s, the_task.force_lag_s)}"
            )
        self.reward_terms = tuple(the_task.reward_terms) + tuple(interface.reward_terms)
        self.metadata = {**type(self).metadata, "render_fps": int(round(1.0 / interface.control_dt))}
        self.action_space = interface.action_space
        self.observation_space = interface.observation_space
        self.obs_layout = dict(interface.obs_layout)
        self._init_rendering(
            check_render_mode(render_mode),
            integer("width", width, 1),
            integer("height", height, 1),
            str(camera),
            interface.control_dt,
        )
        self._n_act = int(np.prod(self.action_space.shape))
        self._path_points = self._sample_path()
        self.randomization: dict[str, float] = {}
        self._plant_draws: dict[str, float] = {}
        self._k = 0
        self._done = True
        self._obs = np.zeros(self.observation_space.shape)
        self.episode = 0

    # ------------------------------------------------------------------ public state
    @property
    def step_index(self) -> int:
        """Control steps taken in this episode (0 right after ``reset``)."""
        return self._k

    @property
    def robot(self) -> Any:
        """The robot's nominal parameters (:class:`~fpgym.robots.model.RobotParams`: the controllers' model)."""
        return self.interface.robot

    @property
    def control_dt(self) -> float:
        """Control period [s]."""
        return self.interface.control_dt

    @property
    def path_points(self) -> np.ndarray:
        """The task's planned path, 200 points [m] (on the planned surface; insertion: down the planned axis)."""
        return self._path_points

    @property
    def resolved_kwargs(self) -> dict[str, Any]:
        """Every kwarg this env was built with — its own, the spec file's defaults and the caller's — as plain data
        (:func:`resolved_kwargs` gives the same without building one; ``run.json`` and dataset
        metadata record it as ``env_kwargs_resolved``: docs/versioning.md)."""
        return plain(self._kwargs)

    @property
    def description(self) -> EnvDescription:
        """The frozen task and robot description (what the experts plan with; no ground truth)."""
        return EnvDescription(self.task.name, self.task.spec, self.interface.spec, self.task.mode)

    # ---------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """A new episode: the plant's parameters drawn at the randomisation level, the task's workpiece
        placement drawn, the robot at rest at its start (see the subclasses)."""
        super().reset(seed=seed)
        rng = self.np_random
        self._plant_draws = self.interface.randomize(self.randomize, rng)
        task_draws = self.task.reset(rng, self.randomize)
        self._shape_workpiece()
        self.interface.reset(rng, self.task.placement())
        self.randomization = {**self._plant_draws, **task_draws}
        self._k, self._done = 0, False
        self.episode += 1
        meas = self.interface.measure()
        info = self.task.update(0, meas)
        info.update(self.interface.signals(0, meas))
        info["diverged"] = False
        info["randomization"] = dict(self.randomization)
        self.interface.apply_tool_force(self.task.tool_force)
        self._obs = self.interface.observe(0)
        fault = observation_fault(self._obs)
        if fault is not None:  # nothing to truncate yet: the kwargs built a state no episode can start from
            raise ValueError(
                f"reset gave a {fault}: the kwargs build a state no episode can start from (changed "
                f"from the spec file: {', '.join(self._overrides) or 'none'})"
            )
        return self._obs, info

    def _shape_workpiece(self) -> None:
        """The task's shape of the workpiece for this episode, if it draws one
        (:meth:`~fpgym.tasks.base.Task.shape`)."""
        shape = self.task.shape()
        if shape is not None:
            self.plant.shape_workpiece(shape.size, shape.pos, shape.site_pos)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One control period (see the subclasses' docstrings for the action, observation and reward)."""
        if self._done:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        self.interface.apply(check_action(action, self._n_act))
        self._k += 1
        meas, signals, obs = self.interface.period(self._k)
        info = self.task.update(self._k, meas)
        info.update(signals)
        info["diverged"] = False
        reason = self.interface.divergence(meas)
        if reason is None:
            reason = observation_fault(obs)
        reward = 0.0
        if reason is None:
            reward = sum(info[term] for term in self.reward_terms)
            if not math.isfinite(reward):
                bad = [term for term in self.reward_terms if not math.isfinite(info[term])]
                reason = f"non-finite reward ({', '.join(bad) or 'their sum'})"
        if reason is not None:
            self._done = True
            for term in self.reward_terms:
                info[term] = 0.0
            info.update(diverged=True, diverged_reason=reason)
            return self._obs.copy(), 0.0, False, True, info  # the last finite observation
        self.interface.apply_tool_force(self.task.tool_force)
        terminated = self.task.terminated
        truncated = not terminated and self.task.truncated(meas.time_s)
        self._done = terminated or truncated
        self._obs = obs
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    # ---------------------------------------------------------------- rendering
    def _sample_path(self) -> np.ndarray:
        path = self.task.spec.make_path()
        return np.array([path(s)[0] for s in np.linspace(0.0, 1.0, 200)])

    def _decorate(self, scene: mujoco.MjvScene) -> None:
        """The task's path (green, moved to the workpiece's real height) and the contact force (red arrow: 0.15 m
        at the target force)."""
        top = self.plant.workpiece_frame()[0][2] - self.task.spec.surface_z_m  # the workpiece's real height
        if getattr(self, "_drawn_path", None) is None:
            self._drawn_path = simplify_polyline(self._path_points)  # the same picture, a few segments
        draw_path(scene, self._drawn_path + np.array([0.0, 0.0, top]))
        force, normal, _ = self.plant.contact_force()
        if normal > 0:
            draw_force(scene, self.plant.contact_point(), force * (100.0 / max(self.task.spec.force_n, 1e-6)))
        self.interface.decorate(scene)

    # ---------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, Any]:
        return {
            "kwargs": self._kwargs,
            "physics": self._physics_state(),
            "k": self._k,
            "done": self._done,
            "obs": self._obs.copy(),
            "episode": self.episode,
            "rng": self._np_random,
            "plant_draws": dict(self._plant_draws),
            "randomization": dict(self.randomization),
            "task": self.task.state(),
            "interface": self.interface.state(),
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])
        self.task.load_state(state["task"])
        self._shape_workpiece()
        if state["plant_draws"]:
            self.interface.apply_randomization(state["plant_draws"])
            self.interface.reset(np.random.default_rng(0), self.task.placement())  # the placement; physics below
        self.interface.load_state(state["interface"])
        self._restore_physics(state["physics"])
        mujoco.mj_forward(self.model, self.data)
        self._k, self._done, self._obs, self.episode = state["k"], state["done"], state["obs"], state["episode"]
        self._plant_draws, self.randomization = state["plant_draws"], state["randomization"]
        self._np_random = state["rng"]
        self.interface.set_rng(self._np_random)
        self.plant.mark_healthy()


def compose(robot: str, task: str, kwargs: dict[str, Any]) -> tuple[type[RobotInterface], dict[str, Any], Task]:
    """Splits ``kwargs`` between a robot and a task and builds the task (the robot's plant is not built).

    Returns:
        The robot's interface class, its kwargs, and the task.

    Raises:
        ValueError: one line naming them: an unknown robot or task, or kwargs neither takes
            (:class:`~fpgym.validation.UnknownKwargError`, also a ``TypeError``).
    """
    robot_cls, task_cls = robot_class(robot), task_class(task)
    own_robot = robot_cls.kwarg_names()
    own_task = task_cls.kwarg_names(robot_cls.schedule)
    unknown = sorted(set(kwargs) - set(own_robot) - set(own_task))
    if unknown:
        names = unknown_names(unknown, (*own_robot, *own_task, *ENV_KWARGS))
        raise UnknownKwargError(
            f"ContactEnv(robot={robot!r}, task={task!r}) takes no kwarg "
            f"{names}; the robot takes {', '.join(own_robot)}; the task "
            f"takes {', '.join(own_task)}; the env takes {', '.join(ENV_KWARGS)}"
        )
    robot_kwargs = take_kwargs(f"robot {robot!r}", {k: v for k, v in kwargs.items() if k in own_robot}, own_robot)
    rig = robot_cls.rig(robot_kwargs, task_cls.tool)
    return robot_cls, robot_kwargs, task_cls.from_kwargs({k: v for k, v in kwargs.items() if k in own_task}, rig)


def make_task(robot: str, task: str, **kwargs: Any) -> Task:
    """The task of a composition, built for the robot without its plant (the kwargs not given from ``envs/``):
    e.g. ``make_task("puma", "polish", path="circle").spec``."""
    return compose(robot, task, {**composition_defaults(robot, task), **kwargs})[2]


def resolved_kwargs(env_id: str, kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Every kwarg ``gym.make(env_id, **kwargs)`` builds its env with, as plain data
    (:func:`fpgym.registration.plain`): the env's own defaults (:class:`ContactEnv`'s signature), then the spec
    file's, then ``kwargs`` — what ``env.unwrapped.resolved_kwargs`` reports once it is built (nothing is built
    here; ``run.json`` and dataset metadata record it: docs/versioning.md).

    Raises:
        ValueError: an unknown id, or a kwarg it does not take (:func:`fpgym.registration.check_kwargs`).
    """
    import inspect

    kwargs = dict(kwargs or {})
    check_kwargs(env_id, kwargs)
    own = {
        name: p.default for name, p in inspect.signature(ContactEnv.__init__).parameters.items() if name in ENV_KWARGS
    }
    return plain({**own, **gym.spec(env_id).kwargs, **kwargs})


def make_env(robot: str, task: str, **kwargs: Any) -> ContactEnv:
    """``ContactEnv(robot=robot, task=task, **kwargs)``: any robot with any task (the kwargs not given from the
    spec file of that composition in ``envs/``)."""
    return ContactEnv(robot=robot, task=task, **kwargs)
