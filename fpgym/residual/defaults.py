"""The one table of the residual's and its training's defaults (docs/residual.md, "Defaults").

Every default a residual policy is built or trained with is written here once, with its provenance; the residual
spaces (:mod:`fpgym.residual.space`), the wrapper and its reward (:mod:`fpgym.residual.wrapper`,
:mod:`fpgym.residual.reward`), the training (:class:`fpgym.learn.rl_training.TrainConfig`), ``train.py``'s help
strings and the RL Zoo's ``hyperparams/fpgym_*.yml`` read it (``tests/residual/test_residual_space.py`` fails when a
YAML
file and this table disagree). The robot's side of a default is named by its interface's ``kind``: ``"drives"``
(the PUMA's voltages at 1 kHz) or ``"link"`` (the IRB140's joint targets at 33 Hz).

This module imports nothing.
"""

from __future__ import annotations

from typing import Any, NamedTuple


class Authority(NamedTuple):
    """A residual space's authority, in the space's units: ``default`` unless told, at most ``max``."""

    default: float
    max: float


AUTHORITY: dict[str, Authority] = {
    # the PUMA experts' "action": the six normalised amplifier inputs; 0.03 = 3 V of ±100 V (uniform random residuals
    # at it keep the expert's success on the train level, tests/residual/test_residual_space.py); at 2 clip(expert + 2a)
    # reaches every action
    "puma.action": Authority(0.03, 2.0),
    # the PUMA experts' "task" space (insertion axis): at 1 (±5 N of set point, ±1 mm of plan depth, the train
    # level's surface offset) random residuals keep the expert's success on the train level; at 4 they do not
    # (tests/residual/test_residual_space.py)
    "puma.task": Authority(1.0, 4.0),
    # the IRB140 expert's "task" space on the surface tasks and on the insertion, in its own terms: at 1 random
    # residuals keep its train-level success, at 4 every episode fails (measured; docs/residual.md)
    "irb140.surface": Authority(1.0, 4.0),
    "irb140.insert": Authority(1.0, 4.0),
    # the IRB140 expert's "task-feed" space (the surface space and the feed): at 1 random residuals keep its -v0
    # train-level success, at 4 they do not (tests/residual/test_residual_space.py)
    "irb140.feed": Authority(1.0, 4.0),
    # the IRB140 expert's "action": its joint targets normalised to the half-ranges (≈ 3 rad): 3e-4 ≈ 1 mrad per
    # joint (at 3e-3 random residuals make its episodes fail)
    "irb140.action": Authority(3e-4, 2.0),
    # an expert that is a plain callable (no residual spaces of its own): "action" only
    "callable.action": Authority(0.1, 2.0),
    # no expert (fpgym.experts.ZeroPolicy, from scratch): the whole action
    "zero.action": Authority(1.0, 2.0),
}
"""The residual spaces' authorities (:class:`fpgym.residual.space.ResidualSpace` ``default_scale``,
``max_scale``)."""

WRAPPER: dict[str, Any] = {
    "policy_period": 1,  # inner env steps per policy step (train.py's per robot: TRAINING)
    "observation": "policy",  # the policy observation (fpgym.residual.observation)
    "history": 3,  # policy steps of error history in the observation
    "reward": "residual",  # the residual reward (fpgym.residual.reward)
}
"""The residual wrapper's defaults (:class:`fpgym.residual.wrapper.Residual`, and
:class:`fpgym.residual.observation.ExpertCorrected` acting as it on the bare env)."""

REWARD: dict[str, float | None] = {
    "w_force": 1.0,  # Huber force-error term
    "w_peak": 1.0,  # peaks beyond one force scale
    "w_pos": 0.1,  # position error, per mm
    "w_size": 0.05,  # residual size, mean(a²)
    "w_change": 0.1,  # residual change between policy steps
    "force_scale_n": None,  # None: the task's force_scale_n (10 N PUMA, 0.5 N IRB140); train.py's: TRAINING
}
"""The residual reward's weights (:class:`fpgym.residual.reward.ResidualReward`)."""

TRAINING: dict[str, dict[str, Any]] = {
    # the PUMA's 1 kHz drives: a 100 Hz policy, 40 000 policy steps (≈ 90 PumaInsert episodes; ≈ 5 minutes with the
    # gate's and the curve's evaluations on 2 cores, two runs side by side: docs/learning.md — 100 000 before the
    # learner's recipes, where the plain learner had not returned to its base by the end), one gradient step per
    # 8 transitions; the critic's warm-up 5 000 steps; the authority: its space's default
    "drives": {
        "timesteps": 40_000,
        "policy_period": 10,
        "learning_starts": 2_000,
        "train_freq": 8,
        "reward_force_scale_n": None,
        "critic_warmup": 5_000,
        "scale": {},
    },
    # the IRB140's 33 Hz link: a policy at every link period (its expert's rate), 20 000 policy steps (≈ 45
    # Irb140Polish episodes, ≈ 6 minutes on 2 cores; 60 000 before the learner's recipes), one gradient step per
    # transition (they are 30x rarer per simulated second); the critic's warm-up 3 000 steps; a reward
    # force scale of 0.05 N, about twice the expert's train-level e3 RMS (at the task's 0.5 N the reward is flat
    # where the policy learns, measured); the "task" space at half its default authority: trained on the train
    # level's workpieces its corrections carry over to the test level's 4-12x stiffer ones, and at 1 they cost 2.3x
    # more there than at 0.5 (e3 RMS 0.64 against 0.28 N on 5 validation seeds, one 20 000-step run each; the
    # expert 0.16 N; docs/residual.md, "Training")
    "link": {
        "timesteps": 20_000,
        "policy_period": 1,
        "learning_starts": 1_000,
        "train_freq": 1,
        "reward_force_scale_n": 0.05,
        "critic_warmup": 3_000,
        "scale": {"task": 0.5, "task-feed": 0.5},
    },
}
"""``train.py``'s defaults per robot interface kind (without flags; docs/residual.md, "Training"): ``scale`` maps a
residual space to train.py's authority in it where it is not the space's default."""

LEARNER: dict[str, Any] = {
    "algo": "sac",
    "net_arch": (128, 128),  # hidden layers of the actor and the critic
    "batch_size": 256,
    "buffer_size": 200_000,
    "gradient_steps": 1,
    "gamma": 0.98,
    "learning_rate": 3e-4,
    "ppo_n_steps": 1024,  # PPO: rollout steps (split over the vector env's envs, at least 64 each)
    "ppo_n_epochs": 5,
    "init_std": 0.1,  # a residual's initial exploration std, in units of its authority (SB3's: ≈ 1)
    "eval_freq": 5_000,  # policy steps between the learning curve's validation evaluations (and the gate's)
    "checkpoint_freq": 10_000,  # policy steps between checkpoints (with the gate: a multiple of eval_freq)
    "recipe": "gated",  # the learner's recipe (RECIPES)
    "gate_episodes": 5,  # the acceptance gate's episodes per check (validation seeds 30010-, the training level)
}
"""The learner's settings (:func:`fpgym.learn.rl_training.build_model`; SAC/TD3/PPO)."""


RECIPES: dict[str, dict[str, Any]] = {
    # SAC as SB3 has it, with the zero start (a zero output mean, an initial std of init_std, a zero-residual
    # warm-up of learning_starts steps): the learner before issue 40
    "plain": {"critic_warmup": False, "explore_std": None, "critic_norm": False, "gate": False},
    # + a critic warm-up: after learning_starts, the critic alone learns on the base's own transitions for the
    # robot's critic_warmup policy steps (TRAINING), the actor and SAC's temperature frozen (their learning rate 0):
    # Silver et al. 2018 ("Residual Policy Learning", actor learning rate 0 until the critic settles), ResFiT 2025
    "warmup": {"critic_warmup": True, "explore_std": None, "critic_norm": False, "gate": False},
    # + small exploration: SAC's initial std and its entropy target those of a Gaussian of 0.05 of the authority
    # (ResFiT's σ ≈ 0.05; SB3's target, -dim, is the entropy of σ ≈ 0.09 per dimension, before the tanh)
    "explore": {"critic_warmup": True, "explore_std": 0.05, "critic_norm": False, "gate": False},
    # + a normalised critic: LayerNorm after every hidden layer of the Q networks (ResFiT, DAWN)
    "norm": {"critic_warmup": True, "explore_std": 0.05, "critic_norm": True, "gate": False},
    # + the acceptance gate: the deployed actor changes only to a candidate that scores no worse than it (success,
    # e3 RMS, e3 max) on gate_episodes validation episodes at the training level (fpgym.learn.validation)
    "gated": {"critic_warmup": True, "explore_std": 0.05, "critic_norm": True, "gate": True},
}
"""The residual learner's recipes (``train.py --recipe``; docs/learning.md, "The ablation"): each adds one component
to the one before it."""


def training_defaults(kind: str) -> dict[str, Any]:
    """``train.py``'s defaults on a robot interface of ``kind`` (``"drives"``, ``"link"``), without ``scale``.

    Raises:
        ValueError: another kind.
    """
    if kind not in TRAINING:
        raise ValueError(f"no training defaults for a robot interface of kind {kind!r}; kinds: {sorted(TRAINING)}")
    return {k: v for k, v in TRAINING[kind].items() if k != "scale"}


def training_scale(kind: str, space: str, default_scale: float) -> float:
    """``train.py``'s authority in the residual space ``space`` on a robot of ``kind`` (the space's own
    ``default_scale`` unless :data:`TRAINING` says otherwise)."""
    return float(TRAINING[kind]["scale"].get(space, default_scale))
