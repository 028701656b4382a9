"""The older ids stay registered and work beside the newer ones (docs/versioning.md, "Which version").

The per-id checks of the suite run on the newest version of each env (``conftest.ENV_IDS``); the ``-v0`` ids keep
their expert pins (tests/tools/test_version_pins.py) and the smoke test here: built, reset and stepped at each of
their levels, with the level scheme they were published with.
"""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from conftest import ENV_IDS, OLDER_IDS, REPO, per_id

import fpgym
from fpgym.randomization import Range
from fpgym.registration import expand_ids, headline_level, latest_ids, levels_of, registered_ids


def test_every_env_has_its_v0_beside_its_v1() -> None:
    """Each env name is registered as ``-v0`` and ``-v1``; the newest are the ``-v1``."""
    assert sorted(OLDER_IDS) == sorted(registered_ids(0)) and len(OLDER_IDS) == 8
    assert sorted(ENV_IDS) == sorted(latest_ids()) == sorted(registered_ids(1))
    assert sorted(i.replace("-v0", "-v1") for i in OLDER_IDS) == sorted(ENV_IDS)


@pytest.mark.parametrize("env_id", per_id(OLDER_IDS))  # the fast tier: one id per robot
def test_an_older_id_runs_at_each_of_its_levels(env_id: str) -> None:
    """A ``-v0`` id builds, resets and steps at ``none``, ``train`` and ``test`` (and refuses the ``-v1`` levels,
    naming its own), with finite observations."""
    assert levels_of(env_id) == ("none", "train", "test") and headline_level(env_id) == "test"
    for level in levels_of(env_id):
        env = gym.make(env_id, randomize=level)
        obs, _ = env.reset(seed=3)
        for _ in range(3):
            obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
        assert np.all(np.isfinite(obs)), (env_id, level)
        env.close()
    with pytest.raises(ValueError, match=r"none, train, test.*'ood-far'"):
        gym.make(env_id, randomize="ood-far").reset(seed=0)


def test_the_v1_ids_take_the_v1_levels() -> None:
    """A ``-v1`` id has ``none``, ``train`` (its headline), ``ood-near`` and ``ood-far`` and refuses ``test``."""
    for env_id in ENV_IDS:
        assert levels_of(env_id) == ("none", "train", "ood-near", "ood-far") and headline_level(env_id) == "train"
    with pytest.raises(ValueError, match=r"none, train, ood-near, ood-far.*'test'"):
        gym.make("fpgym/PumaDeburr-v1", randomize="test").reset(seed=0)


def test_the_randomization_kwarg_reaches_the_levels() -> None:
    """``randomization="v0"`` on a ``-v1`` id whose task holds no ``-v1`` table gives the ``-v0`` levels (the robot's
    ``-v0`` ranges); where the task's own draws are ``-v1`` tables (the PUMA's ``-v1`` surface offset, from its robot
    file), it is refused naming the draw."""
    env = gym.make("fpgym/Irb140Deburr-v1", randomization="v0", randomize="test")
    env.reset(seed=0)
    assert levels_of("fpgym/Irb140Deburr-v1", {"randomization": "v0"}) == ("none", "train", "test")
    assert env.unwrapped.interface.levels == ("none", "train", "test")
    env.close()
    with pytest.raises(ValueError, match=r"surface_offset draw has the levels none, train, ood-near, ood-far"):
        gym.make("fpgym/PumaPolish-v1", randomization="v0")
    with pytest.raises(ValueError, match="randomization"):
        gym.make("fpgym/PumaPolish-v1", randomization="v7")


def test_version_shortcuts_expand() -> None:
    """``all``, ``latest``, ``v0`` and ``v1`` expand to the registered ids, in order, without repeats; other items
    are kept for the caller to check."""
    assert expand_ids(["all"]) == fpgym.registered_ids()
    assert expand_ids(["v1", "latest"]) == registered_ids(1)
    assert expand_ids(["fpgym/PumaPolish-v0", "v0"])[0] == "fpgym/PumaPolish-v0"
    assert len(expand_ids(["fpgym/PumaPolish-v0", "v0"])) == 8
    assert expand_ids(["nope"]) == ["nope"]


def test_ood_intervals_must_be_disjoint() -> None:
    """An ``ood-near`` or ``ood-far`` interval that overlaps the training interval, or each other, is refused."""
    Range((0.0, 1.0), (), 0.5, near=((1.0, 2.0),), far=((2.0, 3.0),))  # touching is disjoint
    with pytest.raises(ValueError, match="ood-near.*overlaps the training"):
        Range((0.0, 1.0), (), 0.5, near=((0.9, 2.0),))
    with pytest.raises(ValueError, match="ood-far.*overlaps the ood-near"):
        Range((0.0, 1.0), (), 0.5, near=((1.0, 2.0),), far=((1.5, 3.0),))
    r = Range((0.0, 1.0), (), 0.5, near=((1.0, 2.0),), far=((2.0, 3.0),))
    rng = np.random.default_rng(0)
    assert all(1.0 <= r.draw("ood-near", rng) <= 2.0 for _ in range(20))
    with pytest.raises(ValueError, match="no level 'test'"):
        r.draw("test", rng)


def test_an_older_id_warns_of_nothing() -> None:
    """``gym.make`` of a ``-v0`` id issues no warning with every warning an error (as a user's ``-W error`` run);
    without fpgym's filter, Gymnasium's out-of-date warning would be raised — the check can fail."""
    code = (
        "import warnings, gymnasium as gym, fpgym\n"
        "gym.make('fpgym/PumaPolish-v0').reset(seed=0)\n"
        "warnings.resetwarnings(); warnings.simplefilter('error')\n"
        "try:\n"
        "    gym.make('fpgym/PumaPolish-v0')\n"
        "except DeprecationWarning as exc:\n"
        "    print('raised', 'out of date' in str(exc))\n"
    )
    out = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "raised True", out.stdout
