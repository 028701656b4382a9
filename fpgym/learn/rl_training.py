"""Residual-policy training with stable-baselines3 (the logic behind ``train.py``; extra ``train``).

A run trains SAC, TD3 or PPO on :func:`fpgym.eval.run_env.make_run_env` — the fpgym env at the ``train`` level, inside
:class:`fpgym.wrappers.Residual` (its policy observation and reward; from scratch: a zero expert with full authority) —
behind SB3's ``VecNormalize`` (observations), with one torch thread by default, TensorBoard logs of the training
episodes' scorecards, checkpoints, and ends with expert-vs-learned scorecards at the id's headline level (``test`` on
``-v0``, ``train`` on ``-v1``) on the validation seeds (:data:`fpgym.eval.protocol.VALIDATION_SEEDS`: disjoint from the
protocol's reporting seeds, so that looking at them does not tune on those), evaluated exactly as ``evaluate.py``
evaluates the saved model (:mod:`fpgym.policies.saved_run`).

A residual starts at the expert: :func:`build_model` zeroes the actor's output mean layer, so that the untrained
policy's deterministic action is exactly 0 (the wrapper then passes the expert's action bit for bit), and starts
its exploration at :data:`RESIDUAL_INIT_STD` of the residual's authority (the recipe's smaller one where it has one).

The learner is the recipe's (:data:`fpgym.residual.defaults.RECIPES`, ``TrainConfig.recipe``; default ``gated``): a
critic warm-up with the actor frozen (:func:`_zero_warmup`), small exploration, LayerNorm critics
(:mod:`fpgym.policies.critic_norm`) and the acceptance gate, whose validation curve (:mod:`fpgym.learn.validation`)
is the run's learning curve.

A run writes resumable checkpoints (:class:`Checkpoints`) in its staging folder, and a retried or resumed run
continues from the newest whole one (:func:`latest_checkpoint`). Sweeps of runs are :mod:`fpgym.learn.sweep`'s.

Imported only by ``train.py`` and the training tests (never by ``import fpgym``): it imports torch through
stable-baselines3.
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.extras import require

try:
    from stable_baselines3.common.callbacks import BaseCallback
except ImportError:  # the train extra missing: named in one line (fpgym.extras)
    require("train", "torch", "stable_baselines3", what="training (fpgym.learn.rl_training)")
    raise

import fpgym
from fpgym.eval.job_hook import call_hook
from fpgym.eval.run_env import make_run_env
from fpgym.eval.runner import aggregate, markdown_table
from fpgym.policies.registry import expert_options
from fpgym.policies.saved_run import (
    MAX_POLICY_PERIOD,
    MODEL_FILE,
    POLICY_NAMES,
    VECNORM_FILE,
    RunLock,
    RunSpec,
    begin_run,
    network_record,
    publish_run,
    save_run,
    sha256,
)
from fpgym.registration import interface_kind
from fpgym.residual.defaults import LEARNER, RECIPES, TRAINING, WRAPPER, training_defaults, training_scale
from fpgym.residual.observation import MAX_HISTORY
from fpgym.residual.space import ACTION

ALGOS = ("sac", "td3", "ppo")
RESIDUAL_INIT_STD = LEARNER["init_std"]
"""A residual policy's initial exploration standard deviation, in units of its authority (``scale``): SAC's
initial Gaussian (before its tanh) and PPO's start at it, as does the off-policy warm-up's noise
(:func:`_zero_warmup`). SB3's defaults are near full authority (SAC: ≈ 1 before the tanh, a sampled spread of
0.65 after it, measured on PumaPolish; PPO: 1)."""


@dataclass
class TrainConfig:
    """What ``train.py`` takes (see its ``--help``).

    Attributes:
        env: the env id; env_kwargs: more of its kwargs (e.g. ``wrist_sensor=True``).
        algo: ``"sac"``, ``"td3"`` or ``"ppo"``.
        timesteps: policy steps to train for (> 0).
        n_envs: parallel envs (``SubprocVecEnv`` when > 1; on 2 cores one env in the learner's process is the
            fastest: a policy step's 10 PUMA env steps cost ≈ 1.6 ms, and the pipes of subprocess envs eat their
            parallelism).
        seed: the training seed (algorithm and env seeds; never the protocol's evaluation seeds).
        residual: learn a residual over the expert (``False``: the whole action, from scratch). A residual starts
            at the expert (:func:`build_model`: a zero output mean, an initial std of :data:`RESIDUAL_INIT_STD`);
            from scratch keeps SB3's initialisation.
        expert: the classical controller the residual is over, by name (:data:`fpgym.policies.registry.EXPERTS`; e.g.
            ``"expert-wrist"`` with ``env_kwargs={"wrist_sensor": True}``).
        scale: residual authority (from scratch: 1).
        policy_period: env steps per policy step.
        observation, history, reward: the :class:`fpgym.wrappers.Residual` settings.
        reward_force_scale_n: the residual reward's force scale [N] (``ResidualReward.force_scale_n``; ``None``:
            the robot's default, :data:`TRAIN_DEFAULTS`: the task's on the PUMA, 0.05 N on the IRB140).
        randomize: the training level (the protocol's: ``"train"``).
        out: the run folder; overwrite: replace an existing run there.
        eval_episodes: held-out episodes at the id's headline level at the end, on the first of the validation seeds
            (:data:`fpgym.eval.protocol.VALIDATION_SEEDS`, at most 20; never the protocol's reporting seeds).
        eval_freq: policy steps between scorecard logs; checkpoint_freq: between checkpoints.
        torch_threads: torch's threads in the learner (1: on a 2-core machine more threads are many times slower).
        net_arch: hidden layers of the actor and critic networks.
        batch_size, learning_starts, train_freq, gradient_steps, buffer_size: SAC/TD3 settings (learning starts
            after ``learning_starts`` policy steps with a zero residual, plus a little noise, not random actions).
        recipe: the residual learner's recipe (:data:`fpgym.residual.defaults.RECIPES`, each adding one component
            to the one before: ``plain``, ``warmup``, ``explore``, ``norm``, ``gated``; SAC and TD3 — PPO takes
            ``plain`` only; ``None``: ``gated`` for a residual of SAC/TD3, else ``plain``).
        critic_warmup: policy steps after ``learning_starts`` during which the critic alone learns, the actor (and
            SAC's temperature) frozen, in the recipes with a critic warm-up.
        progress_bar: a progress bar on a terminal (lines when piped).
        defaulted: the settings given as ``None`` and taken from the env's defaults (:data:`TRAIN_DEFAULTS`, the
            residual space; filled in here: a sweep takes them again from each run's env).

    ``None`` for ``timesteps``, ``policy_period``, ``learning_starts``, ``train_freq``, ``critic_warmup``, ``space``
    and ``scale``
    takes the robot interface's default (:data:`TRAIN_DEFAULTS`) and the expert's default residual space and its
    authority (:func:`fpgym.residual.defaults.training_scale`). Every default is the defaults table's
    (:mod:`fpgym.residual.defaults`).
    """

    env: str = "fpgym/PumaPolish-v0"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    algo: str = LEARNER["algo"]
    timesteps: int | None = None
    n_envs: int = 1
    seed: int = 0
    residual: bool = True
    expert: str = "expert"
    space: str | None = None
    scale: float | None = None
    policy_period: int | None = None
    observation: str = WRAPPER["observation"]
    history: int = WRAPPER["history"]
    reward: str = WRAPPER["reward"]
    reward_force_scale_n: float | None = None
    randomize: str = "train"
    out: str = "runs/residual"
    overwrite: bool = False
    eval_episodes: int = 5
    eval_freq: int = LEARNER["eval_freq"]
    checkpoint_freq: int = LEARNER["checkpoint_freq"]
    torch_threads: int = 1
    net_arch: tuple[int, ...] = LEARNER["net_arch"]
    batch_size: int = LEARNER["batch_size"]
    learning_starts: int | None = None
    train_freq: int | None = None
    gradient_steps: int = LEARNER["gradient_steps"]
    buffer_size: int = LEARNER["buffer_size"]
    recipe: str | None = None
    critic_warmup: int | None = None
    progress_bar: bool = True
    defaulted: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.env in _registered():  # the robot interface's defaults (TRAIN_DEFAULTS) and the space's scale
            kind = interface_kind(self.env)
            defaulted = [name for name in (*TRAIN_DEFAULTS[kind], "space", "scale") if getattr(self, name) is None]
            for name, value in TRAIN_DEFAULTS[kind].items():
                if getattr(self, name) is None:
                    setattr(self, name, value)
            if self.residual:
                space = residual_space(
                    self.env, json.dumps(self.env_kwargs, sort_keys=True, default=str), self.expert, self.space
                )
                self.space = space.name
                if self.scale is None:
                    self.scale = training_scale(kind, space.name, space.default_scale)
                if not 0 <= self.scale <= space.max_scale:
                    raise ValueError(
                        f"scale must be in [0, {space.max_scale:g}] for the {space.name!r} residual "
                        f"space of {self.env}, got {self.scale}"
                    )
            self.defaulted = tuple(sorted(set(self.defaulted) | set(defaulted)))
        for name in ("scale", "space", "timesteps", "policy_period", "learning_starts", "train_freq", "critic_warmup"):
            if getattr(self, name) is None and not (name in ("scale", "space") and not self.residual):
                raise ValueError(f"{name} has no default for env {self.env!r} (not registered): give it")
        for name in (
            "timesteps",
            "n_envs",
            "eval_episodes",
            "policy_period",
            "torch_threads",
            "batch_size",
            "train_freq",
            "gradient_steps",
            "buffer_size",
            "eval_freq",
            "checkpoint_freq",
        ):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.policy_period > MAX_POLICY_PERIOD:
            raise ValueError(f"policy_period must be <= {MAX_POLICY_PERIOD} env steps, got {self.policy_period}")
        if not 0 <= int(self.history) <= MAX_HISTORY:
            raise ValueError(f"history must be in [0, {MAX_HISTORY}], got {self.history}")
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {ALGOS}, got {self.algo!r}")
        if self.learning_starts < 0 or self.critic_warmup < 0:
            raise ValueError(
                f"learning_starts and critic_warmup must be >= 0, got {self.learning_starts}, {self.critic_warmup}"
            )
        if self.recipe is None:  # the learner's recipe for a residual of SAC/TD3; PPO and from scratch: SB3's
            self.recipe = LEARNER["recipe"] if self.residual and self.algo != "ppo" else "plain"
            self.defaulted = tuple(sorted({*self.defaulted, "recipe"}))
        if self.recipe not in RECIPES:
            from fpgym.validation import unknown_choice

            raise ValueError(unknown_choice("recipe", self.recipe, list(RECIPES)))
        if self.recipe != "plain" and (self.algo == "ppo" or not self.residual):
            raise ValueError(
                f"recipe {self.recipe!r} is a residual learner's of SAC or TD3: give recipe='plain' with "
                f"{'ppo' if self.algo == 'ppo' else 'a policy from scratch'}"
            )
        from fpgym.eval.protocol import VALIDATION_SEEDS

        if self.eval_episodes > len(VALIDATION_SEEDS):
            raise ValueError(
                f"eval_episodes must be <= {len(VALIDATION_SEEDS)} (the validation seeds), got {self.eval_episodes}"
            )
        if RECIPES[self.recipe]["gate"] and self.eval_episodes > len(VALIDATION_SEEDS) // 2:
            raise ValueError(
                f"with the gate (recipe {self.recipe!r}) eval_episodes must be <= {len(VALIDATION_SEEDS) // 2} (the "
                f"gate scores on the other half of the validation seeds), got {self.eval_episodes}"
            )
        self.net_arch = tuple(int(n) for n in self.net_arch)

    @property
    def actor_starts(self) -> int:
        """The policy step from which the actor learns: ``learning_starts``, plus ``critic_warmup`` in a recipe with
        the critic's warm-up."""
        warm = RECIPES[self.recipe]["critic_warmup"] and self.residual and self.algo != "ppo"
        return int(self.learning_starts) + (int(self.critic_warmup) if warm else 0)

    @property
    def explore_std(self) -> float:
        """A residual's initial exploration std (of its authority): the recipe's small one, else
        :data:`RESIDUAL_INIT_STD`."""
        return float(RECIPES[self.recipe]["explore_std"] or RESIDUAL_INIT_STD)

    def run_spec(self, obs_shape: tuple[int, ...] = ()) -> RunSpec:
        """How this run's model acts (:mod:`fpgym.policies.saved_run`)."""
        extra = {
            k: v
            for k, v in asdict(self).items()
            if k
            not in (
                "env",
                "env_kwargs",
                "algo",
                "residual",
                "scale",
                "policy_period",
                "observation",
                "history",
                "reward",
                "out",
                "expert",
                "space",
                "reward_force_scale_n",
            )
        }
        extra["fpgym"] = fpgym.__version__
        expert_options(self.expert)  # a run names an expert the registry knows
        return RunSpec(
            env=self.env,
            env_kwargs={**self.env_kwargs, "randomize": self.randomize},
            algo=self.algo,
            residual=self.residual,
            scale=self.scale if self.residual else 1.0,
            policy_period=self.policy_period,
            observation=self.observation,
            history=self.history,
            reward=self.reward,
            obs_shape=tuple(obs_shape),
            extra=extra,
            expert=self.expert,
            space=self.space if self.residual else ACTION,
            reward_force_scale_n=self.reward_force_scale_n,
        )


TRAIN_DEFAULTS: dict[str, dict[str, Any]] = {kind: training_defaults(kind) for kind in TRAINING}
"""The training defaults per robot interface kind (``train.py`` without flags): the defaults table's
(:data:`fpgym.residual.defaults.TRAINING`, with its reasons; docs/residual.md, "Training"). The residual authority is
the expert's residual space's ``default_scale`` unless the table's ``scale`` says otherwise
(:func:`fpgym.residual.defaults.training_scale`)."""


def _registered() -> tuple[str, ...]:
    return fpgym.registered_ids()


@functools.cache
@functools.cache
def residual_space(env_id: str, env_kwargs_json: str, expert: str, space: str | None) -> Any:
    """The residual space ``space`` (``None``: the default) that the named expert offers on ``env_id`` (with the
    env kwargs, as sorted JSON).

    Raises:
        ValueError: an unknown expert, or a space it does not offer.
    """
    from fpgym.experts import make_expert

    options = expert_options(expert)
    env = gym.make(env_id, **json.loads(env_kwargs_json))
    try:
        return make_expert(env, **options).residual_space(space)
    finally:
        env.close()


def make_env(cfg: TrainConfig) -> gym.Env:
    """The training env of a run (:func:`fpgym.eval.run_env.make_run_env`): the fpgym env at the training level,
    with the scorecard, in the residual wrapper — the same construction evaluation uses."""
    return make_run_env(cfg.run_spec())


def train_env_seed(seed: int, rank: int = 0) -> int:
    """The reset seed of training env ``rank`` of a run with training seed ``seed``: far from the protocol's
    evaluation seeds and the validation seeds (≥ 1 000 000 for ``seed >= 0``); later episodes follow the env's
    own random stream."""
    return 1_000_000 * (int(seed) + 1) + int(rank)


def _env_fn(cfg: TrainConfig, rank: int) -> Callable[[], gym.Env]:
    def thunk() -> gym.Env:
        import fpgym as _  # noqa: F401  (registration in the worker)

        env = make_env(cfg)
        env.reset(seed=train_env_seed(cfg.seed, rank))
        return env

    return thunk


def _zero_warmup(cls: type, noise: float = RESIDUAL_INIT_STD) -> type:
    """An off-policy algorithm whose warm-up acts with a zero residual plus Gaussian noise of ``noise`` (of the
    residual's authority; a model's ``warmup_noise`` attribute, if set, instead), instead of SB3's uniform random
    actions over the whole range; and whose actor (and SAC's temperature) stay frozen — their learning rate 0 —
    until the policy step ``actor_starts`` (a model attribute; 0: SB3's schedule from the first update): the
    critic's warm-up on the base's transitions (:data:`fpgym.residual.defaults.RECIPES`)."""

    class ZeroWarmup(cls):  # type: ignore[misc, valid-type]
        actor_starts = 0
        warmup_noise: float | None = None

        def _sample_action(self, learning_starts: int, action_noise: Any = None, n_envs: int = 1) -> Any:
            if self.num_timesteps < learning_starts:
                shape = (n_envs, *self.action_space.shape)
                std = noise if self.warmup_noise is None else self.warmup_noise
                scaled = np.clip(std * np.random.standard_normal(shape), -1.0, 1.0).astype(np.float32)
                return self.policy.unscale_action(scaled), scaled  # (the env's action, the buffer's)
            return super()._sample_action(learning_starts, action_noise, n_envs)

        def _update_learning_rate(self, optimizers: Any) -> None:
            super()._update_learning_rate(optimizers)
            if self.num_timesteps < self.actor_starts:  # the critic's warm-up: only the critic's optimiser steps
                critic = self.critic.optimizer
                for optimizer in optimizers if isinstance(optimizers, list) else [optimizers]:
                    if optimizer is not critic:
                        for group in optimizer.param_groups:
                            group["lr"] = 0.0

    ZeroWarmup.__name__ = ZeroWarmup.__qualname__ = cls.__name__
    return ZeroWarmup


def build_model(cfg: TrainConfig, venv: Any) -> Any:
    """The SB3 model with this task's settings (module docstring of ``train.py``; TensorBoard if installed).

    A residual (``cfg.residual``) starts at the expert (:func:`start_at_zero`): its deterministic action is
    exactly 0 before training, its initial exploration :data:`RESIDUAL_INIT_STD` of its authority — a model
    trained for fewer steps than ``learning_starts`` scores exactly as the expert (tests/learn/test_residual_start.py;
    the training episodes of the warm-up carry its noise). From scratch
    (``residual=False``) keeps SB3's initialisation: there, a zero action is no expert, only a silent robot.
    """
    log = _tb_folder(cfg.out)
    common: dict[str, Any] = {
        "seed": cfg.seed,
        "device": "cpu",
        "verbose": 0,
        "tensorboard_log": log,
        "policy_kwargs": {"net_arch": list(cfg.net_arch)},
    }
    if cfg.algo == "ppo":
        if cfg.residual:
            common["policy_kwargs"]["log_std_init"] = float(np.log(RESIDUAL_INIT_STD))
        model = algo_class("ppo")(
            "MlpPolicy",
            venv,
            n_steps=max(64, LEARNER["ppo_n_steps"] // cfg.n_envs),
            batch_size=min(cfg.batch_size, LEARNER["batch_size"]),
            n_epochs=LEARNER["ppo_n_epochs"],
            learning_rate=LEARNER["learning_rate"],
            gamma=LEARNER["gamma"],
            **common,
        )
    else:
        off = {
            "learning_starts": cfg.learning_starts,
            "batch_size": cfg.batch_size,
            "buffer_size": cfg.buffer_size,
            "train_freq": cfg.train_freq,
            "gradient_steps": cfg.gradient_steps,
            "gamma": LEARNER["gamma"],
            "learning_rate": LEARNER["learning_rate"],
        }
        recipe = RECIPES[cfg.recipe]
        policy: Any = "MlpPolicy"
        if recipe["critic_norm"]:
            from fpgym.policies.critic_norm import POLICIES

            policy = POLICIES[cfg.algo]
        std = cfg.explore_std
        if cfg.algo == "sac":
            if recipe["explore_std"] is not None:  # the entropy of a Gaussian of that std, per dimension
                n = int(np.prod(venv.action_space.shape))
                off["target_entropy"] = n * 0.5 * float(np.log(2.0 * np.pi * np.e * std**2))
            model = algo_class("sac")(policy, venv, **off, **common)
        else:
            from stable_baselines3.common.noise import NormalActionNoise

            shape = venv.action_space.shape
            noise = NormalActionNoise(np.zeros(shape), std * np.ones(shape))
            model = algo_class("td3")(policy, venv, action_noise=noise, **off, **common)
        model.actor_starts = cfg.actor_starts
        model.warmup_noise = std
    # SB3 seeds its vector env with seed + rank at the first reset of learn(), which would replace the envs' own
    # reset seeds (_env_fn): set the training seeds again, so that they stay far from the evaluation seeds.
    venv.seed(train_env_seed(cfg.seed))
    if cfg.residual:
        start_at_zero(model, cfg.explore_std)
    return model


def _tb_folder(folder: str) -> str | None:
    """Where a run in ``folder`` logs for TensorBoard (``None``: tensorboard is not installed)."""
    try:
        import tensorboard  # noqa: F401
    except ImportError:  # pragma: no cover - the train extra installs it
        return None
    return os.path.join(folder, "tb")


def algo_class(algo: str) -> type:
    """The SB3 class a run of ``algo`` trains (and a resumed run loads its checkpoint with): SAC and TD3 with a
    warm-up at a zero residual (:func:`_zero_warmup`), PPO as it is."""
    import stable_baselines3 as sb3

    if algo == "ppo":
        return sb3.PPO
    return _zero_warmup(sb3.SAC if algo == "sac" else sb3.TD3, RESIDUAL_INIT_STD)


def start_at_zero(model: Any, std: float = RESIDUAL_INIT_STD) -> None:
    """Makes an SB3 SAC, TD3 or PPO model's deterministic action exactly 0 and its initial exploration std
    ``std`` (in normalised action units: of a residual's authority), in place: the actor's output mean layer
    gets zero weights and bias (TD3: the
    last ``Linear`` of ``actor.mu``, copied into ``actor_target``; PPO: ``action_net``); SAC's ``log_std`` layer
    zero weights and a bias of log(``std``), so the initial std is ``std`` for every observation (before the
    tanh; PPO's ``log_std`` is set to log(``std``) too). The hidden layers keep SB3's initialisation, so the
    gradient of the output layer is not zero and learning starts at once.

    Raises:
        TypeError: a model of another algorithm.
    """
    import torch
    from stable_baselines3 import PPO, SAC, TD3

    with torch.no_grad():
        if isinstance(model, SAC):
            model.actor.mu.weight.zero_()
            model.actor.mu.bias.zero_()
            model.actor.log_std.weight.zero_()
            model.actor.log_std.bias.fill_(float(np.log(std)))
        elif isinstance(model, TD3):
            last = [m for m in model.actor.mu if isinstance(m, torch.nn.Linear)][-1]
            last.weight.zero_()
            last.bias.zero_()
            model.actor_target.load_state_dict(model.actor.state_dict())
        elif isinstance(model, PPO):
            model.policy.action_net.weight.zero_()
            model.policy.action_net.bias.zero_()
            model.policy.log_std.fill_(float(np.log(std)))
        else:
            raise TypeError(f"start_at_zero takes a SAC, TD3 or PPO model, not {type(model).__name__}")


def scorecard_rows(cfg: TrainConfig, model_path: str, seeds: Sequence[int], level: str) -> list[dict[str, Any]]:
    """The run's expert's (``cfg.expert``, labelled ``expert``) and the learned policy's scorecards on the same
    held-out seeds — the learned one evaluated exactly as ``evaluate.py --policy model.zip`` evaluates it
    (:func:`fpgym.eval.runner.rollout`)."""
    from fpgym.eval.runner import rollout

    rows = []
    for label, policy in (("expert", cfg.expert), ("learned", model_path)):
        for seed in seeds:
            row, _ = rollout(cfg.env, policy, seed, {**cfg.env_kwargs, "randomize": level})
            rows.append({**row, "policy": label, "randomize": level})
    return rows


def train(cfg: TrainConfig, resume: bool = False, hook: str | None = None) -> dict[str, Any]:
    """Trains, saves the run folder ``cfg.out`` — ``policy.pt``, ``obs_norm.npz``, SB3's ``model.zip`` and
    ``vecnormalize.pkl``, and last ``run.json`` with their hashes (:func:`fpgym.policies.saved_run.save_run`) —
    with checkpoints, TensorBoard logs and a learning curve (``learning_curve.csv``), and the expert-vs-learned
    scorecards at the id's headline level (:func:`fpgym.registration.headline_level`: ``test`` on ``-v0``,
    ``train`` on ``-v1``) and the first ``cfg.eval_episodes`` validation seeds
    (:data:`fpgym.eval.protocol.VALIDATION_SEEDS`; ``scorecards.json``, ``scorecards.md``). Returns the summary.

    The run is written in ``<out>.partial`` and renamed into place when complete (``--overwrite``: replacing the
    old folder whole, its checkpoints and logs included), holding ``<out>.lock`` throughout
    (:class:`fpgym.policies.saved_run.RunLock`): taken before anything else, so a second run into ``cfg.out`` is
    refused at once. A run that fails keeps its ``<out>.partial`` only if it holds a checkpoint
    (:func:`settle_staging`); ``resume`` continues from that checkpoint (:func:`latest_checkpoint`), else
    starts cleanly.

    Args:
        cfg: the run.
        resume: continue from the newest checkpoint of these settings in ``<out>.partial``, if there is one.
        hook: the job hook's value (:mod:`fpgym.eval.job_hook`; called after each checkpoint).

    Raises:
        FileExistsError: ``cfg.out`` holds a run already and ``cfg.overwrite`` is not set.
        RunFileError: ``cfg.out`` is in use by another run, or exists and is no run folder.
        WorkerDiedError: a vector-env worker process died during training.
    """
    with RunLock(cfg.out):
        staging = begin_run(cfg.out, cfg.overwrite, keep=resume)
        try:
            summary = train_into(cfg, staging, resume, hook)
            publish_run(staging, cfg.out)
        except BaseException:
            settle_staging(staging)
            raise
    return summary


class WorkerDiedError(RuntimeError):
    """A ``SubprocVecEnv`` worker process died (its pipe broke): one line."""


WORKER_ERRORS = (BrokenPipeError, EOFError, ConnectionResetError)
"""What SB3's ``SubprocVecEnv`` raises when a worker process is gone."""


def learn(model: Any, timesteps: int, callback: Any = None, reset_num_timesteps: bool = True) -> None:
    """``model.learn`` with a dead vector-env worker reported as :class:`WorkerDiedError` (``timesteps``: the
    steps still to train; ``reset_num_timesteps=False`` continues a loaded checkpoint's count)."""
    try:
        model.learn(timesteps, callback=callback, tb_log_name="run", reset_num_timesteps=reset_num_timesteps)
    except WORKER_ERRORS as exc:
        raise WorkerDiedError(f"a vector-env worker died ({type(exc).__name__}: {exc or 'its pipe closed'})") from None


# --- checkpoints a retried or resumed run continues from -----------------------------------------------------------

CHECKPOINTS = "checkpoints"
"""The run folder's checkpoints: ``model_<step>_steps.zip`` (SB3's zip, for users) per checkpoint, and while the
run trains the newest resumable state ``state_<step>/`` (:class:`Checkpoints`; removed when the run is done)."""
STATE_PREFIX = "state_"
STATE_FILE = "state.json"
REPLAY_FILE = "replay_buffer.pkl"
DEPLOYED_FILE = "deployed_actor.pt"
"""With the gate, a checkpoint's deployed actor (the model beside it is the candidate training continues from)."""
SWEEP_TOKEN = ".sweep-token"
"""A file the sweep's driver writes in a run's staging folder (a random id): a Ray task that finds it there reaches
the driver's folder (same machine or a shared filesystem) and trains in it (:func:`_train_task`)."""


def comparable_config(config: TrainConfig | dict[str, Any]) -> dict[str, Any]:
    """A run's settings as JSON data, without where it is written and how it shows progress (``out``,
    ``overwrite``, ``progress_bar``): what a checkpoint or a finished run must match to be continued or kept."""
    data = asdict(config) if isinstance(config, TrainConfig) else dict(config)
    for key in ("out", "overwrite", "progress_bar"):
        data.pop(key, None)
    return json.loads(json.dumps(data, sort_keys=True, default=str))


def _file_sha256(path: str) -> str:
    with open(path, "rb") as f:
        return sha256(f.read())


class Checkpoints(BaseCallback):
    """Every ``cfg.checkpoint_freq`` policy steps, a checkpoint a retried or resumed run continues from:
    ``checkpoints/state_<step>/`` holds SB3's ``model.zip`` (weights, optimisers, step count), the
    ``vecnormalize.pkl`` statistics, the replay buffer (SAC, TD3: ``replay_buffer.pkl``) and, written last,
    ``state.json`` (the step, the run's settings, the learning curve so far and the SHA-256 of each file). It is
    built in ``.state_<step>.tmp/`` and renamed into place, so a ``state_<step>/`` is whole; the older states are
    removed after it; ``model_<step>_steps.zip`` is a copy for users (renamed into place too). After each, the
    job hook (:mod:`fpgym.eval.job_hook`, the tests' faults) is called with the run's seed.

    Args:
        folder: the run's (staging) folder.
        cfg: the run.
        curve: its training curve (saved with the state).
        start: the step the run starts at (a resumed run: its checkpoint's).
        hook: the job hook's value (:mod:`fpgym.eval.job_hook`).
        validation: its validation curve and gate (:class:`fpgym.learn.validation.ValidationCurve`; saved with the
            state, with the gate's deployed actor: :data:`DEPLOYED_FILE`).
    """

    def __init__(
        self,
        folder: str,
        cfg: TrainConfig,
        curve: LearningCurve,
        start: int = 0,
        hook: str | None = None,
        validation: Any = None,
    ) -> None:
        super().__init__()
        self.root, self.cfg, self.curve, self.hook = os.path.join(folder, CHECKPOINTS), cfg, curve, hook
        self.validation = validation
        self.freq = int(cfg.checkpoint_freq)
        self._next = (int(start) // self.freq + 1) * self.freq

    def _init_callback(self) -> None:
        os.makedirs(self.root, exist_ok=True)  # a run folder has its checkpoints/, if empty (as SB3's callback)

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next = (self.num_timesteps // self.freq + 1) * self.freq
            self.save()
            call_hook(self.hook, self.cfg.seed)
        return True

    def save(self) -> str:
        """Writes the checkpoint of the current step; returns its folder."""
        step = int(self.num_timesteps)
        os.makedirs(self.root, exist_ok=True)
        final = os.path.join(self.root, f"{STATE_PREFIX}{step}")
        tmp = os.path.join(self.root, f".{STATE_PREFIX}{step}.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        os.makedirs(tmp)
        self.model.save(os.path.join(tmp, MODEL_FILE))
        self.model.get_vec_normalize_env().save(os.path.join(tmp, VECNORM_FILE))
        if getattr(self.model, "replay_buffer", None) is not None:
            self.model.save_replay_buffer(os.path.join(tmp, REPLAY_FILE))
        if self.validation is not None:
            self.validation.save_deployed(os.path.join(tmp, DEPLOYED_FILE))
        files = {name: _file_sha256(os.path.join(tmp, name)) for name in sorted(os.listdir(tmp))}
        state = {
            "step": step,
            "config": comparable_config(self.cfg),
            "curve": self.curve.state(),
            "validation": self.validation.state() if self.validation is not None else None,
            "files": files,
        }
        with open(os.path.join(tmp, STATE_FILE), "w", encoding="utf-8") as f:
            json.dump(state, f)
            f.flush()
            os.fsync(f.fileno())
        if os.path.exists(final):  # the same step again (a resumed run's first checkpoint cannot be: kept simple)
            shutil.rmtree(final)
        os.rename(tmp, final)
        user = os.path.join(self.root, f"model_{step}_steps.zip")
        shutil.copyfile(os.path.join(final, MODEL_FILE), user + ".tmp")
        os.replace(user + ".tmp", user)
        for name in os.listdir(self.root):
            if name.startswith(STATE_PREFIX) and name != os.path.basename(final):
                shutil.rmtree(os.path.join(self.root, name), ignore_errors=True)
        return final


def _states(folder: str) -> list[tuple[int, str]]:
    """The ``state_<step>`` folders of ``folder``'s checkpoints, newest first."""
    root = os.path.join(folder, CHECKPOINTS)
    try:
        names = os.listdir(root)
    except OSError:
        return []
    found = [
        (int(n[len(STATE_PREFIX) :]), os.path.join(root, n))
        for n in names
        if n.startswith(STATE_PREFIX) and n[len(STATE_PREFIX) :].isdigit()
    ]
    return sorted(found, reverse=True)


def latest_checkpoint(folder: str, cfg: TrainConfig) -> tuple[str, dict[str, Any]] | None:
    """The newest whole checkpoint of ``cfg``'s settings in ``folder`` (:class:`Checkpoints`): ``(its folder,
    its state.json)``, or ``None``. Whole: ``state.json`` readable, naming its own step (≤ ``cfg.timesteps``) and
    these settings, and every file it lists present with its SHA-256. A checkpoint is loaded by unpickling
    (SB3's own format): it is this run's own file, in its own staging folder, written under its lock."""
    want = comparable_config(cfg)
    for step, path in _states(folder):
        try:
            with open(os.path.join(path, STATE_FILE), encoding="utf-8") as f:
                state = json.load(f)
            files = state["files"]
            whole = (
                state["step"] == step
                and 0 < step <= int(cfg.timesteps)
                and state["config"] == want
                and {MODEL_FILE, VECNORM_FILE} <= set(files)
                and all(os.path.basename(n) == n and _file_sha256(os.path.join(path, n)) == d for n, d in files.items())
            )
        except (OSError, ValueError, TypeError, KeyError, AttributeError):
            whole = False
        if whole:
            return path, state
    return None


def checkpoint_step(folder: str) -> int | None:
    """The step of the newest checkpoint state in ``folder`` that has its ``state.json`` (``None``: none)."""
    for step, path in _states(folder):
        if os.path.isfile(os.path.join(path, STATE_FILE)):
            return step
    return None


def settle_staging(staging: str) -> int | None:
    """What is left of a run that did not finish: its staging folder is kept when it holds a checkpoint (its step
    is returned: ``--resume`` continues from it), else removed (``None``); the sweep's token and a half-written
    checkpoint are removed either way."""
    if not os.path.isdir(staging):
        return None
    step = checkpoint_step(staging)
    if step is None:
        shutil.rmtree(staging, ignore_errors=True)
        return None
    for name in os.listdir(os.path.join(staging, CHECKPOINTS)):
        if name.startswith("."):
            shutil.rmtree(os.path.join(staging, CHECKPOINTS, name), ignore_errors=True)
    try:
        os.remove(os.path.join(staging, SWEEP_TOKEN))
    except FileNotFoundError:
        pass
    return step


def empty_staging(folder: str) -> None:
    """Empties a staging folder for a clean start (the sweep's token stays)."""
    for name in os.listdir(folder):
        if name != SWEEP_TOKEN:
            path = os.path.join(folder, name)
            shutil.rmtree(path) if os.path.isdir(path) and not os.path.islink(path) else os.remove(path)


def train_into(cfg: TrainConfig, folder: str, resume: bool = False, hook: str | None = None) -> dict[str, Any]:
    """:func:`train` writing into ``folder`` (the staging folder; ``resume``: continuing from its newest
    checkpoint of these settings, else emptied first); the summary names ``cfg.out``'s files and carries the
    step training started at (``start_step``: 0, or the checkpoint's)."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    from fpgym.eval.protocol import VALIDATION_SEEDS
    from fpgym.registration import headline_level

    torch.set_num_threads(cfg.torch_threads)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # inherited by subprocess envs:
        os.environ.setdefault(var, "1")  # BLAS threads on 6×6 matrices only contend for the 2 cores (measured)
    checkpoint = latest_checkpoint(folder, cfg) if resume else None
    if resume and checkpoint is None:
        empty_staging(folder)
    work = replace(cfg, out=folder)
    fns = [_env_fn(cfg, k) for k in range(cfg.n_envs)]
    inner = SubprocVecEnv(fns) if cfg.n_envs > 1 else DummyVecEnv(fns)
    if checkpoint is not None:
        venv = VecNormalize.load(os.path.join(checkpoint[0], VECNORM_FILE), inner)
    else:
        venv = VecNormalize(inner, norm_obs=True, norm_reward=False, clip_obs=10.0, gamma=0.98)
    level = headline_level(cfg.env, cfg.env_kwargs)  # -v0: test; -v1: train (new seeds)
    try:
        curve = LearningCurve(cfg.eval_freq)
        validation = validation_curve(cfg, venv.observation_space.shape, level)
        if checkpoint is not None:
            path, state = checkpoint
            model = algo_class(cfg.algo).load(os.path.join(path, MODEL_FILE), env=venv, device="cpu")
            model.tensorboard_log = _tb_folder(folder)
            if os.path.isfile(os.path.join(path, REPLAY_FILE)):
                model.load_replay_buffer(os.path.join(path, REPLAY_FILE))
            curve.restore(state["curve"])
            if state.get("validation"):
                validation.restore(state["validation"])
            if os.path.isfile(os.path.join(path, DEPLOYED_FILE)):
                validation.load_deployed(os.path.join(path, DEPLOYED_FILE))
            start = int(model.num_timesteps)
            print(f"{cfg.out}: resuming from its checkpoint at step {start}", file=sys.stderr, flush=True)
        else:
            model = build_model(work, venv)
            start = 0
        callbacks = CallbackList(  # the validation curve (and its gate) before a checkpoint of the same step
            [
                curve,
                validation,
                Checkpoints(folder, cfg, curve, start, hook, validation),
                Progress(cfg.timesteps, enabled=cfg.progress_bar),
            ]
        )
        started = time.perf_counter()
        learn(model, cfg.timesteps - start, callbacks, reset_num_timesteps=checkpoint is None)
        seconds = time.perf_counter() - started
        validation.deploy()
        model.save(os.path.join(folder, MODEL_FILE))
        venv.save(os.path.join(folder, VECNORM_FILE))
        shape = venv.observation_space.shape
        network = network_record(
            cfg.algo,
            model.policy_kwargs,
            model.policy.observation_space,
            model.policy.action_space,
            use_sde=bool(getattr(model, "use_sde", False)),
            policy=POLICY_NAMES[1] if RECIPES[cfg.recipe]["critic_norm"] else "MlpPolicy",
        )
        save_run(
            folder, cfg.run_spec(shape), network, model.policy.state_dict(), venv.obs_rms, venv.clip_obs, venv.epsilon
        )
    finally:
        try:
            venv.close()
        except WORKER_ERRORS:  # a dead worker: already reported
            pass
    curve.write(os.path.join(folder, TRAINING_CURVE_FILE))
    validation.write(os.path.join(folder, CURVE_FILE))
    rows = scorecard_rows(cfg, os.path.join(folder, MODEL_FILE), VALIDATION_SEEDS[: cfg.eval_episodes], level)
    table = aggregate(rows)
    path = os.path.join(cfg.out, MODEL_FILE)
    summary = {
        "config": asdict(cfg),
        "model": path,
        "episodes": rows,
        "aggregate": table,
        "table": markdown_table(table),
        "curve": validation.rows,
        "train_seconds": seconds,
        "start_step": start,
        "policy_steps_per_s": (cfg.timesteps - start) / seconds if seconds > 0 else float("nan"),
    }
    with open(os.path.join(folder, "scorecards.json"), "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2, default=float)
    with open(os.path.join(folder, "scorecards.md"), "w", encoding="utf-8") as f:
        f.write(summary["table"] + "\n")
    for _, state_folder in _states(folder):  # the run is whole: its resumable states are no longer needed
        shutil.rmtree(state_folder, ignore_errors=True)
    return summary


CURVE_FILE = "learning_curve.csv"
"""A run's learning curve: full evaluations of its deployed policy on validation seeds
(:mod:`fpgym.learn.validation`)."""
TRAINING_CURVE_FILE = "training_curve.csv"
"""The scorecards of a run's training episodes, per ``eval_freq`` interval (:class:`LearningCurve`; exploration
included: not the curve to judge a policy by)."""
CURVE_PLOT = "learning_curve.png"
"""The learning curve's plot, which ``train.py`` draws beside the run (with the ``viz`` extra's matplotlib; skipped
without it)."""


def validation_curve(cfg: TrainConfig, obs_shape: tuple[int, ...], level: str) -> Any:
    """The run's :class:`fpgym.learn.validation.ValidationCurve`: its first ``eval_episodes`` validation seeds at
    the headline ``level``, and with the gate (the recipe's) :data:`fpgym.learn.validation.GATE_SEEDS`' first
    ``LEARNER["gate_episodes"]`` at the training level."""
    from fpgym.eval.protocol import VALIDATION_SEEDS
    from fpgym.learn.validation import GATE_SEEDS, ValidationCurve

    gate = RECIPES[cfg.recipe]["gate"]
    return ValidationCurve(
        cfg.run_spec(obs_shape),
        cfg.eval_freq,
        VALIDATION_SEEDS[: cfg.eval_episodes],
        level,
        policy_period=cfg.policy_period,
        gate_seeds=GATE_SEEDS[: LEARNER["gate_episodes"]] if gate else (),
        gate_level=cfg.randomize,
        actor_starts=cfg.actor_starts if cfg.residual else 0,
    )


class LearningCurve(BaseCallback):
    """Logs the scorecard of every finished training episode (``scorecard/<key>`` in the SB3 logger and
    TensorBoard, averaged per ``eval_freq`` interval) and keeps their curve (:data:`TRAINING_CURVE_FILE`): per
    interval, the policy steps, the episodes and their mean e3 RMS, e3 max, e1 max and success — exploration
    included. The learning curve to judge a policy by is the validation one (:func:`validation_curve`).

    Args:
        eval_freq: policy steps per interval.
    """

    KEYS = ("force_err_rms_n", "force_err_max_n", "pos_err_max_m", "success")

    def __init__(self, eval_freq: int) -> None:
        super().__init__()
        self.eval_freq = int(eval_freq)
        self.rows: list[dict[str, float]] = []
        self._episodes: list[dict[str, Any]] = []
        self._next = self.eval_freq

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            card = info.get("scorecard")
            if card is not None:
                self._episodes.append(card)
                for key in self.KEYS:
                    value = float(card[key])
                    if np.isfinite(value):
                        self.logger.record_mean(f"scorecard/{key}", value)
        if self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self._close_interval()
            self.logger.dump(self.num_timesteps)
        return True

    def _close_interval(self) -> None:
        if not self._episodes:
            return
        self.rows.append(self.point(self.num_timesteps, self._episodes))
        self._episodes = []

    @classmethod
    def point(cls, timesteps: int, cards: Sequence[dict[str, Any]]) -> dict[str, float]:
        """One row of the curve: the policy steps, the episodes and the mean of each :attr:`KEYS` over the
        scorecards ``cards`` (its finite values; nan where there are none)."""
        row = {"timesteps": float(timesteps), "episodes": float(len(cards))}
        for key in cls.KEYS:
            values = [float(c[key]) for c in cards if np.isfinite(float(c[key]))]
            row[key] = float(np.mean(values)) if values else float("nan")
        return row

    def _on_training_end(self) -> None:
        self._close_interval()

    def state(self) -> dict[str, Any]:
        """The curve so far, as JSON data (a checkpoint's: :meth:`restore` continues it)."""
        episodes = [{key: float(card[key]) for key in self.KEYS} for card in self._episodes]
        return {"rows": self.rows, "next": self._next, "episodes": episodes}

    def restore(self, state: dict[str, Any]) -> None:
        """Continues the curve of a checkpoint (:meth:`state`)."""
        self.rows = [dict(row) for row in state["rows"]]
        self._next = int(state["next"])
        self._episodes = list(state["episodes"])

    def write(self, path: str) -> None:
        """The curve as CSV."""
        keys = ("timesteps", "episodes", *self.KEYS)
        with open(path, "w", encoding="utf-8") as f:
            f.write(",".join(keys) + "\n")
            for row in self.rows:
                f.write(",".join(f"{row[k]:.6g}" for k in keys) + "\n")


class Progress(BaseCallback):
    """A tqdm bar on a terminal; one line per 5 % of the run (with the rate) when stderr is not one (piped).

    Args:
        total: the run's policy steps.
        enabled: ``False``: silent.
    """

    def __init__(self, total: int, enabled: bool = True) -> None:
        super().__init__()
        self.total, self.enabled = int(total), bool(enabled)
        self._bar: Any = None
        self._next = 0
        self._t0 = 0.0

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        if self.enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc="policy steps", unit="step", file=sys.stderr)

    def _on_step(self) -> bool:
        if self._bar is not None:
            self._bar.update(self.num_timesteps - self._bar.n)
        elif self.enabled and self.num_timesteps >= self._next:
            rate = self.num_timesteps / max(time.perf_counter() - self._t0, 1e-9)
            print(f"{self.num_timesteps}/{self.total} policy steps ({rate:.0f}/s)", file=sys.stderr, flush=True)
            self._next += max(self.total // 20, 1)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()


__all__ = [
    "ALGOS",
    "CHECKPOINTS",
    "RESIDUAL_INIT_STD",
    "WORKER_ERRORS",
    "Checkpoints",
    "TrainConfig",
    "WorkerDiedError",
    "algo_class",
    "build_model",
    "checkpoint_step",
    "comparable_config",
    "empty_staging",
    "latest_checkpoint",
    "learn",
    "make_env",
    "scorecard_rows",
    "settle_staging",
    "start_at_zero",
    "train",
    "train_env_seed",
    "train_into",
]
