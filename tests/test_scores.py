"""Scores you can trust: on every id trivial policies never succeed and the expert does; success is reachable on
the ``test`` level (a controller given the true surface height and plant succeeds); insertion success means
inserted; the scorecard and the traces read every id the same way; no consumer branches on ids."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest

from conftest import ENV_IDS, REPO, short_kwargs
from fpgym.evaluation import rollout, run_jobs
from fpgym.experts import TorqueSplitPolicy
from fpgym.tasks.base import Measurement
from fpgym.tasks.insert import InsertSpec, InsertTask
from fpgym.wrappers import SCORECARD_KEYS, Scorecard

SEEDS = range(20)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_trivial_policies_never_succeed(env_id: str) -> None:
    """Uniformly random and zero actions succeed on 0 of 20 seeded episodes of the default env."""
    jobs = [(env_id, policy, seed) for policy in ("random", "zero") for seed in SEEDS]
    rows = [row for row, _ in run_jobs(jobs, workers=2, progress=False)]
    assert len(rows) == 40
    assert not any(r["success"] for r in rows), [(r["policy"], r["seed"]) for r in rows if r["success"]]


def _episode(env_id: str, seed: int, oracle: bool, **kwargs) -> dict:
    env = Scorecard(gym.make(env_id, **kwargs))
    policy = TorqueSplitPolicy(env, oracle=oracle)
    obs, reset_info = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            return {**info["scorecard"], "draws": reset_info["randomization"]}


@pytest.mark.parametrize("env_id", ["fpgym/PumaPolish-v0", "fpgym/PumaDeburr-v0"])
def test_success_is_reachable_on_the_test_level(env_id: str) -> None:
    """A controller given the true surface height and the true plant (the privileged torque-split controller)
    succeeds on ``test`` seeds — where the surface is up to 2 mm lower than planned and the link masses and joint
    friction differ from the model — and regulates the force far better than the expert, which does not know
    them: the headroom a learned residual can take."""
    for seed in (100, 101, 102):
        oracle = _episode(env_id, seed, True, randomize="test")
        expert = _episode(env_id, seed, False, randomize="test")
        assert oracle["draws"]["surface_offset_m"] <= -1e-3  # the surface really is 1-2 mm off the plan
        assert oracle["success"], (seed, oracle)
        assert oracle["force_err_rms_n"] < 0.5 * expert["force_err_rms_n"], (oracle, expert)


def _meas(tcp: tuple[float, float, float]) -> Measurement:
    return Measurement(1.0, np.array(tcp), np.zeros(3), 0.0, 0, 10, np.array([0.5, 0.0, 0.2]), np.array([0.0, 0.0, 1.0]))


def test_insertion_success_means_inserted() -> None:
    """In the hole at the target depth within the clearance: success; metres below the mouth, or beside the
    axis at the right depth, or short of the depth: not — the same rule on both robots."""
    spec = InsertSpec(timed=False, surface_z_m=0.2, path_center=(0.5, 0.0), insert_depth_m=0.03, hole_depth_m=0.03,
                      hole_half_width_m=0.01025, peg_radius_m=0.01)
    task = InsertTask(spec)
    task.bind(0.03, 5e-4, 0.015)
    task.reset(np.random.default_rng(0), "none")
    cases = {(0.5, 0.0, 0.2 - 0.0298): True, (0.5, 0.0, 0.2 - 0.45): False, (0.5, 0.004, 0.2 - 0.03): False,
             (0.5, 0.0, 0.2 - 0.02): False, (0.5003, 0.0002, 0.2 - 0.0305): True}
    for tcp, expected in cases.items():
        info = task.update(1, _meas(tcp))
        card = dict.fromkeys(SCORECARD_KEYS, np.nan)
        card["complete"] = True
        task.score([info], card)
        assert card["success"] is expected, (tcp, card)
        card["complete"] = False  # an episode that did not complete (truncated, diverged) never succeeds
        task.score([info], card)
        assert card["success"] is False


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_scorecard_and_traces_are_read_the_same_way_on_every_id(env_id: str) -> None:
    """``rollout(..., trace=True)`` works on every id (it once raised a KeyError on the IRB140), the traces hold
    the task's and the robot's signals and every named part of the observation, and the scorecard has every key."""
    row, traces = rollout(env_id, "expert", 0, short_kwargs(env_id), trace=True)
    assert set(SCORECARD_KEYS) <= set(row)
    for key in ("time_s", "pos_err_m", "normal_offset_m", "force_n", "force_d_n", "force_err_n", "joint_err_deg",
                "reward_pos", "reward_force", "reward_progress", "reward_ctrl"):
        assert len(traces[key]) == row["steps"], key
    layout = gym.make(env_id).unwrapped.obs_layout
    assert {f"obs/{name}" for name in layout} <= set(traces)


def test_no_consumer_branches_on_ids_or_entry_points() -> None:
    """The product's code reads tasks and interfaces, never an id string or an entry point's text."""
    pattern = re.compile(r"""["'](Puma|Irb140|fpgym\.env)[^"']*["']\s+(not\s+)?in\b|\bin\s+(env_id|str\(gym\.spec)\b""")
    offenders = []
    for folder in ("fpgym", "baselines"):
        for path in sorted((REPO / folder).rglob("*.py")):
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if pattern.search(line):
                    offenders.append(f"{path.relative_to(REPO)}:{n}: {line.strip()}")
    assert not offenders, offenders
