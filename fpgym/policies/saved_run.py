"""A saved run: ``model.zip`` with how it was trained beside it, ``run.json`` and ``obs_norm.npz``.

``run.json`` holds the env id and kwargs, the wrapper settings (residual or from scratch, scale, policy period,
observation, history, reward), the algorithm and the training settings; ``obs_norm.npz`` the observation
normalisation (SB3 ``VecNormalize``'s running mean and variance, clip and epsilon). :func:`load_run` reads the
policy (:class:`RunPolicy`: the model with its normalisation); :func:`fpgym.eval.run_env.make_run_env` rebuilds the
env it was trained in, so ``baselines/evaluate.py --policy run/model.zip`` scores a residual model as a residual
over its expert — and refuses, in one line, a model whose observation space does not fit the env it is given.

This module is the run folder's format, read and written: it imports no env, wrapper or trainer (the trainers
write their runs with :func:`save_run`), and neither torch nor stable-baselines3 until a model is loaded. The
expert a run names is checked where the name is looked up (:mod:`fpgym.policies.registry`).
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

RUN_FILE = "run.json"
NORM_FILE = "obs_norm.npz"
MODEL_FILE = "model.zip"
FORMAT = 1


@dataclass(frozen=True)
class RunSpec:
    """How a model was trained (``run.json``).

    Attributes:
        env: the env id.
        env_kwargs: its kwargs (the training randomisation level included as ``randomize``).
        algo: ``"sac"``, ``"td3"`` or ``"ppo"``.
        residual: the policy's action is a residual over the expert (else: the whole action, a zero expert).
        expert: the classical controller the residual is over, by name (:data:`fpgym.policies.registry.EXPERTS`:
            ``"expert"``, ``"expert-wrist"``, ...; runs written before this field: ``"expert"``).
        scale: residual authority (from scratch: 1).
        policy_period: env steps per policy step.
        observation, history, reward: the :class:`fpgym.wrappers.Residual` settings.
        obs_shape: the policy's observation shape.
        extra: training settings (seed, timesteps, network, ...), for the record.
        space: the expert's residual space the policy acts in (:class:`fpgym.experts.ResidualSpace`; runs written
            before this field: ``"action"``, the only one there was).
        reward_force_scale_n: the residual reward's force scale (``ResidualReward.force_scale_n``; ``None``: the
            task's).
    """

    env: str
    env_kwargs: dict[str, Any]
    algo: str
    residual: bool
    scale: float
    policy_period: int
    observation: str = "policy"
    history: int = 3
    reward: str = "residual"
    obs_shape: tuple[int, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)
    expert: str = "expert"
    space: str = "action"
    reward_force_scale_n: float | None = None

    def to_json(self) -> dict[str, Any]:
        """The JSON record."""
        return {"format": FORMAT, "env": self.env, "env_kwargs": self.env_kwargs, "algo": self.algo,
                "residual": self.residual, "scale": self.scale, "policy_period": self.policy_period,
                "observation": self.observation, "history": self.history, "reward": self.reward,
                "obs_shape": list(self.obs_shape), "extra": self.extra, "expert": self.expert,
                "space": self.space, "reward_force_scale_n": self.reward_force_scale_n}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "RunSpec":
        """From a :meth:`to_json` record."""
        keys = ("env", "env_kwargs", "algo", "residual", "scale", "policy_period", "observation", "history",
                "reward", "extra")
        return cls(**{k: data[k] for k in keys}, obs_shape=tuple(data["obs_shape"]),
                   expert=data.get("expert", "expert"), space=data.get("space", "action"),
                   reward_force_scale_n=data.get("reward_force_scale_n"))


def save_run(folder: str, spec: RunSpec, obs_rms: Any = None, clip_obs: float = 10.0, epsilon: float = 1e-8) -> None:
    """Writes ``run.json`` (and ``obs_norm.npz`` from a VecNormalize's ``obs_rms``) into ``folder``."""
    with open(os.path.join(folder, RUN_FILE), "w", encoding="utf-8") as f:
        json.dump(spec.to_json(), f, indent=2)
    if obs_rms is not None:
        np.savez(os.path.join(folder, NORM_FILE), mean=obs_rms.mean, var=obs_rms.var, clip=clip_obs, epsilon=epsilon)


def pack(model_path: str) -> dict[str, bytes]:
    """A model file and, if it has them, its run files — as bytes, to ship to another process."""
    folder = os.path.dirname(os.path.abspath(model_path))
    out = {MODEL_FILE: open(model_path, "rb").read()}
    for name in (RUN_FILE, NORM_FILE):
        path = os.path.join(folder, name)
        if os.path.isfile(path):
            out[name] = open(path, "rb").read()
    return out


class RunPolicy:
    """A trained policy as it was trained: ``obs → action`` on the run's env
    (:func:`fpgym.eval.run_env.make_run_env`).

    Args:
        files: :func:`pack`'s dict (the model's bytes, and ``run.json`` / ``obs_norm.npz`` if any).
        source: where the files came from (for messages).
    """

    def __init__(self, files: dict[str, bytes], source: str = "the model") -> None:
        self.source = source
        self.spec = RunSpec.from_json(json.loads(files[RUN_FILE])) if RUN_FILE in files else None
        self._norm = None
        if NORM_FILE in files:
            data = np.load(io.BytesIO(files[NORM_FILE]))
            self._norm = (data["mean"], 1.0 / np.sqrt(data["var"] + float(data["epsilon"])), float(data["clip"]))
        self.model = _load_sb3(files[MODEL_FILE], source)

    def check(self, env: gym.Env) -> None:
        """Refuses (one line, naming both) an env whose observation space does not fit the model's."""
        want = tuple(self.model.observation_space.shape)
        have = tuple(env.observation_space.shape)
        if want != have:
            name = env.unwrapped.spec.id if env.unwrapped.spec is not None else type(env.unwrapped).__name__
            raise ValueError(f"{self.source} expects observations of shape {want}, but {name} (as wrapped here) gives "
                             f"{have}: it was trained on another env or wrapper")

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self._norm is not None:
            mean, inv_std, clip = self._norm
            obs = np.clip((obs - mean) * inv_std, -clip, clip)
        return self.model.predict(obs, deterministic=True)[0]


def _load_sb3(data: bytes, source: str) -> Any:
    import stable_baselines3 as sb3

    errors = []
    for name in ("SAC", "TD3", "PPO", "A2C", "DDPG"):
        try:
            return getattr(sb3, name).load(io.BytesIO(data), device="cpu")
        except Exception as exc:  # noqa: BLE001 - try the next algorithm class
            errors.append(f"{name}: {type(exc).__name__}")
    raise ValueError(f"{source} is not a stable-baselines3 model this version can load ({'; '.join(errors)})")


def load_run(model_path: str) -> RunPolicy:
    """The policy saved at ``model_path`` (with its run files, if any)."""
    return RunPolicy(pack(model_path), model_path)
