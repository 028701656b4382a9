"""One scorecard for every policy: the papers' own figures, aggregated over an episode.

:class:`Scorecard` reads the per-step ``info`` of an fpgym env and, on the last step of each episode, adds
``info["scorecard"]``: a flat dict with the keys of :data:`SCORECARD_KEYS` (a key an env does not have is
``nan``, not missing). It reads the env's task (``env.unwrapped.task``) the same way for every id: the task says
which phases are scored, whether it is in force mode, and adds its own fields and its success
(:meth:`fpgym.tasks.base.Task.score`).

Over the *scored* steps (the task motion: PUMA out and back / in the hole and pressing, IRB140 ``task``; the
force ramp-in, the approach and the stabilisation are not scored), in force mode the position error is the
papers' e1 in the task frame (``pos_err_*``: along the surface, or the peg's distance from the hole's axis) and
the force error is e3 (on the force the tool carried over each control period); in position-only mode
(``contact=False``, [FZ] mode 1) the position error is e2 (``pos_err_free_max_m``, 3-D) and the force keys are
``nan``. Contact loss counts the scored control periods with a positive desired force in which the tool really
lifted (no contact at any physics step of the period).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.tasks import TASKS

GENERIC_KEYS = (
    "pos_err_max_m",
    "pos_err_rms_m",
    "pos_err_free_max_m",
    "normal_offset_max_m",
    "force_err_max_n",
    "force_err_rms_n",
    "force_mean_err_n",
    "moment_err_max_nm",
    "joint_err_max_deg",
    "torque_err_max_nm",
    "impact_peak_n",
    "contact_loss_s",
    "steps",
    "complete",
    "diverged",
    "success",
)
"""The scorecard keys every task has (``nan`` where a robot or mode does not measure one)."""
SCORECARD_KEYS = GENERIC_KEYS + tuple(dict.fromkeys(f for cls in TASKS.values() for f in cls.scorecard_fields))
"""Every scorecard key: the generic ones, then the fields each task declares
(:attr:`fpgym.tasks.base.Task.scorecard_fields`,
in registry order); the same names and units for every id (``docs/scorecard.md``)."""


def _abs_max(values: list[Any]) -> float:
    return float(np.abs(np.asarray(values, dtype=float)).max())


def summarize(infos: list[dict[str, Any]], task: Any, control_dt: float, terminated: bool) -> dict[str, Any]:
    """Aggregates the per-step infos of one episode into the scorecard dict.

    Args:
        infos: the ``info`` of every step (reset excluded).
        task: the env's task (:class:`fpgym.tasks.base.Task`): its scored phases, force mode, own fields and
            success.
        control_dt: control period [s].
        terminated: whether the episode ended by the task's goal (not truncated).
    """
    card: dict[str, Any] = dict.fromkeys(SCORECARD_KEYS, math.nan)
    diverged = bool(infos and infos[-1]["diverged"])
    card.update(steps=len(infos), diverged=diverged, complete=bool(terminated and not diverged), success=False)
    if not infos:
        return card
    scored = [i for i in infos if i["phase"] in task.scored_phases and not i["diverged"]]
    if scored:
        pos = np.array([i["pos_err_m"] for i in scored])
        card["joint_err_max_deg"] = _abs_max([i["joint_err_deg"] for i in scored])
        if task.contact:
            force = np.array([i["force_err_n"] for i in scored])
            lost = sum(1 for i in scored if not i["contact"] and i["force_d_n"] > 0.0)  # where contact is wanted
            card.update(
                pos_err_max_m=float(pos.max()),
                pos_err_rms_m=float(np.sqrt(np.mean(pos**2))),
                normal_offset_max_m=_abs_max([i["normal_offset_m"] for i in scored]),
                force_err_max_n=float(np.abs(force).max()),
                force_err_rms_n=float(np.sqrt(np.mean(force**2))),
                force_mean_err_n=float(force.mean()),
                contact_loss_s=lost * control_dt,
            )
            for key, field in (("torque_err_nm", "torque_err_max_nm"), ("moment_err_nm", "moment_err_max_nm")):
                if key in scored[0]:  # the robot interface's signals (PUMA joint torques, IRB140 wrist moment)
                    card[field] = _abs_max([i[key] for i in scored])
        else:
            card["pos_err_free_max_m"] = float(pos.max())
    task.score(infos, card)
    return card


class Scorecard(gym.Wrapper):
    """Adds ``info["scorecard"]`` (see the module docstring) on the last step of each episode.

    Args:
        env: an fpgym env.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._infos: list[dict[str, Any]] = []

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self._infos = []
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._infos.append(info)
        if terminated or truncated:
            base = self.env.unwrapped
            info["scorecard"] = summarize(self._infos, base.task, base.control_dt, terminated)
        return obs, reward, terminated, truncated, info
