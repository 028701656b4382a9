"""Behaviour cloning from expert demonstrations (extras ``offline`` and ``train``; behind ``baselines/train_bc.py``).

:func:`train` fits an MLP ``obs → action`` by mean-squared error on the transitions of Minari datasets
(:mod:`fpgym.datasets`): observations standardised with the data's mean and standard deviation (clipped to ±10
standard deviations, as SB3's ``VecNormalize``), actions standardised the same way (the PUMA's voltages are a few
hundredths of the range: an unscaled MSE would hardly see them), Adam with a cosine-decayed learning rate, one
torch thread by default. The result is a :class:`BCPolicy`: the network's weights as NumPy arrays and the
normalisation, saved as one ``.npz`` (:meth:`BCPolicy.save`, :meth:`BCPolicy.load`) — acting needs neither torch nor
Minari, and costs a few microseconds per step, so a policy runs inside the PUMA's 1 kHz loop.

:func:`fpgym.evaluation.rollout` and :func:`fpgym.evaluation.run_jobs` take a saved policy's ``.npz`` path as a
policy name (and :func:`rollout` a policy object), so BC rows and the expert's are the same rows and go through
:func:`fpgym.benchmark.summarize` together.

A BC policy sees only the observation: the experts' internal states (the torque-split controller's correction
units and force integral, the IRB140's state machine and PI integrals) are not in it, and nothing corrects the
drift away from the demonstrated states — the classic compounding error of behaviour cloning. The table in the
README says how far that gets on each id.

Torch is imported only inside :func:`train`.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np

ACTIVATIONS = ("relu", "tanh")
OBS_CLIP = 10.0
FORMAT = 1


@dataclass
class BCConfig:
    """Behaviour-cloning settings.

    Attributes:
        hidden: hidden layer widths.
        activation: ``"relu"`` or ``"tanh"``.
        steps: gradient steps (> 0).
        batch_size: transitions per step.
        learning_rate: Adam's initial learning rate (cosine decay to 0 over ``steps``).
        weight_decay: Adam's L2 weight decay.
        seed: torch's and the minibatch sampler's seed.
        torch_threads: torch's threads (1: on 2 cores shared with the envs, more threads are slower).
    """

    hidden: tuple[int, ...] = (256, 256)
    activation: str = "relu"
    steps: int = 4000
    batch_size: int = 256
    learning_rate: float = 1e-3
    weight_decay: float = 0.0
    seed: int = 0
    torch_threads: int = 1

    def __post_init__(self) -> None:
        self.hidden = tuple(int(n) for n in self.hidden)
        if not self.hidden or min(self.hidden) < 1:
            raise ValueError(f"hidden must be one or more positive widths, got {self.hidden}")
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {ACTIVATIONS}, got {self.activation!r}")
        for name in ("steps", "batch_size", "torch_threads"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not (self.learning_rate > 0 and math.isfinite(self.learning_rate)) or self.weight_decay < 0:
            raise ValueError("learning_rate must be finite and > 0, weight_decay >= 0")


def _standardise(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation per column (a constant column gets 1: it carries no information to scale)."""
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    std = np.where(std > 1e-8 * np.maximum(np.abs(mean), 1.0), std, 1.0)
    return mean, std


class BCPolicy:
    """An MLP policy ``obs → action`` in NumPy (what :func:`train` returns).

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
            raise ValueError(f"the BC policy takes observations {self.obs_shape} and returns actions {self.action_shape}, "
                             f"but {name} has {have[0]} and {have[1]}: it was trained on another env")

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


def train(datasets: Any, config: BCConfig | None = None, progress: Callable[[int, float], None] | None = None) -> BCPolicy:
    """Fits a :class:`BCPolicy` on the transitions of Minari datasets (module docstring).

    Args:
        datasets: a ``minari.MinariDataset`` or several, of the same env (:func:`fpgym.datasets.collect`'s, or any
            Minari dataset with a Box observation and action space).
        config: the settings (default :class:`BCConfig`).
        progress: called as ``progress(step, loss)`` every 10 % of the steps (``loss``: the minibatch MSE in
            standardised action units).

    Returns:
        The policy; ``policy.info`` records the datasets, their env (from their ``fpgym`` metadata, if they have it),
        the settings, the final MSE over all transitions and the training time [s].
    """
    import torch

    from fpgym.datasets import transitions

    cfg = config or BCConfig()
    datasets = [datasets] if not isinstance(datasets, (list, tuple)) else list(datasets)
    if not datasets:
        raise ValueError("no datasets to learn from")
    spaces = {(tuple(d.observation_space.shape), tuple(d.action_space.shape)) for d in datasets}
    if len(spaces) != 1:
        raise ValueError(f"the datasets' observation and action shapes differ: {sorted(spaces)}")
    records = [d.storage.metadata.get("fpgym") for d in datasets]
    env_ids = {r["env_id"] for r in records if isinstance(r, dict)}
    if len(env_ids) > 1:
        raise ValueError(f"the datasets come from different envs: {sorted(env_ids)}")
    obs, act = transitions(datasets)
    obs_mean, obs_std = _standardise(obs)
    act_mean, act_std = _standardise(act.astype(np.float64))
    x = np.clip((obs - obs_mean) / obs_std, -OBS_CLIP, OBS_CLIP)
    y = (act - act_mean) / act_std

    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.torch_threads)
    try:
        torch.manual_seed(cfg.seed)
        rng = np.random.default_rng(cfg.seed)
        widths = (x.shape[1], *cfg.hidden, y.shape[1])
        modules: list[torch.nn.Module] = []
        for k in range(len(widths) - 1):
            modules.append(torch.nn.Linear(widths[k], widths[k + 1]))
            if k < len(widths) - 2:
                modules.append(torch.nn.ReLU() if cfg.activation == "relu" else torch.nn.Tanh())
        net = torch.nn.Sequential(*modules)
        optim = torch.optim.Adam(net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay)
        schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optim, T_max=cfg.steps)
        xt, yt = torch.from_numpy(x.astype(np.float32)), torch.from_numpy(y.astype(np.float32))
        batch = min(cfg.batch_size, len(x))
        every = max(cfg.steps // 10, 1)
        started = time.perf_counter()
        for step in range(1, cfg.steps + 1):
            idx = torch.from_numpy(rng.integers(0, len(x), batch))
            loss = torch.mean((net(xt[idx]) - yt[idx]) ** 2)
            optim.zero_grad()
            loss.backward()
            optim.step()
            schedule.step()
            if progress is not None and (step % every == 0 or step == cfg.steps):
                progress(step, loss.item())
        seconds = time.perf_counter() - started
        with torch.no_grad():
            final = float(torch.mean((net(xt) - yt) ** 2))
        linears = [m for m in net if isinstance(m, torch.nn.Linear)]
        layers = [(m.weight.detach().numpy().T.astype(np.float64), m.bias.detach().numpy().astype(np.float64))
                  for m in linears]
    finally:
        torch.set_num_threads(threads)
    first = records[0] if isinstance(records[0], dict) else {}
    kwargs = {k: v for k, v in first.get("env_kwargs", {}).items() if k != "randomize"}
    info = {"env_id": first.get("env_id"), "env_kwargs": kwargs, "datasets": [d.id for d in datasets],
            "levels": sorted({r["level"] for r in records if isinstance(r, dict)}), "transitions": int(len(x)),
            "config": asdict(cfg), "loss": final, "train_seconds": seconds}
    info = json.loads(json.dumps(info, default=_json_default))  # as save() writes and load() reads it
    space = datasets[0].action_space
    return BCPolicy(layers, obs_mean, obs_std, act_mean, act_std, space.low, space.high, cfg.activation, info)


def rollout(policy: Callable[[np.ndarray], np.ndarray], env_id: str, seed: int, env_kwargs: dict[str, Any] | None = None,
            label: str = "bc") -> dict[str, Any]:
    """One seeded episode of ``policy`` as :func:`fpgym.evaluation.rollout` runs it (the env in
    :class:`fpgym.wrappers.Scorecard`, a :class:`BCPolicy` checked against the env first); returns its row (the
    scorecard plus ``env``, ``policy`` = ``label``, ``seed``, ``return``) with ``randomize``. A saved policy's path
    goes to :func:`fpgym.evaluation.run_jobs` like any named policy."""
    from fpgym.evaluation import rollout as evaluation_rollout

    kwargs = dict(env_kwargs or {})
    row, _ = evaluation_rollout(env_id, policy, int(seed), kwargs, label=label)
    return {**row, "randomize": kwargs.get("randomize", "none")}


__all__ = ["BCConfig", "BCPolicy", "rollout", "train"]
