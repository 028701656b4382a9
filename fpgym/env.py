"""The one env skeleton of fpgym: a robot interface and a task, stepped the same way for every id.

:class:`ContactEnv` owns the step loop — check the action → the robot interface runs one control period of the
plant → the task scores the period's ground truth → divergence → the reward terms summed → render — and
pickling and rendering. What differs between ids lives in the two parts it is made of:

* the **robot interface** (:mod:`fpgym.interfaces`): the PUMA's DC-motor drives (voltages, the 45-float
  observation with its joint reference) or the IRB140's position-only link (joint targets, the wrist sensor,
  the 13-float observation);
* the **task** (:mod:`fpgym.tasks`): polish, deburr or insert, owning its parameters, per-episode draws,
  phases, errors, reward terms, termination and success.

The robot-specific constructors (:class:`fpgym.env_puma.PumaEnv`, :class:`fpgym.env_irb140.Irb140Env`) only turn
their kwargs into these two parts. Consumers read ``env.unwrapped.task``, ``env.unwrapped.interface`` and the
frozen :attr:`ContactEnv.description`; nothing branches on an id.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from fpgym.interfaces.base import RobotInterface, RobotSpec
from fpgym.plant.overlay import draw_force, draw_path
from fpgym.randomization import check_level
from fpgym.rendering import RENDER_MODES, RenderMixin, check_action
from fpgym.tasks.base import Task
from fpgym.validation import integer

REWARD_TERMS = ("reward_pos", "reward_force", "reward_progress", "reward_ctrl")
"""The reward terms of every env, in the order they are summed (each is in ``info``)."""


@dataclass(frozen=True)
class EnvDescription:
    """What a controller may know of an env (frozen; taken once per episode by the experts).

    Attributes:
        task: the task's name (``"polish"``, ``"deburr"``, ``"insert"``).
        task_spec: the task's frozen parameters (planned geometry, targets, timing).
        robot: the robot side (:class:`~fpgym.interfaces.base.RobotSpec`).
    """

    task: str
    task_spec: Any
    robot: RobotSpec


class ContactEnv(RenderMixin, gym.Env):
    """Base of the fpgym envs (see the module docstring and the subclasses' docstrings).

    Attributes:
        interface: the robot interface.
        task: the task.
        plant: the interface's MuJoCo plant (``model``, ``data`` are its).
        obs_layout: observation name → slice.
        randomize: the randomisation level.
        randomization: this episode's draws (plant factors and the task's placement), as in the reset ``info``.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 1000}
    interface_kind: str = ""
    """The robot interface the class builds (``"drives"``, ``"link"``): what a policy must speak
    (:func:`fpgym.experts.supports`), known without building an env."""

    def _setup(self, interface: RobotInterface, task: Task, randomize: str, render_mode: str | None, width: int,
               height: int, camera: str) -> None:
        """Binds the parts (called by the subclasses' constructors)."""
        self.randomize = check_level(randomize)
        self.interface, self.task, self.plant = interface, task, interface.plant
        task.bind(interface.control_dt, interface.tcp_lag_s, interface.force_lag_s)
        interface.bind(task)
        self.action_space = interface.action_space
        self.observation_space = interface.observation_space
        self.obs_layout = dict(interface.obs_layout)
        self._init_rendering(render_mode, integer("width", width, 1), integer("height", height, 1), str(camera),
                             interface.control_dt)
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
    def control_dt(self) -> float:
        """Control period [s]."""
        return self.interface.control_dt

    @property
    def path_points(self) -> np.ndarray:
        """The task's planned path, 200 points [m] (on the planned surface; insertion: down the planned axis)."""
        return self._path_points

    @property
    def description(self) -> EnvDescription:
        """The frozen task and robot description (what the experts plan with; no ground truth)."""
        return EnvDescription(self.task.name, self.task.spec, self.interface.spec)

    # ---------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """A new episode: the plant's parameters drawn at the randomisation level, the task's workpiece
        placement drawn, the robot at rest at its start (see the subclasses)."""
        super().reset(seed=seed)
        rng = self.np_random
        self._plant_draws = self.interface.randomize(self.randomize, rng)
        task_draws = self.task.reset(rng, self.randomize)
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
        return self._obs, info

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
        if reason is None and not math.isfinite(float(obs @ obs)):
            reason = "non-finite observation"
        if reason is not None:
            self._done = True
            for term in REWARD_TERMS:
                info[term] = 0.0
            info.update(diverged=True, diverged_reason=reason)
            return self._obs.copy(), 0.0, False, True, info  # the last finite observation
        self.interface.apply_tool_force(self.task.tool_force)
        reward = info["reward_pos"] + info["reward_force"] + info["reward_progress"] + info["reward_ctrl"]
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
        draw_path(scene, self._path_points + np.array([0.0, 0.0, top]))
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
