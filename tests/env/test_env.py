"""Every registered id: API conformance, determinism, pickling, vector envs, bad input, divergence."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_clone_continues_identically, per_id, short_kwargs
from gymnasium.utils.env_checker import check_env as gym_check_env

import fpgym


@pytest.mark.parametrize("env_id", per_id())
def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id, **short_kwargs(env_id))
    gym_check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", per_id())
def test_sb3_check_env(env_id: str) -> None:
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id, **short_kwargs(env_id))
    check_env(env.unwrapped, warn=True)
    env.close()


def _rollout(env: gym.Env, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    policy = fpgym.make_expert(env)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(steps):
        action = policy(obs) + 0.05 * rng.standard_normal(6).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


@pytest.mark.parametrize("env_id", per_id())
def test_same_seed_same_rollout(env_id: str) -> None:
    a = _rollout(gym.make(env_id, **short_kwargs(env_id)), seed=3, steps=300)
    b = _rollout(gym.make(env_id, **short_kwargs(env_id)), seed=3, steps=300)
    c = _rollout(gym.make(env_id, **short_kwargs(env_id)), seed=4, steps=300)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])  # the seed matters (noise, randomised start or surface)


@pytest.mark.parametrize("env_id", per_id())
def test_pickle_round_trip_continues_identically(env_id: str) -> None:
    env = gym.make(env_id, **short_kwargs(env_id))
    obs, _ = env.reset(seed=0)
    policy = fpgym.make_expert(env)
    for _ in range(50):
        obs, *_ = env.step(policy(obs))
    assert_clone_continues_identically(env, policy, obs, 50)


@pytest.mark.parametrize("env_id", per_id())
def test_async_vector_env_two_processes(env_id: str) -> None:
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make(env_id, **short_kwargs(env_id))] * 2)
    try:
        obs, _ = envs.reset(seed=[0, 1])
        assert obs.shape == (2, *envs.single_observation_space.shape)
        for _ in range(20):
            obs, reward, terminated, truncated, _ = envs.step(np.zeros((2, 6), dtype=np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward).all()
    finally:
        envs.close()


@pytest.mark.parametrize("env_id", per_id())
def test_full_episode_no_mujoco_warnings(env_id: str) -> None:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    policy = fpgym.make_expert(env)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        steps += 1
        if terminated or truncated:
            break
    assert terminated and not truncated and not info["diverged"]
    if hasattr(env.unwrapped, "reference"):
        assert steps == env.unwrapped.interface.reference.steps
    assert all(w.number == 0 for w in env.unwrapped.data.warning)


@pytest.mark.parametrize("env_id", per_id())
@pytest.mark.parametrize(
    "bad, message",
    [
        (np.full(6, np.nan), "finite"),
        (np.array([0, 0, np.inf, 0, 0, 0]), "finite"),
        (np.zeros(5), "shape"),
        (np.zeros((2, 6)), "shape"),
    ],
)
def test_bad_actions_raise_value_error(env_id: str, bad: np.ndarray, message: str) -> None:
    env = gym.make(env_id, **short_kwargs(env_id))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(bad)
    # the episode is intact afterwards
    obs, *_ = env.step(np.zeros(6))
    assert np.isfinite(obs).all()


@pytest.mark.parametrize("env_id", per_id())
def test_out_of_range_actions_are_clipped(env_id: str) -> None:
    e1, e2 = gym.make(env_id, **short_kwargs(env_id)), gym.make(env_id, **short_kwargs(env_id))
    e1.reset(seed=0)
    e2.reset(seed=0)
    big = np.array([5, -5, 2, -2, 1, -1], dtype=np.float32)
    o1, *_ = e1.step(big)
    o2, *_ = e2.step(np.clip(big, -1, 1))
    assert np.array_equal(o1, o2)


@pytest.mark.parametrize("env_id", per_id())
def test_unknown_kwarg_is_a_clear_error(env_id: str) -> None:
    with pytest.raises(TypeError, match="no_such_option"):
        gym.make(env_id, no_such_option=1)


@pytest.mark.parametrize("env_id", per_id())
def test_runaway_contact_force_truncates_with_diverged(env_id: str) -> None:
    kwargs = dict(max_contact_force_n=20.0) if "Puma" in env_id else dict(max_contact_force_n=0.5, max_time_s=10.0)
    env = gym.make(env_id, **{**short_kwargs(env_id), **kwargs})
    obs, _ = env.reset(seed=0)
    policy = fpgym.make_expert(env)
    for _ in range(100_000):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    assert truncated and not terminated and info["diverged"]
    assert "contact force" in info["diverged_reason"]
    assert np.isfinite(obs).all() and np.isfinite(reward)


@pytest.mark.parametrize("env_id", per_id())
def test_non_finite_state_truncates_with_diverged(env_id: str) -> None:
    env = gym.make(env_id, **short_kwargs(env_id))
    obs, _ = env.reset(seed=0)
    env.unwrapped.data.qvel[2] = np.nan  # a simulation blown up from the inside
    obs, reward, terminated, truncated, info = env.step(np.zeros(6))
    assert truncated and info["diverged"]
    assert np.isfinite(obs).all() and np.isfinite(reward)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))


@pytest.mark.parametrize("env_id", per_id())
def test_reward_terms_add_up(env_id: str) -> None:
    env = gym.make(env_id, **short_kwargs(env_id))
    obs, _ = env.reset(seed=0)
    policy = fpgym.make_expert(env)
    for _ in range(100):
        obs, reward, _, _, info = env.step(policy(obs))
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert len(terms) >= 2 and reward == sum(terms)
        for key in ("pos_err_m", "force_n", "force_err_n", "joint_err_deg", "phase"):
            assert key in info


@pytest.mark.parametrize("env_id", per_id())
def test_make_without_importing_fpgym_first(env_id: str) -> None:
    code = f"import gymnasium as gym; env = gym.make('fpgym:{env_id}', **{short_kwargs(env_id)!r}); env.reset(seed=0)"
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")


def test_import_fpgym_imports_neither_torch_nor_rerun() -> None:
    code = (
        "import sys, fpgym, fpgym.eval.runner; assert not {'torch', 'rerun', 'ray'} & set(sys.modules), 'heavy import'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")


def test_import_fpgym_and_its_layer_packages_imports_no_physics() -> None:
    code = (
        "import sys, fpgym, fpgym.policies, fpgym.eval, fpgym.learn, fpgym.tools; "
        "assert not {'torch', 'rerun', 'ray', 'mujoco', 'pinocchio'} & set(sys.modules), 'heavy import'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")


def test_scorecard_of_the_baseline_episode() -> None:
    from fpgym.eval.runner import run_episode

    card = run_episode("fpgym/PumaPolish-v0", "pd", seed=0, env_kwargs=dict(duration_s=1.0, ramp_s=0.2))
    assert card["success"] and not card["diverged"]
    assert 0 < card["pos_err_max_m"] < 1e-3 and card["contact_loss_s"] == 0.0
    assert np.isnan(card["pos_err_free_max_m"]) and np.isnan(card["moment_err_max_nm"])
    free = run_episode("fpgym/PumaPolish-v0", "pd", seed=0, env_kwargs=dict(duration_s=1.0, ramp_s=0.2, contact=False))
    assert free["pos_err_free_max_m"] > 0 and np.isnan(free["force_err_rms_n"])


@pytest.mark.parametrize("env_id", per_id())
def test_every_expert_succeeds_on_its_default_env(env_id: str) -> None:
    from fpgym.wrappers import Scorecard

    env = Scorecard(gym.make(env_id))
    expert = fpgym.make_expert(env)
    obs, _ = env.reset(seed=0)
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        if terminated or truncated:
            break
    card = info["scorecard"]
    assert terminated and card["success"], card
    assert set(fpgym.wrappers.SCORECARD_KEYS) <= set(card)  # same keys for every id (nan where not applicable)
