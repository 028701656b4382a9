"""The jam-aware insertion policy: the IRB140 expert under the jam supervisor of :mod:`fpgym.controllers.insertion`.

The wrapper changes nothing of the expert: it reads what any policy may (the observation — commanded joints, wrist
wrench, time — and the frozen description's planned hole), takes the expert's own published signals (its contact
machine, its force-law displacement), and acts through the two inputs the expert already has: the time it reads
from the observation (held: its plan waits) and its correction in its own terms (:data:`INSERT_SPACE`: the force
set point, the lateral offset, the tilt about the tool's x and y). Until the supervisor sees a jam both are
untouched, and the action is the expert's bit for bit.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pinocchio as pin

from fpgym.controllers.insertion import JAM_CONFIG, JamConfig, JamSupervisor
from fpgym.controllers.position_force import ContactState
from fpgym.experts.common import env_with
from fpgym.experts.position_force import PositionForcePolicy
from fpgym.interfaces.irb140 import IRB140_OBS_LAYOUT
from fpgym.residual.corrector import Correctable
from fpgym.residual.space import INSERT_SPACE, IRB140_ACTION_SPACE

_Q_CMD, _FORCE, _MOMENT, _TIME = (IRB140_OBS_LAYOUT[k] for k in ("q_cmd", "force", "moment", "time"))
_DIMS = {name: i for i, name in enumerate(INSERT_SPACE.dims)}
_LAG = 12  # the force-law displacement along the tool axis in the expert's signals (PositionForcePolicy.SIGNALS)
_TASK = int(ContactState.TASK)  # the one-hot slot of its contact machine's TASK state there


class JamAwarePolicy(Correctable):
    """The IRB140 expert (:class:`~fpgym.experts.position_force.PositionForcePolicy`) with a jam supervisor
    (:class:`~fpgym.controllers.insertion.JamSupervisor`; module docstring), on the insertion task.

    Per link period it measures the peg's commanded depth (forward kinematics of the commanded joints, along the
    planned hole axis below the planned mouth), the axial force and the lateral moment from the wrist sensor, and
    how far the expert's plan runs ahead of the peg (its force law's displacement back along the tool axis, once
    the task motion runs); the supervisor's command then holds the expert's clock and corrects it.

    Args:
        env: an IRB140 insertion env (possibly wrapped).
        jam: the supervisor's settings (default :data:`~fpgym.controllers.insertion.JAM_CONFIG`).
        **options: the expert's options (:class:`PositionForcePolicy`).

    Raises:
        ValueError: an env whose task is not the insertion.
    """

    residual_spaces = (IRB140_ACTION_SPACE,)

    def __init__(self, env: gym.Env, jam: JamConfig | None = None, **options: Any) -> None:
        self.env = env_with(env, "link")
        desc = self.env.description
        if desc.mode != "insertion":
            raise ValueError(f"the jam-aware policy is for the insertion task, got task {desc.task!r}")
        self.expert = PositionForcePolicy(env, **options)
        spec = desc.task_spec
        self.config = jam if jam is not None else JAM_CONFIG
        self.supervisor = JamSupervisor(self.config, desc.robot.control_dt, spec.insert_depth_m)
        self._mouth = np.asarray(spec.start_point, dtype=float)  # the planned mouth's centre [m]
        self._down = np.array([0.0, 0.0, -1.0])  # the planned axis, into the hole
        self._force_d = float(spec.force_n)
        self._model, self._data, self._tcp = self.expert.model, self.expert.model.createData(), self.expert.tcp
        self._correction = np.zeros(len(INSERT_SPACE.dims))

    @property
    def jams(self) -> int:
        """The jams the supervisor has seen this episode."""
        return self.supervisor.jams

    def depth_m(self, obs: np.ndarray) -> float:
        """The peg's end as commanded: its depth along the planned axis below the planned mouth [m]."""
        pin.framesForwardKinematics(self._model, self._data, obs[_Q_CMD])
        return float((self._data.oMf[self._tcp].translation - self._mouth) @ self._down)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Normalised joint targets for an observation."""
        sup, expert = self.supervisor, self.expert
        if self.env.step_index == 0:
            sup.reset()
        signals = expert.signals()
        in_task = bool(signals[_TASK]) and expert.t_task is not None
        lag = -float(signals[_LAG]) if in_task else 0.0
        cmd = sup.step(
            float(obs[_TIME][0]),
            self.depth_m(obs),
            float(obs[_FORCE][2]),
            obs[_MOMENT][:2],
            self._force_d,
            lag,
            bool(expert.fsm.pi_active) and self.env.step_index > 0,
        )
        if cmd.idle and sup.held_s == 0.0:
            self.action = expert(obs)
            return self.action
        if sup.held_s > 0.0:
            seen = obs.copy()
            seen[_TIME] = obs[_TIME] - sup.held_s  # the expert's clock: its plan waits while held
            obs = seen
        c = self._correction
        c[_DIMS["force_setpoint_n"]] = cmd.force_offset_n
        c[_DIMS["lateral_x_m"]], c[_DIMS["lateral_y_m"]] = cmd.lateral_m
        c[_DIMS["tilt_x_rad"]], c[_DIMS["tilt_y_rad"]] = cmd.tilt_rad
        self.action = expert(obs, c if c.any() else None)
        return self.action

    SIGNALS = PositionForcePolicy.SIGNALS
    """The internal signals :meth:`signals` returns: the wrapped expert's."""

    def signals(self) -> np.ndarray:
        """The wrapped expert's signals (:meth:`PositionForcePolicy.signals
        <fpgym.experts.position_force.PositionForcePolicy.signals>`), for a residual policy over this one."""
        return self.expert.signals()


__all__ = ["JamAwarePolicy"]
