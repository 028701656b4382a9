"""A behaviour-cloned policy: an MLP ``obs → action`` in NumPy, saved as one ``.npz`` (what
:func:`fpgym.learn.bc_training.train` returns; docs/demonstrations.md).

The file holds the network's weights as NumPy arrays and the observation and action standardisation
(:meth:`BCPolicy.save`, :meth:`BCPolicy.load`): acting needs neither torch nor Minari, and costs a few
microseconds per step, so a policy runs inside the PUMA's 1 kHz loop. Evaluation loads it from here (the policy
registry's ``.npz`` kind, :mod:`fpgym.policies.registry`) without importing the trainer.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

ACTIVATIONS = ("relu", "tanh")
OBS_CLIP = 10.0
FORMAT = 1


class BCPolicy:
    """An MLP policy ``obs → action`` in NumPy (what :func:`fpgym.learn.bc_training.train` returns).

    Args:
        layers: ``(W, b)`` per layer, ``W`` of shape (inputs, outputs).
        obs_mean, obs_std: the observation standardisation.
        act_mean, act_std: the action standardisation (the network outputs standardised actions).
        low, high: the action space's bounds (actions are clipped to them).
        activation: the hidden layers' activation.
        info: what it was trained on and how (``env_id``, ``env_kwargs``, ``datasets``, ``config``, ``loss``, ...).
    """

    def __init__(self, layers: Sequence[tuple[np.ndarray, np.ndarray]], obs_mean: np.ndarray, obs_std: np.ndarray,
                 act_mean: np.ndarray, act_std: np.ndarray, low: np.ndarray, high: np.ndarray,
                 activation: str = "relu", info: dict[str, Any] | None = None) -> None:
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {ACTIVATIONS}, got {activation!r}")
        self.layers = [(np.asarray(w, dtype=np.float64), np.asarray(b, dtype=np.float64)) for w, b in layers]
        self.obs_mean, self.obs_inv_std = np.asarray(obs_mean, np.float64), 1.0 / np.asarray(obs_std, np.float64)
        self.act_mean, self.act_std = np.asarray(act_mean, np.float64), np.asarray(act_std, np.float64)
        self.low, self.high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        self.activation = activation
        self.info = dict(info or {})
        self._act: Callable[[np.ndarray], np.ndarray] = (lambda z: np.maximum(z, 0.0)) if activation == "relu" \
            else np.tanh

    @property
    def obs_shape(self) -> tuple[int, ...]:
        """The observation shape it takes."""
        return self.obs_mean.shape

    @property
    def action_shape(self) -> tuple[int, ...]:
        """The action shape it returns."""
        return self.act_mean.shape

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        z = np.clip((np.asarray(obs, dtype=np.float64) - self.obs_mean) * self.obs_inv_std, -OBS_CLIP, OBS_CLIP)
        last = len(self.layers) - 1
        for k, (w, b) in enumerate(self.layers):
            z = z @ w + b
            if k < last:
                z = self._act(z)
        action = (self.act_mean + self.act_std * z).astype(np.float32)
        return np.minimum(np.maximum(action, self.low), self.high)

    def check(self, env: gym.Env) -> None:
        """Refuses (one line, naming both) an env whose observation or action shape is not the policy's."""
        have = (tuple(env.observation_space.shape), tuple(env.action_space.shape))
        if have != (self.obs_shape, self.action_shape):
            name = env.unwrapped.spec.id if env.unwrapped.spec is not None else type(env.unwrapped).__name__
            raise ValueError(f"the BC policy takes observations {self.obs_shape} and returns actions "
                             f"{self.action_shape}, but {name} has {have[0]} and {have[1]}: it was trained on "
                             "another env")

    def save(self, path: str) -> str:
        """Writes the policy to ``path`` (``.npz``; the folder is created) and returns the path."""
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        arrays: dict[str, np.ndarray] = {"obs_mean": self.obs_mean, "obs_std": 1.0 / self.obs_inv_std,
                                         "act_mean": self.act_mean, "act_std": self.act_std, "low": self.low,
                                         "high": self.high}
        for k, (w, b) in enumerate(self.layers):
            arrays[f"w{k}"], arrays[f"b{k}"] = w, b
        meta = {"format": FORMAT, "layers": len(self.layers), "activation": self.activation, "info": self.info}
        with open(path, "wb") as f:
            np.savez(f, meta=np.array(json.dumps(meta, default=_json_default)), **arrays)
        return path

    @classmethod
    def load(cls, path: str) -> "BCPolicy":
        """A policy :meth:`save` wrote."""
        with np.load(path) as data:
            meta = json.loads(str(data["meta"]))
            if meta.get("format") != FORMAT:
                raise ValueError(f"{path} is not a BC policy of format {FORMAT}")
            layers = [(data[f"w{k}"], data[f"b{k}"]) for k in range(int(meta["layers"]))]
            return cls(layers, data["obs_mean"], data["obs_std"], data["act_mean"], data["act_std"], data["low"],
                       data["high"], meta["activation"], meta["info"])


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    if isinstance(value, (tuple, set)):
        return list(value)
    return str(value)


__all__ = ["ACTIVATIONS", "FORMAT", "OBS_CLIP", "BCPolicy"]
