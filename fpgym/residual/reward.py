"""The residual reward: what a residual policy is paid per policy step (:class:`fpgym.residual.wrapper.Residual`).

``reward="residual"`` (the default; ``"env"``: the sum of the env's rewards over the policy step), per
policy step, O(1), every term in ``info`` (``residual_reward_*``, adding up to the reward exactly): with
``x = force_err_n / force_scale_n`` (``ResidualReward.force_scale_n``; ``None``: the task's scale, 10 N PUMA,
0.5 N IRB140) at each inner step,

* ``residual_reward_force = −w_force · mean(huber(x))`` (quadratic below 1, linear above),
* ``residual_reward_peak = −w_peak · max(0, max|x| − 1)`` (peaks beyond one scale),
* ``residual_reward_pos = −w_pos · mean(pos_err_m) / 1 mm`` (the task-frame position error, e1; the insertion's
  lateral offset),
* ``residual_reward_progress = sum(reward_progress)`` of the env (burr removed, depth gained),
* ``residual_reward_size = −w_size · mean(a²)`` and ``residual_reward_change = −w_change · mean((a − a_prev)²)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fpgym.residual.defaults import REWARD

REWARDS = ("residual", "env")
"""What a residual policy is rewarded with (:class:`fpgym.residual.wrapper.Residual`): the residual reward, or the
env's."""
REWARD_TERMS = (
    "residual_reward_force",
    "residual_reward_peak",
    "residual_reward_pos",
    "residual_reward_progress",
    "residual_reward_size",
    "residual_reward_change",
)


@dataclass(frozen=True)
class ResidualReward:
    """Weights of the residual reward (module docstring; defaults: :data:`fpgym.residual.defaults.REWARD`).

    Attributes:
        w_force: Huber force-error term.
        w_peak: peak term.
        w_pos: position term (per mm).
        w_size: residual size, mean(a²).
        w_change: residual change between policy steps, mean((a − a_prev)²).
        force_scale_n: the force error of one unit of x [N] (``None``: the task's ``force_scale_n``; train.py's
            IRB140 default, :data:`fpgym.residual.defaults.TRAINING`, is about twice the expert's ``train``-level
            e3 RMS: at the task's 0.5 N the force terms of a residual that doubles the expert's error are ≈ 10⁻³
            per step, below SAC's entropy bonus, and the policy drifts).
    """

    w_force: float = REWARD["w_force"]
    w_peak: float = REWARD["w_peak"]
    w_pos: float = REWARD["w_pos"]
    w_size: float = REWARD["w_size"]
    w_change: float = REWARD["w_change"]
    force_scale_n: float | None = REWARD["force_scale_n"]


def huber(x: float) -> float:
    """Huber loss with δ = 1: x²/2 below 1, |x| − 1/2 above."""
    ax = abs(x)
    return 0.5 * x * x if ax <= 1.0 else ax - 0.5


def reward_terms(
    w: ResidualReward,
    force_terms: float,
    peak: float,
    pos: float,
    progress: float,
    a: np.ndarray,
    change: np.ndarray,
    n: int,
    diverged: bool,
) -> tuple[float, ...]:
    """The terms of :data:`REWARD_TERMS` of one policy step of ``n`` inner steps: the sums over them of huber(x)
    and of the position error [m], the largest |x|, the env's progress reward, the residual ``a`` and its change
    since the last policy step (a diverged step earns no progress)."""
    return (
        -w.w_force * force_terms / n,
        -w.w_peak * max(0.0, peak - 1.0),
        -w.w_pos * pos / n / 1e-3,
        0.0 if diverged else progress,
        -w.w_size * float(a @ a) / a.size,
        -w.w_change * float(change @ change) / a.size,
    )
