"""Residual-policy training with stable-baselines3 (the logic behind ``train.py``; extra ``train``).

Imported only by ``train.py`` (never by ``import fpgym``): it imports torch through stable-baselines3.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np

import fpgym
from fpgym.evaluation import aggregate, markdown_table
from fpgym.wrappers import Residual, Scorecard

ALGOS = ("sac", "td3", "ppo")


@dataclass
class TrainConfig:
    """What ``train.py`` takes (see its ``--help``)."""

    env: str = "fpgym/Irb140Polish-v0"
    algo: str = "sac"
    timesteps: int = 20_000
    n_envs: int = 2
    seed: int = 0
    residual: bool = True
    scale: float = 0.01
    policy_period: int = 10
    randomize: str = "train"
    out: str = "runs/residual"
    eval_episodes: int = 5
    eval_freq: int = 5_000
    checkpoint_freq: int = 10_000
    progress_bar: bool = True


def make_env(env_id: str, residual: bool, scale: float, policy_period: int, randomize: str, **kwargs: Any) -> gym.Env:
    """The training env: the fpgym env (at a randomisation level), as a residual env over its expert, with the
    scorecard on the last step."""
    env: gym.Env = Scorecard(gym.make(env_id, randomize=randomize, **kwargs))
    if residual:
        env = Residual(env, scale=scale, policy_period=policy_period)
    return env


def _env_fn(cfg: TrainConfig, rank: int):
    def thunk() -> gym.Env:
        import fpgym as _  # noqa: F401  (registration in the worker)

        env = make_env(cfg.env, cfg.residual, cfg.scale, cfg.policy_period, cfg.randomize)
        env.reset(seed=cfg.seed + 1000 * rank)
        return env

    return thunk


def evaluate_policy_scorecards(
    cfg: TrainConfig, model: Any, seeds: list[int], level: str = "test"
) -> list[dict[str, Any]]:
    """Scorecards of the expert alone and of the learned policy on the same held-out seeds."""
    rows = []
    for label in ("expert", "learned"):
        for seed in seeds:
            env = make_env(cfg.env, True, cfg.scale, cfg.policy_period, level)
            obs, _ = env.reset(seed=seed)
            while True:
                if label == "learned" and model is not None:
                    action, _ = model.predict(obs, deterministic=True)
                else:
                    action = np.zeros(env.action_space.shape, dtype=np.float32)  # zero residual = the expert
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    break
            rows.append({"env": cfg.env, "policy": label, "seed": seed, "randomize": level, "return": 0.0,
                         **info["scorecard"]})
            env.close()
    return rows


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Trains, saves ``model.zip`` and checkpoints under ``cfg.out``, and writes the expert-vs-learned scorecard
    table on the ``test`` level (``scorecards.json``, ``scorecards.md``). Returns the summary."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if cfg.algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}")
    os.makedirs(cfg.out, exist_ok=True)
    fns = [_env_fn(cfg, k) for k in range(cfg.n_envs)]
    venv = SubprocVecEnv(fns) if cfg.n_envs > 1 else DummyVecEnv(fns)
    algo = {"sac": sb3.SAC, "td3": sb3.TD3, "ppo": sb3.PPO}[cfg.algo]
    kwargs: dict[str, Any] = {"seed": cfg.seed, "device": "cpu", "verbose": 0}
    if cfg.algo in ("sac", "td3"):
        kwargs.update(learning_starts=min(1000, cfg.timesteps // 4), buffer_size=200_000)
    model = algo("MlpPolicy", venv, **kwargs)

    class ScorecardLogger(BaseCallback):
        """Every ``eval_freq`` steps, one evaluation episode on the ``train`` level; its scorecard keys go to the
        SB3 logger (``scorecard/<key>``)."""

        def _on_step(self) -> bool:
            if self.num_timesteps % max(cfg.eval_freq // cfg.n_envs, 1) < cfg.n_envs:
                rows = evaluate_policy_scorecards(cfg, self.model, [10_000], level="train")
                for key, value in rows[-1].items():
                    if isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value):
                        self.logger.record(f"scorecard/{key}", float(value))
            return True

    callbacks = CallbackList([
        CheckpointCallback(max(cfg.checkpoint_freq // cfg.n_envs, 1), os.path.join(cfg.out, "checkpoints"), "model"),
        ScorecardLogger(),
    ])
    model.learn(cfg.timesteps, callback=callbacks, progress_bar=cfg.progress_bar)
    path = os.path.join(cfg.out, "model.zip")
    model.save(path)
    venv.close()
    seeds = list(range(20_000, 20_000 + cfg.eval_episodes))
    rows = evaluate_policy_scorecards(cfg, model, seeds, level="test")
    table = aggregate(rows)
    summary = {"config": asdict(cfg), "model": path, "episodes": rows, "aggregate": table,
               "table": markdown_table(table)}
    with open(os.path.join(cfg.out, "scorecards.json"), "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2, default=float)
    with open(os.path.join(cfg.out, "scorecards.md"), "w", encoding="utf-8") as f:
        f.write(summary["table"] + "\n")
    return summary


SWEPT = ("env", "algo", "seed", "scale", "policy_period", "randomize")
"""The settings a sweep may vary (``train.py --sweep``)."""


def sweep_configs(base: TrainConfig, grid: dict[str, Sequence[Any]]) -> list[TrainConfig]:
    """The runs of a sweep: ``base`` with every combination of the ``grid``'s values (keys from :data:`SWEPT`),
    each writing to its own folder under ``base.out``, named after its env, algorithm, seed and every other
    setting that varies (e.g. ``runs/sweep/PumaPolish-v0_sac_seed1_scale0.02``)."""
    unknown = set(grid) - set(SWEPT)
    if unknown:
        raise ValueError(f"a sweep varies only {SWEPT}, not {sorted(unknown)}")
    keys = list(grid)
    configs = []
    for values in itertools.product(*(grid[k] for k in keys)):
        setting = dict(zip(keys, values))
        cfg = replace(base, **setting)
        name = [cfg.env.split("/")[-1], cfg.algo, f"seed{cfg.seed}"]
        name += [f"{k.replace('_', '')}{setting[k]}" for k in keys
                 if k not in ("env", "algo", "seed") and len(grid[k]) > 1]
        configs.append(replace(cfg, out=os.path.join(base.out, "_".join(name))))
    return configs


def sweep_table(summaries: Sequence[dict[str, Any]]) -> str:
    """Markdown table of a sweep: per run, expert vs learned force-error RMS and position-error max (means over
    the held-out test episodes) and the success rate."""
    lines = ["| run | expert e3 RMS [N] | learned e3 RMS [N] | expert e1 max [m] | learned e1 max [m] | learned success |",
             "|---|---|---|---|---|---|"]
    for summary in summaries:
        by = {row["policy"]: row for row in summary["aggregate"]}
        e, lrn = by["expert"], by["learned"]
        lines.append(f"| {os.path.basename(summary['config']['out'])} | {e['force_err_rms_n_mean']:.3g} | "
                     f"{lrn['force_err_rms_n_mean']:.3g} | {e['pos_err_max_m_mean']:.3g} | "
                     f"{lrn['pos_err_max_m_mean']:.3g} | {lrn['success_mean']:.2f} |")
    return "\n".join(lines)


def _train_task(config: dict[str, Any]) -> dict[str, Any]:
    """A Ray task: one training run in a scratch folder of its worker; returns its summary and every file of
    the run (path relative to the run's folder → bytes)."""
    import tempfile

    import fpgym as _  # noqa: F401  (registers the ids in this worker process)

    with tempfile.TemporaryDirectory(prefix="fpgym-run-") as scratch:
        summary = train(TrainConfig(**{**config, "out": scratch, "progress_bar": False}))
        files = {}
        for root, _dirs, names in os.walk(scratch):
            for name in names:
                full = os.path.join(root, name)
                with open(full, "rb") as f:
                    files[os.path.relpath(full, scratch)] = f.read()
    return {"summary": summary, "files": files}


def ray_sweep(configs: Sequence[TrainConfig], address: str | None = None, num_cpus: int | None = None,
              on_done: Callable[[TrainConfig], Any] | None = None) -> list[dict[str, Any]]:
    """Independent training runs as Ray tasks (:func:`fpgym.scaleout.ray_map`), each asking for ``n_envs``
    CPUs; every run's files land in its own ``cfg.out`` on this machine as soon as it finishes. Returns the runs'
    summaries (``scorecards.json``'s content, ``model`` pointing at the local copy), in the order of ``configs``.

    Args:
        configs: one per run; their ``out`` folders must differ.
        address, num_cpus: where to run (:func:`fpgym.scaleout.init`).
        on_done: called with each run's config when its files are written.
    """
    from fpgym import scaleout

    outs = [os.path.abspath(c.out) for c in configs]
    if len(set(outs)) != len(outs):
        raise ValueError("every run of a sweep needs its own output folder")
    scaleout.init(address, num_cpus)
    summaries: list[dict[str, Any]] = [{} for _ in configs]

    def write(k: int, result: dict[str, Any]) -> None:
        out = configs[k].out
        for rel, content in result["files"].items():
            path = os.path.join(out, rel)
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            with open(path, "wb") as f:
                f.write(content)
        summary = result["summary"]
        summary["model"] = os.path.join(out, "model.zip")
        summary["config"]["out"] = out
        with open(os.path.join(out, "scorecards.json"), "w", encoding="utf-8") as f:
            json.dump(summary, f, indent=2, default=float)  # with this machine's paths
        summaries[k] = summary
        if on_done is not None:
            on_done(configs[k])

    scaleout.ray_map(_train_task, [(asdict(c),) for c in configs], num_cpus=[max(int(c.n_envs), 1) for c in configs],
                     on_result=write)
    return summaries


def run_sweep(configs: Sequence[TrainConfig], backend: str = "ray", address: str | None = None,
              num_cpus: int | None = None) -> list[dict[str, Any]]:
    """Runs a sweep's configs — ``"ray"``: as Ray tasks (:func:`ray_sweep`), ``"local"``: one after another
    here — and writes ``sweep.json`` / ``sweep.md`` (:func:`sweep_table`) in the folder above the runs'. Returns
    the runs' summaries in the order of ``configs``."""
    if backend == "ray":
        summaries = ray_sweep(configs, address=address, num_cpus=num_cpus,
                              on_done=lambda c: print(f"done: {c.out}", flush=True))
    elif backend == "local":
        summaries = [train(c) for c in configs]
    else:
        raise ValueError("backend must be 'ray' or 'local'")
    root = os.path.dirname(os.path.abspath(configs[0].out)) if configs else "."
    table = sweep_table(summaries)
    with open(os.path.join(root, "sweep.json"), "w", encoding="utf-8") as f:
        json.dump({"runs": [{"config": s["config"], "model": s["model"], "aggregate": s["aggregate"]}
                            for s in summaries], "table": table}, f, indent=2, default=float)
    with open(os.path.join(root, "sweep.md"), "w", encoding="utf-8") as f:
        f.write(table + "\n")
    return summaries


__all__ = ["ALGOS", "SWEPT", "TrainConfig", "evaluate_policy_scorecards", "fpgym", "make_env", "ray_sweep",
           "run_sweep", "sweep_configs", "sweep_table", "train"]
