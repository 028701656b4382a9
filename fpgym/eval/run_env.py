"""The env a saved run acts in, rebuilt from its ``run.json`` (:mod:`fpgym.policies.saved_run`), and the check
that a saved model can act in an env before anything runs (``baselines/evaluate.py``).

The run's env is the fpgym env inside the wrappers it was trained in: the scorecard, and
:class:`fpgym.wrappers.Residual` over the run's expert (a model trained from scratch: over a zero expert with full
authority). It lives here, above the wrappers, while the run's format and its policy stay below them.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from fpgym.policies.saved_run import RunSpec, load_run


def make_run_env(spec: RunSpec, env_kwargs: dict[str, Any] | None = None, scorecard: bool = True) -> gym.Env:
    """The env a run's policy acts in: the fpgym env (``spec.env_kwargs`` updated by ``env_kwargs``), with the
    scorecard, inside the :class:`fpgym.wrappers.Residual` wrapper (over the run's expert, or over a zero expert
    with full authority for a model trained from scratch)."""
    from fpgym.experts import ZeroPolicy
    from fpgym.wrappers import Residual, ResidualReward, Scorecard

    env: gym.Env = gym.make(spec.env, **{**spec.env_kwargs, **(env_kwargs or {})})
    if scorecard:
        env = Scorecard(env)
    expert = spec.expert if spec.residual else ZeroPolicy(env)
    return Residual(
        env,
        expert=expert,
        scale=spec.scale,
        policy_period=spec.policy_period,
        observation=spec.observation,
        history=spec.history,
        reward=spec.reward,
        space=spec.space,
        weights=ResidualReward(force_scale_n=spec.reward_force_scale_n),
    )


def check_compatible(model_path: str, env_id: str, env_kwargs: dict[str, Any] | None = None) -> None:
    """Refuses (a one-line ``ValueError`` naming both) a saved model that cannot act in ``env_id``: a run trained
    on another env, or a model whose observation space does not fit the env's (as the run's wrappers shape it)."""
    run = load_run(model_path)
    if run.spec is not None:
        if run.spec.env != env_id:
            raise ValueError(f"{model_path} was trained on {run.spec.env}, not {env_id}")
        env = make_run_env(run.spec, {"randomize": "none", **(env_kwargs or {})}, scorecard=False)
    else:
        env = gym.make(env_id, **(env_kwargs or {}))
    try:
        run.check(env)
    finally:
        env.close()


__all__ = ["check_compatible", "make_run_env"]
