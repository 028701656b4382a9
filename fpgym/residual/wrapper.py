"""Residual actions on top of an expert, in a residual space the expert offers, with the observation and the
reward a residual policy needs.

**Action**: the policy's ``a ∈ [-1, 1]ⁿ`` is the correction ``scale · a · units`` in one of the expert's residual
spaces (:class:`fpgym.residual.space.ResidualSpace`; ``space=None``: its default): the PUMA expert offers ``"action"``
(added to its six normalised voltages, then clipped); the IRB140 expert ``"task"`` (corrections of its force set
point, its position and orientation commands and its gains: :data:`fpgym.residual.space.SURFACE_SPACE`,
:data:`fpgym.residual.space.INSERT_SPACE`) and ``"action"`` (added to its joint targets). The wrapper asks the expert;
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
:class:`fpgym.residual.observation.PolicyObservation`'s (the expert's signals are zeros on an episode's first step,
before its first call). The features are in SI units, not normalised: wrap the vector env in SB3's
``VecNormalize`` (``fpgym.learn.rl_training`` does, and saves its statistics with the model).

**Reward** (``reward="residual"``, the default; ``"env"``: the sum of the env's rewards over the policy step):
:mod:`fpgym.residual.reward`, every term in ``info`` (``residual_reward_*``, adding up to the reward exactly).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fpgym.residual.defaults import WRAPPER
from fpgym.residual.observation import OBSERVATIONS, PolicyObservation
from fpgym.residual.reward import REWARD_TERMS, REWARDS, ResidualReward, huber, reward_terms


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
            space)`` if it offers residual spaces: :class:`fpgym.residual.corrector.Correctable`; a plain callable
            offers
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
        policy_period: int = WRAPPER["policy_period"],
        observation: str = WRAPPER["observation"],
        history: int = WRAPPER["history"],
        reward: str = WRAPPER["reward"],
        weights: ResidualReward | dict[str, float] = ResidualReward(),
        space: str | None = None,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self,
            expert=expert,
            scale=scale,
            policy_period=policy_period,
            observation=observation,
            history=history,
            reward=reward,
            weights=weights,
            space=space,
        )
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
        from fpgym.residual.corrector import Corrector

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
        self._force_scale = float(
            base.task.spec.force_scale_n if weights.force_scale_n is None else weights.force_scale_n
        )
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
            terms = reward_terms(
                self.weights, force_terms, peak, pos, progress, a, a - self._a_prev, n, bool(info.get("diverged"))
            )
            total = 0.0
            for name, value in zip(REWARD_TERMS, terms):
                info[name] = value
                total += value
        self._a_prev = a
        return self._policy_obs(obs, reset=False), total, terminated, truncated, info
