"""Scores you can trust: on every id trivial policies never succeed and the expert does; success is reachable on
the ``test`` level (a controller given the true surface height and plant succeeds); insertion success means
inserted; the scorecard and the traces read every id the same way; no consumer branches on ids."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
from conftest import ENV_IDS, REPO, per_id, short_kwargs

from fpgym.env import make_task
from fpgym.eval.runner import rollout, run_jobs
from fpgym.tasks.base import Measurement
from fpgym.wrappers import SCORECARD_KEYS

SEEDS = range(5)


@pytest.mark.slow  # 6 whole episodes per id
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_trivial_policies_never_succeed(env_id: str) -> None:
    """Uniformly random and zero actions succeed on none of 3 seeded episodes each of the default env (the
    protocol's table runs the 20 evaluation seeds per level)."""
    jobs = [(env_id, policy, seed) for policy in ("random", "zero") for seed in SEEDS[:3]]
    rows = [row for row, _ in run_jobs(jobs, workers=2, progress=False)]
    assert len(rows) == 2 * 3
    assert not any(r["success"] for r in rows), [(r["policy"], r["seed"]) for r in rows if r["success"]]


GAP = {"fpgym/Irb140Insert-v1": "moment_err_max_nm"}
"""The figure the headroom shows in, per id (default: the force-error RMS)."""


@pytest.mark.parametrize("env_id", per_id(fast=("fpgym/Irb140Polish-v1",)))  # 10 whole episodes per id
def test_the_levels_leave_headroom_and_success_is_reachable(env_id: str) -> None:
    """On the first evaluation seeds, a controller given the true surface height / hole pose and the true plant
    (``privileged``) succeeds on every seed at the id's hardest level (``ood-far``, 2 seeds) — success is reachable
    there — and the expert, which knows none of it, leaves a gap: fewer successes, or a force error (insertion on the
    IRB140: a moment error) at least twice the privileged one. At the headline level (``train``, new seeds; 3
    seeds) the gap is the headroom bar's: fewer successes or at least 1.5× (docs/benchmark.md, "Headroom")."""
    from fpgym.eval.protocol import EVAL_SEEDS
    from fpgym.registration import headline_level, levels_of

    hardest, headline = levels_of(env_id)[-1], headline_level(env_id)
    assert (hardest, headline) == ("ood-far", "train")
    cases = ((hardest, 2, 2.0), (headline, 3, 1.5))  # level, seeds, factor
    jobs = [(env_id, p, seed, lv) for lv, n, _ in cases for p in ("expert", "privileged") for seed in EVAL_SEEDS[:n]]
    rows = [row for row, _ in run_jobs(jobs, workers=2, progress=False)]
    key = GAP.get(env_id, "force_err_rms_n")
    mean = lambda group: float(np.nanmean([r[key] for r in group]))  # noqa: E731
    start = 0
    for level, n, factor in cases:
        expert, privileged = rows[start : start + n], rows[start + n : start + 2 * n]
        start += 2 * n
        assert all(r["success"] for r in privileged), (level, privileged)
        gap = sum(r["success"] for r in expert) < n or factor * mean(privileged) < mean(expert)
        assert gap, (level, mean(expert), mean(privileged))


def _meas(tcp: tuple[float, float, float]) -> Measurement:
    return Measurement(
        1.0, np.array(tcp), np.zeros(3), 0.0, 0, 10, np.array([0.5, 0.0, 0.2]), np.array([0.0, 0.0, 1.0])
    )


def test_insertion_success_means_inserted() -> None:
    """In the hole at the target depth within the clearance: success; metres below the mouth, or beside the
    axis at the right depth, or short of the depth: not — the same rule on both robots."""
    task = make_task(
        "irb140",
        "insert",
        surface_z_m=0.2,
        path_center=(0.5, 0.0),
        insert_depth_m=0.03,
        hole_depth_m=0.03,
        hole_clearance_m=0.00025,
    )
    assert task.spec.hole_half_width_m == 0.01025 and task.spec.peg_radius_m == 0.01
    task.reset(np.random.default_rng(0), "none")
    cases = {
        (0.5, 0.0, 0.2 - 0.0298): True,
        (0.5, 0.0, 0.2 - 0.45): False,
        (0.5, 0.004, 0.2 - 0.03): False,
        (0.5, 0.0, 0.2 - 0.02): False,
        (0.5003, 0.0002, 0.2 - 0.0305): True,
    }
    for tcp, expected in cases.items():
        info = task.update(1, _meas(tcp))
        card = dict.fromkeys(SCORECARD_KEYS, np.nan)
        card["complete"] = True
        task.score([info], card)
        assert card["success"] is expected, (tcp, card)
        card["complete"] = False  # an episode that did not complete (truncated, diverged) never succeeds
        task.score([info], card)
        assert card["success"] is False


@pytest.mark.parametrize("env_id", per_id())
def test_scorecard_and_traces_are_read_the_same_way_on_every_id(env_id: str) -> None:
    """``rollout(..., trace=True)`` works on every id (it once raised a KeyError on the IRB140), the traces hold
    the task's and the robot's signals and every named part of the observation, and the scorecard has every key."""
    row, traces = rollout(env_id, "expert", 0, short_kwargs(env_id), trace=True)
    assert set(SCORECARD_KEYS) <= set(row)
    for key in (
        "time_s",
        "pos_err_m",
        "normal_offset_m",
        "force_n",
        "force_d_n",
        "force_err_n",
        "joint_err_deg",
        "reward_pos",
        "reward_force",
        "reward_progress",
        "reward_ctrl",
    ):
        assert len(traces[key]) == row["steps"], key
    layout = gym.make(env_id).unwrapped.obs_layout
    assert {f"obs/{name}" for name in layout} <= set(traces)


def test_no_consumer_branches_on_ids_or_entry_points() -> None:
    """The product's code reads tasks and interfaces, never an id string or an entry point's text."""
    pattern = re.compile(
        r"""["'](fpgym/)?(Puma|Irb140|fpgym\.env)[^"']*["']\s+(not\s+)?in\b"""
        r"""|\bin\s+(env_id|str\(gym\.spec)\b|startswith\(["'](fpgym/)?(Puma|Irb140)"""
    )
    offenders = []
    for folder in ("fpgym", "baselines"):
        for path in sorted((REPO / folder).rglob("*.py")):
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if pattern.search(line):
                    offenders.append(f"{path.relative_to(REPO)}:{n}: {line.strip()}")
    assert not offenders, offenders
