"""The policy observation: what an expert acts on, laid out for a learner (docs/residual.md, docs/demonstrations.md).

The experts act on internal states the env's observation does not hold: the PUMA torque-split controller's force
estimate and force integral, the IRB140 controller's contact state machine and PI integrals. :class:`PolicyObservation`
builds, at each step, the env's observation, then the expert's internal signals (``expert.signals()``), the errors
in the task frame and a short history of the key error signals at the previous steps (what the errors are is the
robot interface's: ``env.unwrapped.interface.residual_features()``). Its :attr:`~PolicyObservation.layout` names
the slices ``env``, ``expert``, ``task_error`` and ``history``.

Two users, one build: :class:`fpgym.residual.wrapper.Residual` (a residual policy's observation) and
:class:`ExpertObserved`
(a policy that acts on the env's own action, e.g. a behaviour-cloned MLP, with an expert riding along as the filter
of the past whose signals it sees). The order is the wrapper's: the observation at step t holds the signals of the
expert's call on the observation of step t − 1 (zeros on the first step of an episode), and the expert is then
called on the observation of step t. So a dataset recorded with it (:func:`fpgym.learn.demonstrations.collect`) is
rebuilt online, value for value, by either.

This module imports no learner, no wrapper and no expert.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.residual.defaults import WRAPPER

PARTS = ("env", "expert", "task_error", "history")
"""The slices of the policy observation, in order."""
MAX_HISTORY = 100
"""The longest history a file may ask for (steps)."""
OBSERVATIONS = ("policy", "env")
"""What a residual policy observes (:class:`fpgym.residual.wrapper.Residual`): this policy observation, or the env's
own."""


class PolicyObservation:
    """The policy observation of an env and its expert (module docstring).

    Args:
        env: an fpgym env (any wrapper of one).
        expert: the expert whose ``signals()`` it reads (a plain callable without them: no signals).
        history: previous steps of the key error signals in the observation (>= 0).

    Raises:
        ValueError: a history outside 0..:data:`MAX_HISTORY`.
    """

    def __init__(self, env: gym.Env, expert: Any, history: int = WRAPPER["history"]) -> None:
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
        for name, size in zip(
            PARTS, (n_obs, self._zero_signals.size, self._features.n_error, self._n_keys * self.history)
        ):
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
            raise ValueError(
                f"this policy's expert rides along in the env it was built for, not in {name}: it was "
                "built for another env"
            )
        check = getattr(self.policy, "check_shapes", None)
        if check is not None:
            check((self.observation.size,), env.action_space, f"{name}'s policy observation")


class ExpertCorrected:
    """A residual policy acting on the env's own action: the expert acts, and the policy corrects it.

    What :class:`fpgym.residual.wrapper.Residual` does to a residual policy, as a policy ``obs → action`` on the bare
    env:
    every ``policy_period`` env steps it builds the policy observation (:class:`PolicyObservation`, at the same
    steps and with the same history as the wrapper) and asks the inner policy for its residual ``a ∈ [-1, 1]ⁿ``
    (clipped), held until the next policy step; at every env step the expert acts with the correction applied
    (:class:`fpgym.residual.corrector.Corrector`). So an episode of ``ExpertCorrected(env, policy, expert, ...)`` is the
    episode of ``policy`` in ``Residual(env, expert, ...)`` with the same settings, value for value (tested), and a
    zero policy is the expert. A behaviour-cloned residual (``fpgym.learn.dagger.run_residual``) acts through it.

    Args:
        env: the env it acts in (any wrapper of an fpgym env).
        policy: ``policy_obs → a`` (with ``check_shapes(obs_shape, action_space, name)``, as
            :class:`fpgym.policies.bc_policy.BCPolicy`, if it can be checked).
        expert: the expert it corrects (``fpgym.make_expert(env)`` and its options).
        scale: the residual authority (``None``: the space's default).
        space: the expert's residual space (``None``: its default).
        policy_period: env steps per policy step.
        history: the history's length (policy steps), as the policy was trained with.

    Attributes:
        last_policy_obs: the policy observation of the last policy step.
        residual: the residual it holds (float32, clipped).
        decided: whether the last call was a policy step (a new residual).
    """

    def __init__(
        self,
        env: gym.Env,
        policy: Callable[[np.ndarray], np.ndarray],
        expert: Any,
        scale: float | None = None,
        space: str | None = None,
        policy_period: int = WRAPPER["policy_period"],
        history: int = WRAPPER["history"],
    ) -> None:
        from fpgym.residual.corrector import Corrector

        if isinstance(policy_period, bool) or not isinstance(policy_period, int) or policy_period < 1:
            raise ValueError(f"policy_period must be a whole number >= 1, got {policy_period!r}")
        self.policy = policy
        self.expert = expert
        self.corrector = Corrector(expert, space, scale, int(np.prod(env.action_space.shape)))
        self.policy_period = policy_period
        self.observation = PolicyObservation(env, expert, history)
        self._base = env.unwrapped
        self.residual = np.zeros(self.corrector.space.size, dtype=np.float32)
        self._correction = self.corrector.correction(self.residual)
        self.last_policy_obs: np.ndarray | None = None
        self.decided = False

    @property
    def residual_shape(self) -> tuple[int]:
        """The residual's shape (the inner policy's action)."""
        return (self.corrector.space.size,)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        step = self._base.step_index
        self.decided = step % self.policy_period == 0
        if self.decided:
            policy_obs = self.observation(obs, reset=step == 0)
            self.last_policy_obs = policy_obs
            a = np.asarray(self.policy(policy_obs), dtype=np.float64)
            if a.shape != self.residual_shape or not np.isfinite(a).all():
                raise ValueError(f"the residual policy gave {a!r}: it must be finite of shape {self.residual_shape}")
            self.residual = np.minimum(np.maximum(a.astype(np.float32), -1.0), 1.0)
            self._correction = self.corrector.correction(self.residual)
        return self.corrector.act(obs, self._correction)

    def check(self, env: gym.Env) -> None:
        """Refuses (one line) another env than the one it was built for, and an inner policy that does not fit:
        its observation must be the policy observation's size, its action the residual space's."""
        name = env.unwrapped.spec.id if env.unwrapped.spec is not None else type(env.unwrapped).__name__
        if env.unwrapped is not self._base:
            raise ValueError(f"this residual policy corrects the expert of the env it was built for, not {name}")
        check = getattr(self.policy, "check_shapes", None)
        if check is not None:
            from gymnasium import spaces

            box = spaces.Box(-1.0, 1.0, self.residual_shape, np.float32)
            trained = dict(getattr(self.policy, "info", {}).get("env_kwargs") or {})
            trained.pop("randomize", None)
            try:
                check((self.observation.size,), box, f"{name}'s policy observation and residual")
            except ValueError as exc:
                raise ValueError(f"{exc} (its env kwargs were {trained})" if trained else str(exc)) from None


__all__ = ["MAX_HISTORY", "PARTS", "ExpertCorrected", "ExpertObserved", "PolicyObservation"]
