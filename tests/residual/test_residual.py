"""fpgym.wrappers.Residual: zero residual ≡ expert (bit-identical), slower policy rate, the policy observation and
the residual reward, API conformance."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import per_id, short_kwargs
from gymnasium.utils.env_checker import check_env as gym_check_env

import fpgym
from fpgym.residual.reward import REWARD_TERMS, huber
from fpgym.wrappers import Residual


@pytest.mark.parametrize("env_id", per_id())
@pytest.mark.parametrize(
    "observation, space", [("env", None), ("policy", None), ("policy", "action"), ("policy", "task")]
)
def test_zero_residual_is_the_expert(env_id: str, observation: str, space: str | None) -> None:
    """In every residual space every expert offers (the additive ``"action"`` and its own terms, ``"task"``)."""
    _zero_is_the_expert(env_id, observation, space)


@pytest.mark.parametrize(
    "env_id", per_id([i for i in fpgym.registration.latest_ids() if "Irb140" in i and "Insert" not in i])
)
def test_zero_feed_residual_is_the_expert(env_id: str) -> None:
    """And in the IRB140 surfaces' ``"task-feed"`` space."""
    _zero_is_the_expert(env_id, "policy", "task-feed")


def _zero_is_the_expert(env_id: str, observation: str, space: str | None) -> None:
    plain = gym.make(env_id, **short_kwargs(env_id))
    expert = fpgym.make_expert(plain)
    obs, _ = plain.reset(seed=0)
    expert_obs, expert_rewards = [obs], []
    while True:
        obs, reward, terminated, truncated, _ = plain.step(expert(obs))
        expert_obs.append(obs)
        expert_rewards.append(reward)
        if terminated or truncated:
            break
    wrapped = Residual(
        gym.make(env_id, **short_kwargs(env_id)), scale=0.2, observation=observation, reward="env", space=space
    )
    obs, _ = wrapped.reset(seed=0)
    part = wrapped.policy_layout["env"] if observation == "policy" else slice(None)
    residual_obs, residual_rewards = [obs[part]], []
    while True:
        obs, reward, terminated, truncated, _ = wrapped.step(np.zeros(wrapped.action_space.shape, dtype=np.float32))
        residual_obs.append(obs[part])
        residual_rewards.append(reward)
        if terminated or truncated:
            break
    assert np.array_equal(np.array(expert_obs), np.array(residual_obs))
    assert expert_rewards == residual_rewards


def test_policy_period_and_residual_effect() -> None:
    env = Residual(gym.make("fpgym/PumaPolish-v0", duration_s=0.4, ramp_s=0.1), scale=0.05, policy_period=10)
    obs, _ = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.zeros(6, dtype=np.float32))
    assert info["residual_inner_steps"] == 10 and env.unwrapped.step_index == 10
    base = gym.make("fpgym/PumaPolish-v0", duration_s=0.4, ramp_s=0.1)
    ref = Residual(base, scale=0.05, policy_period=10)
    ref.reset(seed=0)
    pushed, *_ = ref.step(np.ones(6, dtype=np.float32))
    assert not np.array_equal(pushed, obs)  # the residual acts
    with pytest.raises(ValueError):
        env.step(np.full(6, np.nan, dtype=np.float32))


@pytest.mark.parametrize(
    "env_id, kwargs, size",
    [
        ("fpgym/PumaPolish-v0", {}, 45 + 9 + 3 + 3),
        ("fpgym/PumaPolish-v0", {"wrist_sensor": True}, 51 + 9 + 3 + 2 * 3),
        ("fpgym/Irb140Polish-v0", {}, 13 + 22 + 6 + 6 * 3),
        ("fpgym/Irb140Insert-v0", {}, 13 + 22 + 6 + 6 * 3),
    ],
)
def test_the_policy_observation(env_id: str, kwargs: dict, size: int) -> None:
    """Documented parts: the env's observation, the expert's signals, the task-frame errors, the history."""
    period = 10 if "Puma" in env_id else 1  # 30 policy steps: 0.3 s of the PUMA, 0.9 s of the IRB140
    env = Residual(gym.make(env_id, **{**short_kwargs(env_id), **kwargs}), scale=0.02, history=3, policy_period=period)
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (size,)
    layout = env.policy_layout
    assert [layout[k].start for k in ("env", "expert", "task_error", "history")] == sorted(
        layout[k].start for k in layout
    )
    assert not obs[layout["history"]].any()  # nothing yet
    for _ in range(30):
        obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert np.isfinite(obs).all() and obs[layout["history"]].any()
    expert = env.expert
    assert np.array_equal(obs[layout["expert"]], expert.signals())
    if "Puma" in env_id:  # the expert's force estimate is its first signal, near the 100 N it holds
        assert abs(obs[layout["expert"]][0] - 100.0) < 15.0 and abs(obs[layout["expert"]][1] - 100.0) < 1e-6
    else:  # the wrist reading minus the set point: the task-frame error, and the history's newest entry
        base = env.unwrapped
        reading = np.concatenate((obs[:13][base.obs_layout["force"]], obs[:13][base.obs_layout["moment"]]))
        want = reading - np.array([0.0, 0.0, base.task.force_n, 0.0, 0.0, 0.0])
        assert np.array_equal(obs[layout["task_error"]], want)


def test_the_residual_reward() -> None:
    """O(1) per policy step, its terms in info adding up to it, larger for a worse force error and for a
    larger or jumpier residual."""
    env = Residual(gym.make("fpgym/PumaPolish-v0", duration_s=0.6, ramp_s=0.1), scale=0.05, policy_period=10)
    env.reset(seed=0)
    rewards = {}
    for label, action in (("zero", np.zeros(6)), ("push", np.ones(6)), ("jump", -np.ones(6))):
        _, reward, _, _, info = env.step(action.astype(np.float32))
        assert reward == sum(info[t] for t in REWARD_TERMS)
        rewards[label] = info
        assert -50.0 < reward <= 0.0 + info["residual_reward_progress"]
    assert rewards["push"]["residual_reward_size"] < rewards["zero"]["residual_reward_size"] == 0.0
    assert rewards["jump"]["residual_reward_change"] < rewards["push"]["residual_reward_change"]
    assert huber(0.5) == 0.125 and huber(3.0) == 2.5


def test_residual_passes_check_env() -> None:
    env = Residual(gym.make("fpgym/Irb140Polish-v0", max_time_s=1.0), scale=0.01)
    gym_check_env(env, skip_render_check=True)
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    check_env(Residual(gym.make("fpgym/PumaPolish-v0", duration_s=0.2, ramp_s=0.05), scale=0.1), warn=True)
