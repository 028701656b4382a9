"""Residual actions on top of an expert: ``action = clip(expert(obs) + scale·a)``, with the observation and the
reward a residual policy needs.

**Observation** (``observation="policy"``, the default; ``"env"`` passes the env's own): the env's observation,
then the expert's internal signals (``expert.signals()``: the PUMA's current-based force estimate, desired force,
force integral and action; the IRB140's state-machine state, force and moment integrals and action), the errors in
the task frame, and a short history of the key error signals at the previous policy steps — what a policy needs
to see the expert's bias (e.g. the force offset a link-mass mismatch causes):

* PUMA drives: the TCP's offset from the planned point in the surface frame, from the controller's own forward
  kinematics of α and α_d (along x, y, the normal) [m]; history: F̂ − F_d [N] and, with a wrist sensor
  (``wrist_sensor=True``), its normal reading − F_d [N].
* IRB140 link: the force error F_d − f (sensor frame) [N]; history: its component along the tool axis [N] and
  the moment about y [N·m].

:attr:`Residual.policy_layout` names the slices. The features are in SI units, not normalised: wrap the vector
env in SB3's ``VecNormalize`` (``fpgym.training`` does, and saves its statistics with the model).

**Reward** (``reward="residual"``, the default; ``"env"``: the sum of the env's rewards over the policy step), per
policy step, O(1), every term in ``info`` (``residual_reward_*``, adding up to the reward exactly): with
``x = force_err_n / force_scale_n`` (the task's scale: 10 N PUMA, 0.5 N IRB140) at each inner step,

* ``residual_reward_force = −w_force · mean(huber(x))`` (quadratic below 1, linear above),
* ``residual_reward_peak = −w_peak · max(0, max|x| − 1)`` (peaks beyond one scale),
* ``residual_reward_pos = −w_pos · mean(pos_err_m) / 1 mm`` (the task-frame position error, e1),
* ``residual_reward_progress = sum(reward_progress)`` of the env (burr removed, depth gained),
* ``residual_reward_size = −w_size · mean(a²)`` and ``residual_reward_change = −w_change · mean((a − a_prev)²)``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import pinocchio as pin
from gymnasium import spaces

OBSERVATIONS = ("policy", "env")
REWARDS = ("residual", "env")
REWARD_TERMS = ("residual_reward_force", "residual_reward_peak", "residual_reward_pos", "residual_reward_progress",
                "residual_reward_size", "residual_reward_change")


@dataclass(frozen=True)
class ResidualReward:
    """Weights of the residual reward (module docstring).

    Attributes:
        w_force: Huber force-error term.
        w_peak: peak term.
        w_pos: position term (per mm).
        w_size: residual size, mean(a²).
        w_change: residual change between policy steps, mean((a − a_prev)²).
    """

    w_force: float = 1.0
    w_peak: float = 1.0
    w_pos: float = 0.1
    w_size: float = 0.05
    w_change: float = 0.1


def huber(x: float) -> float:
    """Huber loss with δ = 1: x²/2 below 1, |x| − 1/2 above."""
    ax = abs(x)
    return 0.5 * x * x if ax <= 1.0 else ax - 0.5


class Residual(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A residual policy's env: the policy outputs ``a ∈ [-1, 1]ⁿ``, the env receives
    ``clip(expert(obs) + scale·a, −1, 1)``. With ``a = 0`` the env's rollout is bit-identical to the expert's.

    The policy may act slower than the expert: each wrapper step holds ``a`` for ``policy_period`` inner env
    steps, with the expert recomputed at every inner step (e.g. 10 → a 100 Hz policy over the PUMA's 1 kHz
    loop). ``info`` is the last inner step's, with ``residual_inner_steps`` and the reward terms.

    Args:
        env: an fpgym env.
        expert: ``obs → action`` with ``signals()``, or a classical controller's name
            (:data:`fpgym.experts.NAMED`, e.g. ``"expert-wrist"``); default ``fpgym.make_expert(env)``.
        scale: residual authority, in normalised action units.
        policy_period: inner env steps per policy step.
        observation: ``"policy"`` (module docstring) or ``"env"`` (the env's observation).
        history: previous policy steps in the observation's history.
        reward: ``"residual"`` (module docstring) or ``"env"`` (the sum of the inner env rewards).
        weights: the residual reward's weights.
    """

    def __init__(
        self,
        env: gym.Env,
        expert: Callable[[np.ndarray], np.ndarray] | str | None = None,
        scale: float = 0.1,
        policy_period: int = 1,
        observation: str = "policy",
        history: int = 3,
        reward: str = "residual",
        weights: ResidualReward = ResidualReward(),
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, expert=expert, scale=scale, policy_period=policy_period,
                                                 observation=observation, history=history, reward=reward,
                                                 weights=weights)
        super().__init__(env)
        if expert is None or isinstance(expert, str):
            from fpgym.experts import NAMED, make_expert

            name = expert or "expert"
            if name not in NAMED:
                raise ValueError(f"unknown expert {name!r}; choose one of {sorted(NAMED)}")
            expert = make_expert(env, **NAMED[name])
        if not (scale >= 0 and math.isfinite(scale)) or int(policy_period) < 1 or int(history) < 0:
            raise ValueError("scale must be finite and >= 0, policy_period >= 1, history >= 0")
        if observation not in OBSERVATIONS or reward not in REWARDS:
            raise ValueError(f"observation must be one of {OBSERVATIONS} and reward one of {REWARDS}")
        self.expert = expert
        self.scale = float(scale)
        self.policy_period = int(policy_period)
        self.observation_mode, self.reward_mode, self.weights = observation, reward, weights
        self.history = int(history)
        base = env.unwrapped
        self._kind = base.interface.kind
        layout = base.obs_layout
        self._layout = layout
        self._wrist = "wrist_wrench" in layout
        self._force_scale = float(base.task.spec.force_scale_n)
        shape = env.action_space.shape
        self.action_space = spaces.Box(-1.0, 1.0, shape, np.float32)
        self._a_prev = np.zeros(shape, dtype=np.float32)
        n_obs = int(np.prod(env.observation_space.shape))
        n_signals = len(expert.signals()) if hasattr(expert, "signals") else 0
        n_error, n_hist = (3, 2 if self._wrist else 1) if self._kind == "drives" else (3, 2)
        self.policy_layout: dict[str, slice] = {}
        start = 0
        for name, size in (("env", n_obs), ("expert", n_signals), ("task_error", n_error),
                           ("history", n_hist * self.history)):
            self.policy_layout[name] = slice(start, start + size)
            start += size
        self._n_hist = n_hist
        if observation == "policy":
            self.observation_space = spaces.Box(-np.inf, np.inf, (start,), np.float64)
        if self._kind == "drives":  # the controller's own model: the TCP from the measured and desired angles
            self._pin = _tcp_kinematics(base.description.robot.robot)
        self._hist: deque[np.ndarray] = deque(maxlen=max(self.history, 1))
        self._obs: np.ndarray | None = None

    # ------------------------------------------------------------------ observation
    def _errors(self, obs: np.ndarray, signals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(task-frame error, the current key signals for the history) — module docstring."""
        if self._kind == "drives":
            lay = self._layout
            model, data, fid = self._pin
            pin.framesForwardKinematics(model, data, obs[lay["q"]])
            p = data.oMf[fid].translation.copy()
            pin.framesForwardKinematics(model, data, obs[lay["q_d"]])
            error = p - data.oMf[fid].translation
            keys = [signals[0] - signals[1] if len(signals) >= 2 else 0.0]
            if self._wrist:
                keys.append(float(obs[lay["wrist_wrench"]][2]) - (signals[1] if len(signals) >= 2 else 0.0))
            return error, np.array(keys)
        base = self.env.unwrapped
        force_d = np.array([0.0, 0.0, base.task.force_n])
        error = force_d - obs[self._layout["force"]]
        return error, np.array([error[2], float(obs[self._layout["moment"]][1])])

    def _policy_obs(self, obs: np.ndarray, reset: bool) -> np.ndarray:
        if self.observation_mode == "env":
            return obs
        signals = self.expert.signals() if hasattr(self.expert, "signals") else np.zeros(0)
        error, keys = self._errors(obs, signals)
        if reset:
            self._hist.clear()
            for _ in range(self.history):
                self._hist.append(np.zeros(self._n_hist))
        history = np.concatenate(list(self._hist)) if self.history else np.zeros(0)
        out = np.concatenate((obs, signals, error, history))
        if self.history:
            self._hist.append(keys)
        return out

    # ------------------------------------------------------------------ gym API
    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        self._a_prev = np.zeros(self.action_space.shape, dtype=np.float32)
        return self._policy_obs(obs, reset=True), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        check = np.asarray(action, dtype=np.float64)
        if check.shape != self.action_space.shape or not np.isfinite(check).all():
            raise ValueError(f"residual action must be finite with shape {self.action_space.shape}, got {action}")
        a = np.minimum(np.maximum(np.asarray(action, dtype=np.float32), -1.0), 1.0)  # np.clip, without its overhead
        residual = self.scale * a
        total = 0.0
        force_terms, peak, pos, progress = 0.0, 0.0, 0.0, 0.0
        low, high = -1.0, 1.0
        for k in range(self.policy_period):
            command = np.minimum(np.maximum(self.expert(self._obs) + residual, low), high)
            obs, reward, terminated, truncated, info = self.env.step(command)
            self._obs = obs
            total += float(reward)
            x = info["force_err_n"] / self._force_scale
            force_terms += huber(x)
            peak = max(peak, abs(x))
            pos += info["pos_err_m"]
            progress += info["reward_progress"]
            if terminated or truncated:
                break
        n = k + 1
        info["residual_inner_steps"] = n
        if self.reward_mode == "residual":
            w = self.weights
            change = a - self._a_prev
            terms = (
                -w.w_force * force_terms / n,
                -w.w_peak * max(0.0, peak - 1.0),
                -w.w_pos * pos / n / 1e-3,
                progress,
                -w.w_size * float(a @ a) / a.size,
                -w.w_change * float(change @ change) / a.size,
            )
            if info.get("diverged"):
                terms = (terms[0], terms[1], terms[2], 0.0, terms[4], terms[5])
            total = 0.0
            for name, value in zip(REWARD_TERMS, terms):
                info[name] = value
                total += value
        self._a_prev = a
        return self._policy_obs(obs, reset=False), total, terminated, truncated, info


def _tcp_kinematics(robot: Any) -> tuple[Any, Any, int]:
    from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio

    model = build_pinocchio(robot)
    return model, model.createData(), model.getFrameId(TOOL_FRAME)
