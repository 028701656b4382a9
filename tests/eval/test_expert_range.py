"""Each expert holds over the range it is meant for (coarse grids; the full ones: ``baselines/expert_range.py``):
no contact lost, force-error RMS within 10 % of the target, success."""

from __future__ import annotations

import pytest

import fpgym
from fpgym.eval.expert_range import irb140_corners, irb140_episode, puma_grid
from fpgym.eval.runner import interface_kind

IRB140_IDS = [e for e in fpgym.registered_ids(0) if interface_kind(e) == "link"]
"""The ``-v0`` IRB140 ids: the expert's documented range is their ``train`` level's corners (the ``-v1`` train level
reaches beyond it on purpose, and its insertion's Coulomb walls jam the published law: docs/benchmark.md)."""


@pytest.mark.slow
def test_torque_split_expert_holds_over_its_range() -> None:
    """Lines and circles at both ends of 30–150 N, the rough end of ζ 0.05–0.3 and the long end of 4–12 s (where
    the force error is largest; the short end and the middle are in the flicker grid of tests/plant/test_plant.py)."""
    rows = list(puma_grid(forces_n=(30.0, 150.0), frictions=(0.3,), durations_s=(12.0,)))
    assert len(rows) == 4
    assert all(r["holds"] for r in rows), [r for r in rows if not r["holds"]]


@pytest.mark.parametrize("env_id", IRB140_IDS)
def test_irb140_expert_holds_at_the_corners_of_the_train_level(env_id: str) -> None:
    rows = [irb140_episode(env_id, draws, seed=7) for draws in irb140_corners()]
    assert all(r["holds"] for r in rows), rows


def test_holds_can_fail() -> None:
    """The check fails where the expert does not hold: a workpiece 15× stiffer than the default rings the fixed-
    gain PI (the ``test`` level's stiff end stays below that; the privileged controller holds there too)."""
    draws = dict(stiffness_scale=15.0, friction_scale=1.0, sensor_noise_scale=1.0, sensor_bias_scale=1.0)
    assert not irb140_episode("fpgym/Irb140Polish-v0", draws, seed=0)["holds"]
    assert irb140_episode("fpgym/Irb140Polish-v0", draws, seed=0, policy="privileged")["holds"]
