"""Kwargs drawn from their documented ranges and far beyond, on every id (Hypothesis): each case is refused with a
``ValueError`` naming the kwarg, or runs an episode whose observations, rewards and info numbers are finite (a
divergence truncates with ``info["diverged"]``); each case is bounded in time (``duration_s``, ``control_dt`` and
the counts have upper bounds). Also the bounds themselves, the scene rule and the overflow-proof checks."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from conftest import ENV_IDS, short_kwargs

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SKIP = {"robot", "task", "render_mode", "width", "height", "camera", "randomize"}
"""Kwargs not fuzzed here (the env's rendering arguments and the composition itself have their own tests)."""
STEPS = 25
CASE_BUDGET_S = 60.0  # a generous bound on one case on a loaded 2-core machine (gym.make + reset + 25 steps)


def _fuzz_names(env_id: str) -> list[str]:
    from fpgym.registration import known_kwargs

    return sorted(k for k in known_kwargs(env_id) if k not in SKIP)


def _scaled(value: Any, factor: float) -> Any:
    """``value`` with every number multiplied by ``factor`` (its shape kept)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        return value * factor
    if isinstance(value, (list, tuple)):
        return [_scaled(v, factor) for v in value]
    if isinstance(value, dict):
        return {k: _scaled(v, factor) for k, v in value.items()}
    return value


ODD = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, 1e-300, 1e300, 10**12, -(10**12), "x", None, True,
                       [], [1.0], [1.0, 2.0, 3.0, 4.0], {"train": 1.0}, (0.0, math.nan)])


@st.composite
def cases(draw: Any) -> tuple[str, str, Any]:
    """(id, kwarg, value): the value is the id's own scaled by a power of ten (either sign), or an odd value."""
    env_id = draw(st.sampled_from(ENV_IDS))
    name = draw(st.sampled_from(_fuzz_names(env_id)))
    default = gym.spec(env_id).kwargs[name]
    if draw(st.booleans()):
        value = draw(ODD)
    else:
        exponent = draw(st.integers(-12, 12))
        value = _scaled(default, draw(st.sampled_from([1.0, -1.0])) * 10.0 ** exponent)
    return env_id, name, value


def _finite_info(info: dict[str, Any]) -> list[str]:
    """The info keys holding a non-finite number (nested arrays included)."""
    bad = []
    for key, value in info.items():
        if key in ("scorecard", "randomization", "diverged_reason", "phase"):
            continue
        if isinstance(value, (bool, str)):
            continue
        arr = np.asarray(value, dtype=float) if isinstance(value, (int, float, np.ndarray, list, tuple)) else None
        if arr is not None and not np.isfinite(arr).all():
            bad.append(key)
    return bad


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(cases())
def test_a_drawn_kwarg_is_refused_naming_it_or_runs_finite(case: tuple[str, str, Any]) -> None:
    env_id, name, value = case
    kwargs = {**short_kwargs(env_id), name: value}
    start = time.perf_counter()
    try:
        env = gym.make(env_id, **kwargs)
        obs, info = env.reset(seed=0)
    except ValueError as err:  # UnknownKwargError included
        assert name in str(err), (env_id, name, value, str(err))
        assert "\n" not in str(err).split(" was raised from the environment creator")[0]
        return
    env.action_space.seed(0)
    assert np.isfinite(obs).all(), (env_id, name, value)
    for _ in range(STEPS):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and math.isfinite(reward), (env_id, name, value, info.get("diverged_reason"))
        assert not _finite_info(info), (env_id, name, value, _finite_info(info))
        if terminated or truncated:
            break
    env.close()
    assert time.perf_counter() - start < CASE_BUDGET_S, (env_id, name, value)


# ------------------------------------------------------------------------------------------------ the bounds
PUMA, IRB = "fpgym/PumaPolish-v0", "fpgym/Irb140Polish-v0"
BOUNDS = [
    (PUMA, "duration_s", 600.0, "duration_s must be in [0.01, 60]"),
    ("fpgym/PumaDeburr-v0", "duration_s", 1e-300, "duration_s must be in [0.01, 60]"),
    ("fpgym/PumaInsert-v0", "hole_clearance_m", 0.25, "hole_clearance_m must be in (0, 0.03]"),
    (PUMA, "path_length_m", 1e300, "path_length_m must be in [1e-06, 10]"),
    (IRB, "path_center", (1e300, 0.0), "path_center must lie within ±10 m"),
    (PUMA, "ramp_s", 61.0, "ramp_s must be in [0, 60]"),
    (PUMA, "control_dt", 0.5, "control_dt must be in (0, 0.1]"),
    (PUMA, "timestep", 1e-12, "timestep must be >= 1e-06"),
    (IRB, "max_time_s", 1e6, "max_time_s must be in (0, 3600]"),
    (IRB, "task_duration_s", 1e5, "task_duration_s must be in (0, 3600]"),
    ("fpgym/PumaDeburr-v0", "burr_count", (1, 10**9), "burr_count must be (min, max) with 1 <= min <= max <= 100"),
    ("fpgym/Irb140Deburr-v0", "burr_count", (1, 101), "<= 100"),
]


@pytest.mark.parametrize("env_id, name, value, message", BOUNDS, ids=[f"{n}={v!r}" for _, n, v, _ in BOUNDS])
def test_counts_durations_and_periods_have_named_bounds(env_id: str, name: str, value: Any, message: str) -> None:
    start = time.perf_counter()
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")
                       .replace("]", r"\]")):
        gym.make(env_id, **{name: value})
    assert time.perf_counter() - start < 20.0  # refused before anything is allocated


def test_a_control_period_longer_than_the_plan_is_named() -> None:
    with pytest.raises(ValueError, match=r"control_dt \(0.02 s\) must not be longer than the plan"):
        gym.make(PUMA, duration_s=0.01, ramp_s=0.0, control_dt=0.02)


@pytest.mark.slow
def test_the_bounds_admit_every_shipped_value() -> None:
    """The spec files' own values lie inside the bounds (every id builds from its file: tests/test_composition.py);
    the largest allowed plan builds."""
    env = gym.make(PUMA, duration_s=60.0, ramp_s=0.5)
    assert env.unwrapped.task.steps == round(60.5 / 0.001)


# ------------------------------------------------------------------------------------------------ scenes
@pytest.mark.parametrize("scene", ["../../etc/passwd", "/etc/hosts", "scenes/puma_polish.xml", "..",
                                   str(Path(__file__).resolve().parents[1] / "envs" / "scenes" / "puma_polish.xml")])
def test_a_scene_string_names_only_a_shipped_template(scene: str) -> None:
    with pytest.raises(ValueError, match="scene"):
        gym.make(PUMA, scene=scene)


def test_your_own_template_is_a_path_object(tmp_path: Path) -> None:
    from fpgym.resources import envs_dir

    own = tmp_path / "mine.xml"
    own.write_text((envs_dir() / "scenes" / "puma_polish.xml").read_text().replace('model="', 'model="mine_', 1))
    env = gym.make(PUMA, scene=own, **short_kwargs(PUMA))
    assert 'model="mine_' in env.unwrapped.plant.xml
    with pytest.raises(ValueError, match="scene"):
        gym.make(PUMA, scene=tmp_path / "missing.xml")
    (tmp_path / "notes.txt").write_text("<mujoco/>")
    with pytest.raises(ValueError, match="scene"):
        gym.make(PUMA, scene=tmp_path / "notes.txt")


# ------------------------------------------------------------------------------------------------ overflow
def test_the_divergence_check_does_not_overflow_on_large_finite_observations() -> None:
    from fpgym.env import OBS_LIMIT, observation_fault

    big = np.full(45, 1e200)  # obs @ obs would be inf
    assert observation_fault(np.full(45, 1e3)) is None
    assert observation_fault(np.full(45, OBS_LIMIT)) is None
    assert "beyond" in observation_fault(big)
    assert observation_fault(np.r_[np.zeros(44), np.nan]) == "non-finite observation"


def test_a_non_finite_reward_is_a_divergence_with_its_reason() -> None:
    env = gym.make(PUMA, w_pos=1e308, **short_kwargs(PUMA))  # −w_pos·e1/1 mm overflows once e1 > 1.8 mm
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(400):
        obs, reward, terminated, truncated, info = env.step(env.action_space.high)
        assert math.isfinite(reward) and np.isfinite(obs).all()
        if truncated or terminated:
            break
    assert info["diverged"] and info["diverged_reason"] == "non-finite reward (reward_pos)", info.get(
        "diverged_reason")
