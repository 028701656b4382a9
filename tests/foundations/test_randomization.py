"""Randomisation levels: disjoint train/test ranges, seeded draws, applied to the plant (not the controller)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_clone_continues_identically, per_id, save_tiny_ppo, short_kwargs

import fpgym
from fpgym.randomization import IRB140_RANGES, PUMA_RANGES, Range
from fpgym.registration import levels_of


def test_overlapping_ranges_are_rejected() -> None:
    with pytest.raises(ValueError, match="overlaps"):
        Range((0.0, 1.0), ((0.5, 2.0),), 0.5)


@pytest.mark.parametrize("table", [PUMA_RANGES, IRB140_RANGES], ids=["puma", "irb140"])
def test_train_and_test_draws_are_disjoint(table: dict) -> None:
    rng = np.random.default_rng(0)
    for name, r in table.items():
        train = np.array([r.draw("train", rng) for _ in range(300)])
        test = np.array([r.draw("test", rng) for _ in range(300)])
        lo, hi = r.train
        assert ((train >= lo) & (train <= hi)).all(), name
        assert not ((test > lo) & (test < hi)).any(), name
        assert r.draw("none", rng) == r.nominal


@pytest.mark.parametrize("env_id", per_id())
def test_levels_on_every_id(env_id: str) -> None:
    """Every level of the id's scheme draws (seeded; ``none`` nominal; each level within its own intervals, so
    the out-of-distribution ones outside the training interval); another scheme's level and a made-up one are
    refused in one line naming the levels."""
    draws = {}
    levels = levels_of(env_id)
    for level in levels:
        env = gym.make(env_id, randomize=level, **short_kwargs(env_id))
        draws[level] = [env.reset(seed=s)[1]["randomization"] for s in (0, 0, 1)]
        assert draws[level][0] == draws[level][1]  # seeded
    table = gym.make(env_id).unwrapped.interface.ranges
    plant = lambda d: {k: d[k] for k in table}  # noqa: E731  (the plant's factors; the task's placement is drawn always)
    assert plant(draws["none"][0]) == plant(draws["none"][2]) == {k: r.nominal for k, r in table.items()}
    assert plant(draws["train"][0]) != plant(draws["train"][2])
    for level in levels[2:]:
        assert plant(draws["train"][0]) != plant(draws[level][0])
        for name, r in table.items():
            value = draws[level][0][name]
            assert not r.train[0] < value < r.train[1] and any(a <= value <= b for a, b in r.ood[level]), name
    for bad in ("hard", *(lv for lv in ("test", "ood-near") if lv not in levels)):
        with pytest.raises(ValueError, match=f"randomize must be one of {', '.join(levels)}") as err:
            gym.make(env_id, randomize=bad)
        assert "\n" not in str(err.value)


@pytest.mark.parametrize("env_id", per_id())
def test_randomized_env_pickles(env_id: str) -> None:
    env = gym.make(env_id, randomize=levels_of(env_id)[-1], **short_kwargs(env_id))
    obs, _ = env.reset(seed=5)
    expert = fpgym.make_expert(env)
    for _ in range(30):
        obs, *_ = env.step(expert(obs))
    assert_clone_continues_identically(env, expert, obs, 30)


def test_mismatch_reaches_the_plant_not_the_controller() -> None:
    env = gym.make("fpgym/PumaPolish-v0", randomize="test")
    _, info = env.reset(seed=0)
    base = env.unwrapped
    scale = info["randomization"]["mass_scale"]
    link = base.model.body("link2").id
    assert base.model.body_mass[link] == pytest.approx(scale * base.robot.joints[1].link.mass)
    expert = fpgym.make_expert(env)
    assert expert.controller.robot.joints[1].link.mass == base.robot.joints[1].link.mass  # nominal model


@pytest.mark.slow  # a determinism run across processes
def test_evaluation_workers_give_the_same_rows_in_order() -> None:
    from fpgym.eval.runner import run_jobs

    jobs = [
        ("fpgym/PumaPolish-v0", "expert", 0),
        ("fpgym/Irb140Polish-v0", "expert", 1),
        ("fpgym/PumaPolish-v0", "pd", 2),
    ]
    kwargs = {"randomize": "train"}
    one = [row for row, _ in run_jobs(jobs, kwargs, workers=1, progress=False)]
    two = [row for row, _ in run_jobs(jobs, kwargs, workers=2, progress=False)]
    key = lambda r: {k: v for k, v in r.items() if not (isinstance(v, float) and np.isnan(v))}  # noqa: E731
    assert [key(r) for r in one] == [key(r) for r in two]
    assert [r["seed"] for r in one] == [0, 1, 2]


def test_evaluate_a_saved_sb3_model(tmp_path) -> None:
    pytest.importorskip("stable_baselines3")
    from fpgym.eval.runner import rollout

    path = save_tiny_ppo(str(tmp_path / "ppo.zip"), max_time_s=1.0)
    row, _ = rollout("fpgym/Irb140Polish-v0", path, 0, {"max_time_s": 1.0}, trust=True)  # a plain SB3 zip
    assert row["policy"] == path and row["steps"] > 0
