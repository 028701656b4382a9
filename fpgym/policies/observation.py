"""The policy observation: what an expert acts on, laid out for a learner (docs/residual.md, docs/demonstrations.md).

The experts act on internal states the env's observation does not hold: the PUMA torque-split controller's force
estimate and force integral, the IRB140 controller's contact state machine and PI integrals. :class:`PolicyObservation`
builds, at each step, the env's observation, then the expert's internal signals (``expert.signals()``), the errors
in the task frame and a short history of the key error signals at the previous steps (what the errors are is the
robot interface's: ``env.unwrapped.interface.residual_features()``). Its :attr:`~PolicyObservation.layout` names
the slices ``env``, ``expert``, ``task_error`` and ``history``.

Two users, one build: :class:`fpgym.wrappers.Residual` (a residual policy's observation) and :class:`ExpertObserved`
(a policy that acts on the env's own action, e.g. a behaviour-cloned MLP, with an expert riding along as the filter
of the past whose signals it sees). The order is the wrapper's: the observation at step t holds the signals of the
expert's call on the observation of step t − 1 (zeros on the first step of an episode), and the expert is then
called on the observation of step t. So a dataset recorded with it (:func:`fpgym.learn.demonstrations.collect`) is
rebuilt online, value for value, by either.

This module imports no learner and no wrapper.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

PARTS = ("env", "expert", "task_error", "history")
"""The slices of the policy observation, in order."""
MAX_HISTORY = 100
"""The longest history a file may ask for (steps)."""


class PolicyObservation:
    """The policy observation of an env and its expert (module docstring).

    Args:
        env: an fpgym env (any wrapper of one).
        expert: the expert whose ``signals()`` it reads (a plain callable without them: no signals).
        history: previous steps of the key error signals in the observation (>= 0).

    Raises:
        ValueError: a history outside 0..:data:`MAX_HISTORY`.
    """

    def __init__(self, env: gym.Env, expert: Any, history: int = 3) -> None:
        if isinstance(history, bool) or not 0 <= int(history) <= MAX_HISTORY:
            raise ValueError(f"history must be a whole number in 0..{MAX_HISTORY}, got {history!r}")
        self.expert = expert
        self.history = int(history)
        self._signals: Callable[[], np.ndarray] | None = getattr(expert, "signals", None)
        n_obs = int(np.prod(env.observation_space.shape))
        self._zero_signals = np.zeros(len(self._signals()) if self._signals is not None else 0)
        self._features = env.unwrapped.interface.residual_features()
        self._n_keys = self._features.n_keys
        self.layout: dict[str, slice] = {}
        start = 0
        for name, size in zip(PARTS, (n_obs, self._zero_signals.size, self._features.n_error,
                                      self._n_keys * self.history)):
            self.layout[name] = slice(start, start + size)
            start += size
        self.size = start
        self._hist: deque[np.ndarray] = deque(maxlen=max(self.history, 1))

    def names(self) -> dict[str, list[int]]:
        """The layout as ``{part: [start, stop]}`` (JSON, for a dataset's metadata)."""
        return {name: [part.start, part.stop] for name, part in self.layout.items()}

    def __call__(self, obs: np.ndarray, reset: bool) -> np.ndarray:
        """The policy observation of the env's ``obs`` (``reset``: the first of an episode: no signals yet, the
        history cleared)."""
        if reset:
            self._hist.clear()
            for _ in range(self.history):
                self._hist.append(np.zeros(self._n_keys))
        signals = self._zero_signals if reset or self._signals is None else self._signals()
        error, keys = self._features(obs, signals)
        history = np.concatenate(list(self._hist)) if self.history else np.zeros(0)
        out = np.concatenate((obs, signals, error, history))
        if self.history:
            self._hist.append(keys)
        return out


class ExpertObserved:
    """A policy on the policy observation, acting on the env's own action, with an expert riding along.

    At each call on the env's observation it builds the policy observation (:class:`PolicyObservation`), then calls
    the expert on the observation — which advances its internal state and gives its action, kept as
    :attr:`expert_action` (the online teacher's label of this step: DAgger's) — and returns the inner policy's action
    on the policy observation. The expert's action is not applied. An episode starts where the env's
    ``step_index`` is 0.

    Args:
        env: the env it acts in (any wrapper of an fpgym env).
        policy: ``policy_obs → action`` (with ``check_shapes(obs_shape, action_space, name)``, as
            :class:`fpgym.policies.bc_policy.BCPolicy`, if it can be checked).
        expert: the expert riding along (``fpgym.make_expert(env)`` and its options).
        history: the history's length (steps), as the policy was trained with.
    """

    def __init__(self, env: gym.Env, policy: Callable[[np.ndarray], np.ndarray], expert: Any, history: int) -> None:
        self.policy = policy
        self.expert = expert
        self.observation = PolicyObservation(env, expert, history)
        self._base = env.unwrapped
        self.expert_action: np.ndarray | None = None
        self.queries = 0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        policy_obs = self.observation(obs, reset=self._base.step_index == 0)
        self.expert_action = np.asarray(self.expert(obs))
        self.queries += 1
        self.last_policy_obs = policy_obs
        return self.policy(policy_obs)

    def check(self, env: gym.Env) -> None:
        """Refuses (one line) another env than the one it was built for (its expert's), and an env the inner policy
        does not fit: its observation must be the policy observation's size, its actions the env's."""
        name = env.unwrapped.spec.id if env.unwrapped.spec is not None else type(env.unwrapped).__name__
        if env.unwrapped is not self._base:
            raise ValueError(f"this policy's expert rides along in the env it was built for, not in {name}: it was "
                             "built for another env")
        check = getattr(self.policy, "check_shapes", None)
        if check is not None:
            check((self.observation.size,), env.action_space, f"{name}'s policy observation")


__all__ = ["MAX_HISTORY", "PARTS", "ExpertObserved", "PolicyObservation"]
