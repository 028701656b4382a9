"""Behaviour cloning from expert demonstrations (extras ``offline`` and ``train``; behind ``baselines/train_bc.py``).

:func:`train` fits an MLP ``obs → action`` by mean-squared error on the transitions of Minari datasets
(:mod:`fpgym.learn.demonstrations`): observations standardised with the data's mean and standard deviation
(clipped to ±10 standard deviations, as SB3's ``VecNormalize``), actions standardised the same way (the PUMA's
voltages are a few hundredths of the range: an unscaled MSE would hardly see them), Adam with a cosine-decayed
learning rate, one torch thread by default. The result is a :class:`fpgym.policies.bc_policy.BCPolicy`: the
network's weights as NumPy arrays and the normalisation, saved as one ``.npz`` — acting needs neither torch nor
Minari, nor this module.

:func:`fpgym.eval.runner.rollout` and :func:`fpgym.eval.runner.run_jobs` take a saved policy's ``.npz`` path as a
policy name (and :func:`rollout` a policy object), so BC rows and the expert's are the same rows and go through
:func:`fpgym.eval.protocol.summarize` together.

A BC policy on the env's observation sees only that: the experts' internal states (the torque-split controller's
correction units and force integral, the IRB140's state machine and PI integrals) are not in it, and nothing
corrects the drift away from the demonstrated states — the classic compounding error of behaviour cloning. With
``observation="policy"`` it learns on the recorded policy observation instead (the expert's signals, task-frame
errors, history: :mod:`fpgym.residual.observation`) and acts with the expert riding along; ``base`` lets the network
give the change from the expert's previous action or from the last accepted command rather than the whole action,
and ``ignore`` hides parts of the observation. docs/demonstrations.md tabulates what each gets.

Torch is imported only inside :func:`train`.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from fpgym.policies.bc_policy import ACTIVATIONS, OBS_CLIP, BCPolicy, _json_default
from fpgym.policies.versions import version_record

OBSERVATIONS = ("env", "policy")
LABELS = ("action", "expert", "residual")
BASES = ("none", "expert", "command")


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
        observation: what the policy sees: ``"env"`` (the env's observation) or ``"policy"`` (the recorded policy
            observation; the policy then acts with the expert riding along,
            :class:`fpgym.residual.observation.ExpertObserved`).
        label: what it learns: ``"action"`` (what the env received), ``"expert"`` (the expert's own action on
            the step: the clean label of a noisy or a learner's episode) or ``"residual"`` (a replay of residual
            runs: their residual at each policy step, on their own policy observation; needs ``observation
            ="policy"``, ``base="none"``; the policy is then a residual over the runs' expert, acting through
            :class:`fpgym.residual.observation.ExpertCorrected`).
        base: ``"none"`` (the network gives the action), ``"expert"`` (it gives the change from the expert's
            action at the previous step, the last signal of the policy observation's ``expert`` part, to which the
            policy adds it: the network's error is then a fraction of a step's change, not of the action's range)
            or ``"command"`` (the change from the last command the robot accepted, where its observation holds
            one: the IRB140's joint targets, ``RobotInterface.command_in_observation``).
        ignore: parts of the env's observation (names of its ``obs_layout``, e.g. the IRB140's ``q_cmd``) the
            network does not see (their inputs are zero in training and their first-layer weights zero after):
            the IRB140's last accepted joint targets are the policy's own last action, which in the expert's data
            equals the expert's previous action exactly, so a clone may lean on either and drift off the data.
    """

    hidden: tuple[int, ...] = (256, 256)
    activation: str = "relu"
    steps: int = 4000
    batch_size: int = 256
    learning_rate: float = 1e-3
    weight_decay: float = 0.0
    seed: int = 0
    torch_threads: int = 1
    observation: str = "env"
    label: str = "action"
    base: str = "none"
    ignore: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        self.ignore = tuple(str(name) for name in self.ignore)
        if self.observation not in OBSERVATIONS or self.label not in LABELS or self.base not in BASES:
            raise ValueError(
                f"observation must be one of {OBSERVATIONS}, label one of {LABELS} and base one of "
                f"{BASES}, got {self.observation!r}, {self.label!r}, {self.base!r}"
            )
        if self.label == "residual" and (self.observation != "policy" or self.base != "none" or self.ignore):
            raise ValueError(
                "label='residual' learns the runs' residual on their own policy observation: it needs "
                "observation='policy', base='none' and nothing ignored"
            )
        if self.base == "expert" and self.observation != "policy":
            raise ValueError(
                "base='expert' adds to the expert's previous action, which only the policy observation "
                "holds (observation='policy')"
            )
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


def train(
    datasets: Any, config: BCConfig | None = None, progress: Callable[[int, float], None] | None = None
) -> BCPolicy:
    """Fits a :class:`BCPolicy` on the transitions of Minari datasets (module docstring).

    Args:
        datasets: a ``minari.MinariDataset`` or several, of the same env
            (:func:`fpgym.learn.demonstrations.collect`'s, or any Minari dataset with a Box observation and action
            space).
        config: the settings (default :class:`BCConfig`).
        progress: called as ``progress(step, loss)`` every 10 % of the steps (``loss``: the minibatch MSE in
            standardised action units).

    Returns:
        The policy; ``policy.info`` records the datasets, their env (from their ``fpgym`` metadata, if they have it)
        with its versions and resolved kwargs (:func:`fpgym.policies.versions.version_record`), the settings, the
        final MSE over all transitions and the training time [s].

    Raises:
        ValueError: datasets of other spaces or of several envs, an ``fpgym`` record naming an env that is not a
            registered fpgym id or kwargs it does not take, or episodes that are corrupt
            (:func:`fpgym.learn.demonstrations.transitions`); all before the first gradient step.
    """
    import gymnasium as gym

    from fpgym.learn.demonstrations import fpgym_metadata, transitions

    cfg = config or BCConfig()
    base: tuple[int, int] | None = None
    datasets = [datasets] if not isinstance(datasets, (list, tuple)) else list(datasets)
    if not datasets:
        raise ValueError("no datasets to learn from")
    for d in datasets:
        if not (isinstance(d.observation_space, gym.spaces.Box) and isinstance(d.action_space, gym.spaces.Box)):
            raise ValueError(
                f"{d.id}: behaviour cloning needs Box observation and action spaces, the dataset has "
                f"{d.observation_space} and {d.action_space}"
            )
    spaces = {(tuple(d.observation_space.shape), tuple(d.action_space.shape)) for d in datasets}
    if len(spaces) != 1:
        raise ValueError(f"the datasets' observation and action shapes differ: {sorted(spaces)}")
    # a record, where there is one, is checked (a registered fpgym id, kwargs it takes) before anything is learnt
    records = [fpgym_metadata(d) if "fpgym" in d.storage.metadata else None for d in datasets]
    env_ids = {r["env_id"] for r in records if isinstance(r, dict)}
    if len(env_ids) > 1:
        raise ValueError(f"the datasets come from different envs: {sorted(env_ids)}")
    first = records[0] if isinstance(records[0], dict) else {}
    about = {
        "env_id": first.get("env_id"),
        "env_kwargs": {k: v for k, v in first.get("env_kwargs", {}).items() if k != "randomize"},
        "datasets": [d.id for d in datasets],
        "levels": sorted({r["level"] for r in records if isinstance(r, dict)}),
    }
    if cfg.label == "residual":
        return _train_residual(datasets, about, cfg, progress)
    observed: dict[str, Any] = {}
    if cfg.observation == "policy":
        from fpgym.learn.demonstrations import policy_observation_record

        record = policy_observation_record(datasets[0])
        experts = {r["expert"] for r in map(policy_observation_record, datasets) if r is not None}
        if len(experts) > 1:  # one expert rides along when the policy acts
            raise ValueError(f"the datasets' policy observations carry different experts' signals: {sorted(experts)}")
        if record is not None:
            observed = {"observation": "policy", "history": int(record["history"]), "expert": record["expert"]}
            if cfg.base == "expert":
                signals, stop = record.get("signals") or [], record["layout"]["expert"][1]
                n_act = int(np.prod(datasets[0].action_space.shape))
                if not signals or signals[-1] != "action" or stop - record["layout"]["expert"][0] < n_act:
                    raise ValueError(f"{datasets[0].id}: the expert's signals {signals} do not end with its action")
                base = (stop - n_act, stop)
    # every episode read and checked (shapes, finite, the keys there) before torch starts
    obs, act = transitions(datasets, cfg.observation, cfg.label)
    info = {**about, **observed}
    space = datasets[0].action_space
    scale = offset = None
    if cfg.base == "command":
        base, scale, offset = command_base(datasets[0])
    return fit(
        obs,
        act,
        space.low,
        space.high,
        cfg,
        info,
        progress,
        base,
        ignored_columns(datasets[0], cfg.ignore),
        scale,
        offset,
    )


def _train_residual(
    datasets: list[Any], about: dict[str, Any], cfg: BCConfig, progress: Callable[[int, float], None] | None
) -> BCPolicy:
    """:func:`train` with ``label="residual"``: a residual over the runs' expert, fitted on their policy steps
    (``about``: the datasets' part of the policy's ``info``)."""
    from fpgym.learn.demonstrations import residual_record, transitions
    from fpgym.policies.bc_policy import RESIDUAL_KEYS

    obs, act = transitions(datasets, "policy", "residual")  # checked, the settings equal across the datasets
    record = residual_record(datasets[0])
    assert record is not None
    settings = {k: record[k] for k in RESIDUAL_KEYS}
    info = {
        **about,
        "observation": "policy",
        "expert": settings["expert"],
        "history": settings["history"],
        "residual": settings,
    }
    ones = np.ones(act.shape[1])
    return fit(obs, act, -ones, ones, cfg, info, progress)


def command_base(dataset: Any) -> tuple[tuple[int, int], np.ndarray, np.ndarray]:
    """The last accepted command in the dataset env's observation, as a base ``(part, scale, offset)``.

    Raises:
        ValueError: the env's observation holds no command (the PUMA's voltages are not observed).
    """
    from fpgym.learn.demonstrations import recover_env

    env = recover_env(dataset)
    found = env.unwrapped.interface.command_in_observation()
    size = int(np.prod(env.observation_space.shape))
    env.close()
    if found is None:
        raise ValueError(
            f"{dataset.id}: the env's observation holds no command to act as a change from (base='command')"
        )
    part, scale, offset = found
    start, stop, _ = part.indices(size)
    return (start, stop), np.asarray(scale, np.float64), np.asarray(offset, np.float64)


def ignored_columns(dataset: Any, names: tuple[str, ...]) -> list[int]:
    """The observation's columns of the env's ``obs_layout`` parts ``names`` (the env built from the dataset's
    checked record).

    Raises:
        ValueError: a name the env's layout does not have.
    """
    if not names:
        return []
    from fpgym.learn.demonstrations import recover_env

    env = recover_env(dataset)
    layout, size = env.unwrapped.obs_layout, int(np.prod(env.observation_space.shape))
    env.close()
    unknown = sorted(set(names) - set(layout))
    if unknown:
        raise ValueError(f"ignore names {unknown}, not parts of the observation ({', '.join(layout)})")
    return sorted({i for name in names for i in range(*layout[name].indices(size))})


def fit(
    obs: np.ndarray,
    act: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    config: BCConfig | None = None,
    info: dict[str, Any] | None = None,
    progress: Callable[[int, float], None] | None = None,
    base: tuple[int, int] | None = None,
    ignore: list[int] | None = None,
    base_scale: np.ndarray | None = None,
    base_offset: np.ndarray | None = None,
) -> BCPolicy:
    """Fits a :class:`BCPolicy` on arrays of observations and actions (what :func:`train` does once it has read the
    datasets; DAgger, :mod:`fpgym.learn.dagger`, calls it on its aggregate).

    Args:
        obs: observations (N, n), finite.
        act: actions (N, m), finite.
        low, high: the action space's bounds.
        config: the settings (default :class:`BCConfig`).
        info: what to record in ``policy.info`` (the transitions, settings, final MSE and training time are added).
        progress: as :func:`train`'s.
        base: ``(start, stop)`` of the observations' slice the network's output is added to (``None``: none).
        ignore: observation columns the network does not see (zero inputs; zero first-layer weights after).
        base_scale, base_offset: the base's affine map (default 1 and 0).

    Raises:
        ValueError: no transitions, or observations and actions that do not pair up.
    """
    from fpgym.extras import require

    require("train", "torch", what="behaviour cloning")
    import torch

    cfg = config or BCConfig()
    if len(obs) < 1 or len(obs) != len(act) or obs.ndim != 2 or act.ndim != 2:
        raise ValueError(f"need N >= 1 paired observations (N, n) and actions (N, m), got {obs.shape} and {act.shape}")
    scale = np.ones(act.shape[1]) if base_scale is None else np.asarray(base_scale, np.float64)
    offset = np.zeros(act.shape[1]) if base_offset is None else np.asarray(base_offset, np.float64)
    target = act.astype(np.float64) - (scale * obs[:, slice(*base)] + offset if base is not None else 0.0)
    obs_mean, obs_std = _standardise(obs)
    act_mean, act_std = _standardise(target)
    x = np.clip((obs - obs_mean) / obs_std, -OBS_CLIP, OBS_CLIP)
    y = (target - act_mean) / act_std
    ignore = sorted(set(ignore or []))
    x[:, ignore] = 0.0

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
        layers = [
            (m.weight.detach().numpy().T.astype(np.float64), m.bias.detach().numpy().astype(np.float64))
            for m in linears
        ]
        layers[0][0][ignore, :] = 0.0  # the inputs it never saw
    finally:
        torch.set_num_threads(threads)
    info = {
        **(info or {}),
        "transitions": int(len(x)),
        "config": asdict(cfg),
        "loss": final,
        "ignored": ignore,
        "train_seconds": seconds,
    }
    if isinstance(info.get("env_id"), str):  # the env the policy acts in: its versions and resolved kwargs
        info.update(version_record(info["env_id"], info.get("env_kwargs", {})))
    info = json.loads(json.dumps(info, default=_json_default))  # as save() writes and load() reads it
    return BCPolicy(layers, obs_mean, obs_std, act_mean, act_std, low, high, cfg.activation, info, base, scale, offset)


def rollout(
    policy: Callable[[np.ndarray], np.ndarray],
    env_id: str,
    seed: int,
    env_kwargs: dict[str, Any] | None = None,
    label: str = "bc",
) -> dict[str, Any]:
    """One seeded episode of ``policy`` as :func:`fpgym.eval.runner.rollout` runs it (the env in
    :class:`fpgym.wrappers.Scorecard`, a :class:`BCPolicy` checked against the env first); returns its row (the
    scorecard plus ``env``, ``policy`` = ``label``, ``seed``, ``return``) with ``randomize``. A saved policy's path
    goes to :func:`fpgym.eval.runner.run_jobs` like any named policy."""
    from fpgym.eval.runner import rollout as evaluation_rollout

    kwargs = dict(env_kwargs or {})
    row, _ = evaluation_rollout(env_id, policy, int(seed), kwargs, label=label)
    return {**row, "randomize": kwargs.get("randomize", "none")}


__all__ = ["BASES", "LABELS", "OBSERVATIONS", "BCConfig", "BCPolicy", "command_base", "fit", "rollout", "train"]
