"""Residual actions on top of an expert: ``action = clip(expert(obs) + scale·a)``."""

from __future__ import annotations

import math
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class Residual(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A residual policy's env: the policy outputs ``a ∈ [-1, 1]ⁿ``, the env receives
    ``clip(expert(obs) + scale·a, −1, 1)``. With ``a = 0`` the rollout is bit-identical to the expert's.

    The policy may act slower than the expert: each wrapper step holds ``a`` for ``policy_period`` inner env
    steps, with the expert recomputed at every inner step (e.g. 10 → a 100 Hz policy over the PUMA's 1 kHz
    loop). The reward is the sum of the inner rewards; ``info`` is the last inner step's, with
    ``residual_inner_steps``.

    Args:
        env: an fpgym env.
        expert: ``obs → action`` (default ``fpgym.make_expert(env)``).
        scale: residual authority, in normalised action units.
        policy_period: inner env steps per policy step.
    """

    def __init__(
        self,
        env: gym.Env,
        expert: Callable[[np.ndarray], np.ndarray] | None = None,
        scale: float = 0.1,
        policy_period: int = 1,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, expert=expert, scale=scale, policy_period=policy_period)
        super().__init__(env)
        if expert is None:
            from fpgym.experts import make_expert

            expert = make_expert(env)
        if scale < 0 or policy_period < 1:
            raise ValueError("scale must be >= 0 and policy_period >= 1")
        self.expert = expert
        self.scale = float(scale)
        self.policy_period = int(policy_period)
        shape = env.action_space.shape
        self.action_space = spaces.Box(-1.0, 1.0, shape, np.float32)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        check = np.asarray(action, dtype=np.float64)
        if check.shape != self.action_space.shape or not math.isfinite(check @ check):
            raise ValueError(f"residual action must be finite with shape {self.action_space.shape}, got {action}")
        a = np.asarray(action, dtype=np.float32)
        residual = self.scale * np.minimum(np.maximum(a, -1.0), 1.0)  # np.clip, without its overhead
        total = 0.0
        low, high = -1.0, 1.0
        for k in range(self.policy_period):
            command = np.minimum(np.maximum(self.expert(self._obs) + residual, low), high)
            obs, reward, terminated, truncated, info = self.env.step(command)
            self._obs = obs
            total += float(reward)
            if terminated or truncated:
                break
        info["residual_inner_steps"] = k + 1
        return obs, total, terminated, truncated, info
