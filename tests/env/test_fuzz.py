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


ODD = st.sampled_from(
    [
        math.nan,
        math.inf,
        -math.inf,
        -1.0,
        0.0,
        1e-300,
        1e300,
        10**12,
        -(10**12),
        "x",
        None,
        True,
        [],
        [1.0],
        [1.0, 2.0, 3.0, 4.0],
        {"train": 1.0},
        (0.0, math.nan),
    ]
)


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
        value = _scaled(default, draw(st.sampled_from([1.0, -1.0])) * 10.0**exponent)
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
    with pytest.raises(
        ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[").replace("]", r"\]")
    ):
        gym.make(env_id, **{name: value})
    assert time.perf_counter() - start < 20.0  # refused before anything is allocated


def test_a_control_period_longer_than_the_plan_is_named() -> None:
    with pytest.raises(ValueError, match=r"control_dt \(0.02 s\) must not be longer than the plan"):
        gym.make(PUMA, duration_s=0.01, ramp_s=0.0, control_dt=0.02)


@pytest.mark.slow
def test_the_bounds_admit_every_shipped_value() -> None:
    """The spec files' own values lie inside the bounds (every id builds from its file: tests/env/test_composition.py);
    the largest allowed plan builds."""
    env = gym.make(PUMA, duration_s=60.0, ramp_s=0.5)
    assert env.unwrapped.task.steps == round(60.5 / 0.001)


# ------------------------------------------------------------------------------------------------ scenes
@pytest.mark.parametrize(
    "scene",
    [
        "../../etc/passwd",
        "/etc/hosts",
        "scenes/puma_polish.xml",
        "..",
        str(Path(__file__).resolve().parents[2] / "envs" / "scenes" / "puma_polish.xml"),
    ],
)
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
    assert info["diverged"] and info["diverged_reason"] == "non-finite reward (reward_pos)", info.get("diverged_reason")


# ------------------------------------------------------------------------------------------------ classes (issue 41)
def _class_values(default: Any) -> list[Any]:
    """The value classes a user's mistakes fall in: integers too large for a float, NumPy scalars and 0-d arrays,
    arrays of the documented shape (as lists must be accepted), of other shapes and empty ones."""
    out: list[Any] = [
        10**400,
        -(10**400),
        [10**400, 1.0],
        np.float64(1.5),
        np.int64(3),
        np.array(2.0),
        np.array([1.0, 2.0]),
        np.array([[0.5], [0.0]]),
        np.array([]),
        np.array([1, 2, 3]),
    ]
    if isinstance(default, (list, tuple)) and not isinstance(default, str):
        out += [np.array(default), np.array(default, dtype=np.float32), np.array([default]), [*default, 0.0]]
    if isinstance(default, dict):
        out.append({k: np.array(v) for k, v in default.items()})
    return out


def _class_cases() -> list[tuple[str, str, Any]]:
    from fpgym.resources import envs_dir

    cases = []
    for env_id in ENV_IDS:
        for name in _fuzz_names(env_id):
            cases += [(env_id, name, v) for v in _class_values(gym.spec(env_id).kwargs[name])]
        cases += [(env_id, "scene", p.name) for p in sorted((envs_dir() / "scenes").glob("*.xml"))]  # foreign ones
    for duration, control_dt, timestep in (
        (60.0, 1e-5, 1e-6),
        (60.0, 1e-6, 1e-6),
        (60.0, 1e-4, 1e-6),
        (30.0, 2e-4, 1e-4),
        (60.0, 0.001, 1e-6),
    ):  # the products of a plan
        cases.append(
            (
                "fpgym/PumaCurved-v0",
                "duration_s",
                {"duration_s": duration, "control_dt": control_dt, "timestep": timestep},
            )
        )
    return cases


CLASS_CASES = _class_cases()
FAST_CLASS_CASES = [
    CLASS_CASES[k] for k in sorted(np.random.default_rng(41).choice(len(CLASS_CASES), 40, replace=False))
]
SLOW_CLASS_CASES = [
    CLASS_CASES[k] for k in sorted(np.random.default_rng(4141).choice(len(CLASS_CASES), 400, replace=False))
]


def _check_class_case(env_id: str, name: str, value: Any) -> None:
    """Refused in one line naming the kwarg (a plan's products: ``duration_s``), as a ``ValueError`` or
    ``TypeError``, within seconds; or a working env whose observations stay in their space."""
    kwargs = (
        dict(value)
        if name == "duration_s" and isinstance(value, dict) and "control_dt" in value
        else {**short_kwargs(env_id), name: value}
    )
    start = time.perf_counter()
    try:
        env = gym.make(env_id, **kwargs)
        obs, _ = env.reset(seed=0)
    except (ValueError, TypeError) as err:
        message = str(err).split(" was raised from the environment creator")[0]
        assert name in message and "\n" not in message, (env_id, name, value, message)
        assert "ambiguous" not in message and "Traceback" not in message, (env_id, name, value, message)
        assert time.perf_counter() - start < 10.0, (env_id, name, value, "refused, but slowly")
        return
    assert time.perf_counter() - start < 15.0, (env_id, name, value, "built, but slowly")
    space = env.observation_space
    env.action_space.seed(0)
    for _ in range(3):
        assert space.contains(obs.astype(space.dtype)), (env_id, name, value)
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    env.close()


@pytest.mark.parametrize("env_id, name, value", FAST_CLASS_CASES, ids=lambda v: repr(v)[:40])
def test_a_value_of_every_class_is_refused_naming_it_or_works(env_id: str, name: str, value: Any) -> None:
    _check_class_case(env_id, name, value)


@pytest.mark.slow
@pytest.mark.parametrize("env_id, name, value", SLOW_CLASS_CASES, ids=lambda v: repr(v)[:40])
def test_a_value_of_every_class_is_refused_naming_it_or_works_larger_sample(env_id: str, name: str, value: Any) -> None:
    _check_class_case(env_id, name, value)


def test_arrays_of_the_documented_shape_are_taken_as_the_lists_they_hold() -> None:
    as_list = gym.make(PUMA, solref=[0.002, 1.0], path_center=[0.65, 0.0], **short_kwargs(PUMA))
    as_array = gym.make(
        PUMA, solref=np.array([0.002, 1.0]), path_center=np.array([0.65, 0.0], dtype=np.float64), **short_kwargs(PUMA)
    )
    assert as_array.unwrapped.resolved_kwargs == as_list.unwrapped.resolved_kwargs
    assert np.array_equal(as_array.unwrapped.plant.model.pair_solref, as_list.unwrapped.plant.model.pair_solref)
    with pytest.raises(ValueError, match=r"path_center\[0\] must be a number, got \[0.5\] \(list\)"):
        gym.make(PUMA, path_center=np.array([[0.5], [0.0]]))
    with pytest.raises(ValueError, match="burr_count"):
        gym.make("fpgym/PumaDeburr-v0", burr_count=np.array([3, 5, 7]))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"ft_noise_n": 10**100}, "ft_noise_n must be in [0, 1000], got 1000000"),
        ({"solref": [10**100, 1]}, "solref must be (time constant in (0, 1] s, damping ratio in (0, 100])"),
        ({"solref": [10**400, 1]}, "solref[0] must be a finite number, got an integer of 401 digits"),
        ({"ft_cutoff_hz": 10**400}, "ft_cutoff_hz must be a finite number"),
        (
            {"scene": "puma_polish.xml"},
            "scene 'puma_polish.xml' does not fit the task 'insert': it has no $hole, "
            "$hole_pairs, which the task 'insert' fills",
        ),
    ],
)
def test_the_issues_examples_are_one_line_each(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError) as err:
        gym.make("fpgym/PumaInsert-v0", **kwargs)
    text = str(err.value)
    assert message in text and "\n" not in text and len(text) < 300, text


def test_a_foreign_scene_is_refused_naming_the_scene_the_task_and_what_is_missing() -> None:
    with pytest.raises(ValueError) as err:
        gym.make(PUMA, scene="puma_insert.xml")
    assert str(err.value) == (
        "scene 'puma_insert.xml' does not fit the task 'polish': it has the placeholders "
        "$hole, $hole_pairs, which the task 'polish' does not fill (its own scene: scene=\"\")"
    )
    with pytest.raises(ValueError, match=r"\$axis_pos, \$crown_pos, \$cylinder_size"):
        gym.make(IRB, scene="irb140_curved.xml")
    with pytest.raises(ValueError, match=r"it has no \$damping, \$stiffness, which the task 'polish' fills"):
        gym.make(IRB, scene="puma_polish.xml")  # the PUMA's rigid workpiece: the IRB140's spring would be lost


def test_a_plan_too_long_to_compute_is_refused_up_front_with_its_figure() -> None:
    from fpgym.tasks.base import MAX_PLAN_STEPS

    start = time.perf_counter()
    with pytest.raises(ValueError) as err:
        gym.make("fpgym/PumaCurved-v0", duration_s=60, control_dt=1e-5, timestep=1e-6)
    assert time.perf_counter() - start < 5.0
    assert str(err.value) == (
        f"the plan has 6050000 control steps (ramp_s + duration_s = 60.5 s at control_dt = "
        f"1e-05 s), more than the {MAX_PLAN_STEPS} computed before the first step (≈ 5 s of "
        f"work): shorten duration_s or lengthen control_dt"
    )
    gym.make(PUMA, duration_s=30.0, control_dt=0.0005, timestep=0.00025)  # 61 000 steps: at the limit, built
