"""One offline-RL baseline on the Minari datasets: d3rlpy's TD3+BC (extra ``offline-rl``; behind
``baselines/train_offline.py``).

TD3+BC (Fujimoto & Gu, "A minimalist approach to offline reinforcement learning", NeurIPS 2021) is TD3 with a
behaviour-cloning term in the actor's loss, ``λ Q(s, π(s)) − (a − π(s))²``; it learns from the datasets' rewards,
so the mixed-quality datasets (``expert-*``, ``noisy-*``, ``replay-*``: :mod:`fpgym.learn.demonstrations`) give it
something to tell apart that behaviour cloning cannot. :func:`mdp_dataset` turns the datasets' episodes — on the
env's observation or the recorded policy observation, the actions the env received, the env's rewards, the
terminations and truncations — into a ``d3rlpy.dataset.MDPDataset``; :func:`train` fits TD3+BC on it (observations
standardised, a constant column by 1; actions min-max scaled to the data's range; one torch thread, CPU, no log
files), :func:`policy` makes
the trained algorithm an ``obs → action`` callable, and :func:`evaluate` scores it on seeds like the protocol's
runner (the env in :class:`fpgym.wrappers.Scorecard`; on the policy observation with the expert riding along,
:class:`fpgym.residual.observation.ExpertObserved`), rows that :func:`fpgym.eval.protocol.summarize` takes. The
model is saved with d3rlpy's own ``save`` (``.d3``), which only d3rlpy reads: acting needs d3rlpy and torch.

d3rlpy and torch are imported only inside the functions; ``import fpgym`` imports neither.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.learn.bc_training import _standardise

ALGORITHMS = ("td3+bc",)


@dataclass
class OfflineConfig:
    """TD3+BC's settings (d3rlpy's defaults where not said).

    Attributes:
        steps: gradient steps (> 0).
        batch_size: transitions per step.
        alpha: TD3+BC's α (the weight of the Q term against the BC term; the paper's 2.5).
        gamma: the discount.
        seed: d3rlpy's seed.
        observation: ``"env"`` or ``"policy"`` (the recorded policy observation).
        torch_threads: torch's threads.
    """

    steps: int = 20_000
    batch_size: int = 256
    alpha: float = 2.5
    gamma: float = 0.99
    seed: int = 0
    observation: str = "policy"
    torch_threads: int = 1

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "torch_threads"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
        if not (self.alpha > 0 and 0 < self.gamma < 1):
            raise ValueError(f"alpha must be > 0 and gamma in (0, 1), got {self.alpha}, {self.gamma}")
        if self.observation not in ("env", "policy"):
            raise ValueError(f"observation must be 'env' or 'policy', got {self.observation!r}")


def episode_arrays(datasets: Sequence[Any], observation: str = "policy") -> dict[str, np.ndarray]:
    """Every step of the datasets as arrays: ``observations`` (the step's), ``actions`` (what the env received),
    ``rewards``, ``terminals`` (1 on an episode's terminating step), ``timeouts`` (1 on its last step if it was not
    terminated), each checked as :func:`fpgym.learn.demonstrations.transitions` checks them.

    Raises:
        ValueError: as :func:`~fpgym.learn.demonstrations.transitions`; rewards not finite.
    """
    from fpgym.learn.demonstrations import _source, transitions

    obs, act = transitions(datasets, observation, "action")
    rewards, terminals, timeouts = [], [], []
    for dataset in datasets:
        for episode in dataset.iterate_episodes():
            r = np.asarray(episode.rewards, dtype=np.float64)
            if not np.all(np.isfinite(r)):
                raise ValueError(f"{_source(dataset)}: episode {episode.id} holds rewards that are not finite")
            term = np.zeros(len(r))
            out = np.zeros(len(r))
            if bool(np.asarray(episode.terminations)[-1]):
                term[-1] = 1.0
            else:
                out[-1] = 1.0
            rewards.append(r)
            terminals.append(term)
            timeouts.append(out)
    return {
        "observations": obs,
        "actions": act,
        "rewards": np.concatenate(rewards),
        "terminals": np.concatenate(terminals),
        "timeouts": np.concatenate(timeouts),
    }


def mdp_dataset(datasets: Sequence[Any], observation: str = "policy") -> Any:
    """The datasets as a ``d3rlpy.dataset.MDPDataset`` (:func:`episode_arrays`)."""
    return _mdp(episode_arrays(datasets, observation))


def _mdp(arrays: dict[str, np.ndarray]) -> Any:
    from fpgym.extras import require

    require("offline-rl", "d3rlpy", what="TD3+BC")
    import d3rlpy

    return d3rlpy.dataset.MDPDataset(
        arrays["observations"].astype(np.float32),
        arrays["actions"].astype(np.float32),
        arrays["rewards"].astype(np.float32),
        arrays["terminals"],
        arrays["timeouts"],
    )


def train(
    datasets: Any, config: OfflineConfig | None = None, progress: Callable[[int, dict[str, float]], None] | None = None
) -> tuple[Any, dict[str, Any]]:
    """Fits TD3+BC on the datasets (module docstring).

    Returns:
        ``(algorithm, info)``: the trained ``d3rlpy`` algorithm and what it learnt from (``env_id``,
        ``env_kwargs``, ``datasets``, ``transitions``, the settings, the policy observation's expert and history
        where it sees it, the training time).

    Raises:
        ValueError: datasets of several envs, without the policy observation it is asked to see, or corrupt.
    """
    from fpgym.extras import require

    require("offline-rl", "d3rlpy", what="TD3+BC")
    import d3rlpy
    import torch

    from fpgym.learn.demonstrations import POLICY, fpgym_metadata, policy_observation_record

    cfg = config or OfflineConfig()
    datasets = [datasets] if not isinstance(datasets, (list, tuple)) else list(datasets)
    records = [fpgym_metadata(d) for d in datasets]
    if len({r["env_id"] for r in records}) != 1:
        raise ValueError(f"the datasets come from different envs: {sorted({r['env_id'] for r in records})}")
    arrays = episode_arrays(datasets, cfg.observation)
    data = _mdp(arrays)
    mean, std = _standardise(arrays["observations"])
    low, high = arrays["actions"].min(axis=0), arrays["actions"].max(axis=0)
    half = np.maximum(0.5 * (high - low), 1e-6)  # a constant action dimension: a range of ±1e-6 around it, not 0/0
    mid = 0.5 * (high + low)
    info: dict[str, Any] = {
        "algorithm": "td3+bc",
        "env_id": records[0]["env_id"],
        "env_kwargs": {k: v for k, v in records[0]["env_kwargs"].items() if k != "randomize"},
        "datasets": [d.id for d in datasets],
        "transitions": int(len(arrays["rewards"])),
        "observation": cfg.observation,
        "config": dict(vars(cfg)),
    }
    if cfg.observation == "policy":
        info.update(history=int(policy_observation_record(datasets[0])["history"]), expert=POLICY)
    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.torch_threads)
    try:
        d3rlpy.seed(cfg.seed)
        algo = d3rlpy.algos.TD3PlusBCConfig(
            batch_size=cfg.batch_size,
            alpha=cfg.alpha,
            gamma=cfg.gamma,
            observation_scaler=d3rlpy.preprocessing.StandardObservationScaler(mean=mean, std=std),
            action_scaler=d3rlpy.preprocessing.MinMaxActionScaler(minimum=mid - half, maximum=mid + half),
        ).create(device="cpu:0")
        started = time.perf_counter()
        every = max(cfg.steps // 10, 1)
        results = algo.fit(
            data,
            n_steps=cfg.steps,
            n_steps_per_epoch=every,
            show_progress=False,
            logger_adapter=d3rlpy.logging.NoopAdapterFactory(),
            save_interval=10**9,
            epoch_callback=None,
        )
        if progress is not None:
            for epoch, metrics in results:
                progress(epoch * every, metrics)
        info["train_seconds"] = time.perf_counter() - started
        info["final_metrics"] = {k: float(v) for k, v in results[-1][1].items()} if results else {}
    finally:
        torch.set_num_threads(threads)
    return algo, info


def policy(algo: Any, env: gym.Env, info: dict[str, Any]) -> Callable[[np.ndarray], np.ndarray]:
    """The trained algorithm as ``obs → action`` in ``env`` (float32, within the action space); on the policy
    observation, with the expert riding along (:class:`fpgym.residual.observation.ExpertObserved`)."""
    space = env.action_space
    low, high = np.asarray(space.low, np.float32), np.asarray(space.high, np.float32)

    def act(obs: np.ndarray) -> np.ndarray:
        action = algo.predict(np.asarray(obs, dtype=np.float32)[None])[0].astype(np.float32)
        return np.minimum(np.maximum(action, low), high)

    if info.get("observation") != "policy":
        return act
    from fpgym.experts import make_expert
    from fpgym.policies.registry import expert_options
    from fpgym.residual.observation import ExpertObserved

    return ExpertObserved(env, act, make_expert(env, **expert_options(info["expert"])), int(info["history"]))


def evaluate(
    algo: Any, info: dict[str, Any], seeds: Sequence[int], level: str, label: str = "td3+bc"
) -> list[dict[str, Any]]:
    """One episode per seed at ``level`` with the dataset's env kwargs; rows as the protocol's runner writes them
    (the scorecard plus ``env``, ``policy``, ``seed``, ``return``, ``randomize``)."""
    from fpgym.wrappers import Scorecard

    rows = []
    for seed in seeds:
        env = Scorecard(gym.make(info["env_id"], **{**info["env_kwargs"], "randomize": level}))
        act = policy(algo, env, info)
        obs, _ = env.reset(seed=int(seed))
        total = 0.0
        while True:
            obs, reward, terminated, truncated, step_info = env.step(act(obs))
            total += float(reward)
            if terminated or truncated:
                break
        env.close()
        rows.append(
            {
                "env": info["env_id"],
                "policy": label,
                "seed": int(seed),
                "return": total,
                **step_info["scorecard"],
                "randomize": level,
            }
        )
    return rows


__all__ = ["ALGORITHMS", "OfflineConfig", "episode_arrays", "evaluate", "mdp_dataset", "policy", "train"]
