"""The policy registry: one table of names and policy files (fpgym.policies.registry)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fpgym
from fpgym.experts import ImpedancePolicy, make_baseline
from fpgym.policies import registry
from fpgym.policies.bc_policy import BCPolicy


def test_every_name_is_one_row_and_the_views_read_the_rows() -> None:
    names = [spec.name for spec in registry.REGISTRY if spec.matches is None]
    assert len(names) == len(set(names)) and tuple(names) == registry.NAMES
    assert registry.CLASSICAL == (
        "expert",
        "observer",
        "expert-wrist",
        "wrist-integral",
        "adaptive-stiffness",
        "jam-aware",
        "privileged",
        "privileged-wrist",
        "privileged-integral",
        "privileged-observer",
    )
    loops = {n for n in names if n.startswith(("expert", "privileged"))} | {
        "wrist-integral",
        "observer",
        "adaptive-stiffness",
        "jam-aware",
    }  # make_expert's
    assert set(registry.EXPERTS) == loops
    assert "expert-ours" in registry.NAMES and "expert-ours" not in registry.CLI_NAMES
    for name in registry.CLASSICAL:
        assert registry.lookup(name).expert is not None


def test_a_name_or_a_file_finds_its_row(tmp_path) -> None:
    assert registry.lookup("pd").interface == "drives"
    assert registry.lookup("runs/x/model.zip").pack is not None
    assert registry.lookup("bc.npz").pack is None and not registry.lookup("bc.npz").cli
    assert registry.find(str(tmp_path)) is None  # a folder without a model.zip is no run folder
    (tmp_path / "model.zip").write_bytes(b"zip")
    (tmp_path / "run.json").write_text("{}")
    folder = registry.lookup(str(tmp_path))
    assert folder.name == "run folder" and folder.pack(str(tmp_path)) == {"model.zip": b"zip", "run.json": b"{}"}
    with pytest.raises(ValueError, match="unknown policy 'nosuch'"):
        registry.lookup("nosuch")
    with pytest.raises(ValueError, match="unknown expert 'pd'"):
        registry.expert_options("pd")


def test_where_a_policy_applies_and_what_it_needs() -> None:
    assert registry.supports("pd", "fpgym/PumaPolish-v0") and not registry.supports("pd", "fpgym/Irb140Polish-v0")
    assert registry.supports("expert-scheduled", "fpgym/Irb140Deburr-v0")
    assert registry.supports("adaptive-stiffness", "fpgym/Irb140Curved-v1")
    assert not registry.supports("adaptive-stiffness", "fpgym/Irb140Insert-v1")
    assert not registry.supports("adaptive-stiffness", "fpgym/PumaPolish-v1")
    assert not registry.supports("expert-scheduled", "fpgym/Irb140Insert-v0")
    assert registry.supports("jam-aware", "fpgym/Irb140Insert-v1") and not registry.supports(
        "jam-aware", "fpgym/Irb140Polish-v1"
    )
    assert not registry.supports("jam-aware", "fpgym/PumaInsert-v1")
    assert registry.supports("model.zip", "fpgym/Irb140Insert-v0")
    assert (
        registry.why_not("expert-scheduled") == "it needs the IRB140's joint-target link and it applies to the "
        "surface tasks"
    )
    assert registry.policy_env_kwargs("expert-wrist", "fpgym/PumaPolish-v0", {"seed_note": 1}) == {
        "wrist_sensor": True,
        "seed_note": 1,
    }
    assert registry.policy_env_kwargs("expert-wrist", "fpgym/Irb140Polish-v0") == {}


def test_the_rows_build_the_policies_the_names_always_meant(tmp_path) -> None:
    env = gym.make("fpgym/PumaPolish-v0")
    assert isinstance(registry.make_policy("pd", env, 0), ImpedancePolicy)
    assert isinstance(make_baseline(env), ImpedancePolicy) and isinstance(fpgym.make_baseline(env), ImpedancePolicy)
    with pytest.raises(ValueError, match=r"unknown baseline 'zero'; choose one of \['pd'\]"):
        make_baseline(env, "zero")
    obs, _ = env.reset(seed=0)
    assert not registry.make_policy("zero", env, 0)(obs).any()
    first = registry.make_policy("random", env, 3)(obs)
    assert np.array_equal(first, registry.make_policy("random", env, 3)(obs))
    expert = registry.make_policy("expert-lq", env, 0)
    assert type(expert) is type(fpgym.make_expert(env, variant="lq"))
    space = env.action_space
    policy = BCPolicy(
        [(np.zeros((env.observation_space.shape[0], space.shape[0])), np.zeros(space.shape[0]))],
        np.zeros(env.observation_space.shape),
        np.ones(env.observation_space.shape),
        np.zeros(space.shape),
        np.ones(space.shape),
        space.low,
        space.high,
    )
    loaded = registry.make_policy(policy.save(str(tmp_path / "bc.npz")), env, 0)
    assert isinstance(loaded, BCPolicy) and np.array_equal(loaded(obs), policy(obs))
    env.close()
