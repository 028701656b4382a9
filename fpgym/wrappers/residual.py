"""Residual actions on top of an expert, in a residual space the expert offers, with the observation and the
reward a residual policy needs.

**Action**: the policy's ``a ∈ [-1, 1]ⁿ`` is the correction ``scale · a · units`` in one of the expert's residual
spaces (:class:`fpgym.experts.ResidualSpace`; ``space=None``: its default): the PUMA expert offers ``"action"``
(added to its six normalised voltages, then clipped); the IRB140 expert ``"task"`` (corrections of its force set
point, its position and orientation commands and its gains: :data:`fpgym.experts.SURFACE_SPACE`,
:data:`fpgym.experts.INSERT_SPACE`) and ``"action"`` (added to its joint targets). The wrapper asks the expert;
it does not know the robot.

**Observation** (``observation="policy"``, the default; ``"env"`` passes the env's own): the env's observation,
then the expert's internal signals (``expert.signals()``: the PUMA's current-based force estimate, desired force,
force integral and action; the IRB140's state-machine state, force and moment integrals, its last correction of
the planned pose and its action), the errors in the task frame, and a short history of the key error signals at
the previous policy steps — what a policy needs to see the expert's bias (e.g. the force offset a link-mass
mismatch causes). What the errors are is the robot interface's (``env.unwrapped.interface.residual_features()``):

* PUMA drives: the TCP's offset from the planned point, from the controller's own forward kinematics of α and α_d
  (world x, y, z) [m]; history: F̂ − F_d [N] and, with a wrist sensor (``wrist_sensor=True``), its normal
  reading − F_d [N].
* IRB140 link: the wrist reading minus the set point in the sensor frame, f − F_d [N] and μ − 0 [N·m]; history:
  the same six at the previous policy steps.

:attr:`Residual.policy_layout` names the slices; the build is
:class:`fpgym.policies.observation.PolicyObservation`'s (the expert's signals are zeros on an episode's first step,
before its first call). The features are in SI units, not normalised: wrap the vector env in SB3's
``VecNormalize`` (``fpgym.learn.rl_training`` does, and saves its statistics with the model).

**Reward** (``reward="residual"``, the default; ``"env"``: the sum of the env's rewards over the policy step), per
policy step, O(1), every term in ``info`` (``residual_reward_*``, adding up to the reward exactly): with
``x = force_err_n / force_scale_n`` (``ResidualReward.force_scale_n``; ``None``: the task's scale, 10 N PUMA,
0.5 N IRB140) at each inner step,

* ``residual_reward_force = −w_force · mean(huber(x))`` (quadratic below 1, linear above),
* ``residual_reward_peak = −w_peak · max(0, max|x| − 1)`` (peaks beyond one scale),
* ``residual_reward_pos = −w_pos · mean(pos_err_m) / 1 mm`` (the task-frame position error, e1; the insertion's
  lateral offset),
* ``residual_reward_progress = sum(reward_progress)`` of the env (burr removed, depth gained),
* ``residual_reward_size = −w_size · mean(a²)`` and ``residual_reward_change = −w_change · mean((a − a_prev)²)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fpgym.policies.observation import OBSERVATIONS, REWARDS, PolicyObservation  # noqa: F401 (the wrapper's too)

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
        force_scale_n: the force error of one unit of x [N] (``None``: the task's ``force_scale_n``; train.py's
            IRB140 default is 0.05 N, about twice the expert's ``train``-level e3 RMS: at the task's 0.5 N the
            force terms of a residual that doubles the expert's error are ≈ 10⁻³ per step, below SAC's entropy
            bonus, and the policy drifts).
    """

    w_force: float = 1.0
    w_peak: float = 1.0
    w_pos: float = 0.1
    w_size: float = 0.05
    w_change: float = 0.1
    force_scale_n: float | None = None


def huber(x: float) -> float:
    """Huber loss with δ = 1: x²/2 below 1, |x| − 1/2 above."""
    ax = abs(x)
    return 0.5 * x * x if ax <= 1.0 else ax - 0.5


class Residual(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A residual policy's env: the policy outputs ``a ∈ [-1, 1]ⁿ``, the expert acts with the correction
    ``scale · a · units`` in one of its residual spaces (module docstring; ``"action"`` spaces:
    ``clip(expert(obs) + scale·a, −1, 1)``). With ``a = 0`` the env's rollout is bit-identical to the expert's.

    The policy may act slower than the expert: each wrapper step holds ``a`` for ``policy_period`` inner env
    steps, with the expert recomputed at every inner step (e.g. 10 → a 100 Hz policy over the PUMA's 1 kHz
    loop). ``info`` is the last inner step's, with ``residual_inner_steps`` and the reward terms.

    Args:
        env: an fpgym env.
        expert: ``obs → action`` (with ``signals()``, and ``residual_space(name)`` / ``act(obs, correction,
            space)`` if it offers residual spaces: :class:`fpgym.experts.Correctable`; a plain callable offers
            only ``"action"``), or a classical controller's name (:data:`fpgym.policies.registry.EXPERTS`, e.g.
            ``"expert-wrist"``); default ``fpgym.make_expert(env)``.
        scale: residual authority, in the space's units (``None``: the space's ``default_scale``; at most its
            ``max_scale``).
        policy_period: inner env steps per policy step.
        observation: ``"policy"`` (module docstring) or ``"env"`` (the env's observation).
        history: previous policy steps in the observation's history.
        reward: ``"residual"`` (module docstring) or ``"env"`` (the sum of the inner env rewards).
        weights: the residual reward's weights (a :class:`ResidualReward` or a dict of its fields).
        space: the expert's residual space, by name (``None``: its default).

    Raises:
        ValueError: an unknown expert name, a space the expert does not offer, a scale outside [0, max_scale],
            a bad policy period, history, observation or reward.
    """

    def __init__(
        self,
        env: gym.Env,
        expert: Callable[[np.ndarray], np.ndarray] | str | None = None,
        scale: float | None = None,
        policy_period: int = 1,
        observation: str = "policy",
        history: int = 3,
        reward: str = "residual",
        weights: ResidualReward | dict[str, float] = ResidualReward(),
        space: str | None = None,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, expert=expert, scale=scale, policy_period=policy_period,
                                                 observation=observation, history=history, reward=reward,
                                                 weights=weights, space=space)
        super().__init__(env)
        if isinstance(weights, dict):  # e.g. from a YAML file (the RL Zoo's env_wrapper kwargs)
            weights = ResidualReward(**weights)
        if expert is None or isinstance(expert, str):
            from fpgym.experts import make_expert
            from fpgym.policies.registry import EXPERTS as NAMED

            name = expert or "expert"
            if name not in NAMED:
                from fpgym.validation import unknown_choice

                raise ValueError(unknown_choice("expert", name, sorted(NAMED)))
            expert = make_expert(env, **NAMED[name])
        from fpgym.experts import Corrector

        self.corrector = Corrector(expert, space, scale, int(np.prod(env.action_space.shape)))
        self.residual_space = self.corrector.space
        self.scale = self.corrector.scale
        if int(policy_period) < 1 or int(history) < 0:
            raise ValueError(f"policy_period must be >= 1 and history >= 0, got {policy_period}, {history}")
        if observation not in OBSERVATIONS or reward not in REWARDS:
            raise ValueError(f"observation must be one of {OBSERVATIONS} and reward one of {REWARDS}")
        self.expert = expert
        self.policy_period = int(policy_period)
        self.observation_mode, self.reward_mode, self.weights = observation, reward, weights
        self.history = int(history)
        base = env.unwrapped
        self._force_scale = float(base.task.spec.force_scale_n if weights.force_scale_n is None
                                  else weights.force_scale_n)
        if not (self._force_scale > 0 and math.isfinite(self._force_scale)):
            raise ValueError(f"weights.force_scale_n must be finite and > 0, got {weights.force_scale_n}")
        n = self.residual_space.size
        self.action_space = spaces.Box(-1.0, 1.0, (n,), np.float32)
        self._a_prev = np.zeros(n, dtype=np.float32)
        self._observation = PolicyObservation(env, expert, self.history)
        self.policy_layout: dict[str, slice] = self._observation.layout
        if observation == "policy":
            self.observation_space = spaces.Box(-np.inf, np.inf, (self._observation.size,), np.float64)
        self._obs: np.ndarray | None = None

    # ------------------------------------------------------------------ observation
    def _policy_obs(self, obs: np.ndarray, reset: bool) -> np.ndarray:
        return obs if self.observation_mode == "env" else self._observation(obs, reset)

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
        correction = self.corrector.correction(a)
        total = 0.0
        force_terms, peak, pos, progress = 0.0, 0.0, 0.0, 0.0
        act = self.corrector.act
        for k in range(self.policy_period):
            command = act(self._obs, correction)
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
