"""Expert demonstrations as Minari datasets (fpgym.learn.demonstrations) and behaviour cloning on them
(fpgym.learn.bc_training)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest
from conftest import load_script

import fpgym
from fpgym.env import resolved_kwargs
from fpgym.eval.protocol import EVAL_SEEDS
from fpgym.wrappers import SCORECARD_KEYS

minari = pytest.importorskip("minari")

IRB, PUMA = "fpgym/Irb140Polish-v0", "fpgym/PumaPolish-v0"
IRB_KWARGS = {"max_time_s": 1.0}
PUMA_KWARGS = {"duration_s": 0.2, "ramp_s": 0.05}
IRB_SEED0, PUMA_SEED0 = 3, 11


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A Minari root with two short IRB140 episodes and one short PUMA episode (and $MINARI_DATASETS_PATH pointing
    at it for the module's tests, as a user would set it)."""
    from fpgym.learn.demonstrations import collect

    path = str(tmp_path_factory.mktemp("minari"))
    collect(IRB, 2, "train", IRB_SEED0, env_kwargs=IRB_KWARGS, data_path=path)
    collect(PUMA, 1, "train", PUMA_SEED0, env_kwargs=PUMA_KWARGS, data_path=path)
    assert "MINARI_DATASETS_PATH" not in os.environ or os.environ["MINARI_DATASETS_PATH"] != path  # restored
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", path)
        yield path


CASES = [
    (IRB, "fpgym/Irb140Polish/expert-train-v0", 2, IRB_SEED0),
    (PUMA, "fpgym/PumaPolish/expert-train-v0", 1, PUMA_SEED0),
]


def test_default_id_follows_minaris_grammar() -> None:
    from minari.dataset.minari_dataset import parse_dataset_id

    from fpgym.learn.demonstrations import default_dataset_id

    assert default_dataset_id(PUMA, "train") == "fpgym/PumaPolish/expert-train-v0"
    assert parse_dataset_id(default_dataset_id(IRB, "test")) == ("fpgym/Irb140Polish", "expert-test", 0)


@pytest.mark.parametrize("env_id, dataset_id, episodes, seed0", CASES)
def test_datasets_load_back_with_ids_counts_and_scorecards(
    root: str, env_id: str, dataset_id: str, episodes: int, seed0: int
) -> None:
    from fpgym.learn.demonstrations import episode_metadata, fpgym_metadata

    assert dataset_id in minari.list_local_datasets()
    dataset = minari.load_dataset(dataset_id)
    assert dataset.id == dataset_id
    assert dataset.total_episodes == episodes
    assert os.path.commonpath([str(dataset.storage.data_path), root]) == root  # under the chosen root, not ~/.minari
    meta = episode_metadata(dataset)
    assert [m["seed"] for m in meta] == [seed0 + i for i in range(episodes)]
    steps = 0
    for m, episode in zip(meta, dataset.iterate_episodes()):
        card = m["scorecard"]
        assert set(card) == set(SCORECARD_KEYS)
        assert card["steps"] == len(episode) == m["total_steps"]
        assert isinstance(card["success"], bool) and isinstance(card["complete"], bool)
        assert m["return"] == pytest.approx(float(np.sum(episode.rewards)))
        assert bool(episode.terminations[-1] or episode.truncations[-1])
        assert not episode.terminations[:-1].any() and not episode.truncations[:-1].any()
        steps += len(episode)
    assert dataset.total_steps == steps
    record = fpgym_metadata(dataset)
    assert record["env_id"] == env_id and record["level"] == "train"
    assert record["env_kwargs"]["randomize"] == "train"
    assert record["env_version"] == 0 and record["fpgym_version"] == fpgym.__version__
    env = gym.make(env_id, **record["env_kwargs"])  # the collection env: every kwarg it was built with is recorded
    assert record["env_kwargs_resolved"] == env.unwrapped.resolved_kwargs
    env.close()
    with open(os.path.join(str(dataset.storage.data_path), "metadata.json"), encoding="utf-8") as f:
        stored = json.load(f)["fpgym"]  # in the file a user is handed, not only as loaded
    assert stored["env_kwargs_resolved"]["friction"] == gym.spec(env_id).kwargs["friction"]


@pytest.mark.parametrize("env_id, dataset_id, episodes, seed0", CASES)
def test_replaying_the_actions_reproduces_the_observations(
    root: str, env_id: str, dataset_id: str, episodes: int, seed0: int
) -> None:
    from fpgym.learn.demonstrations import episode_metadata, load, recover_env

    dataset = minari.load_dataset(dataset_id)
    env = dataset.recover_environment()  # the collection env, from the dataset's own env spec
    assert env.spec.id == env_id and env.spec.kwargs["randomize"] == "train"
    assert dataset.recover_environment(eval_env=True).spec.kwargs["randomize"] == "test"  # the protocol's report
    ours = recover_env(load(dataset_id))  # the same env, from the checked fpgym record (docs/demonstrations.md)
    assert ours.spec.id == env_id and ours.spec.kwargs == env.spec.kwargs
    for m, episode in zip(episode_metadata(dataset), dataset.iterate_episodes()):
        fresh = gym.make(env_id, randomize="train", **(IRB_KWARGS if env_id == IRB else PUMA_KWARGS))
        for replay in (env, fresh, ours):
            obs, _ = replay.reset(seed=m["seed"])
            assert np.array_equal(obs, episode.observations[0])
            for k, action in enumerate(episode.actions):
                obs, reward, terminated, truncated, _ = replay.step(action)
                assert np.array_equal(obs, episode.observations[k + 1]), f"episode {episode.id} step {k}"
                assert reward == episode.rewards[k]
                assert (terminated, truncated) == (episode.terminations[k], episode.truncations[k])
        fresh.close()


def test_collect_refuses_eval_seeds_existing_ids_and_bad_levels(root: str) -> None:
    from fpgym.learn.demonstrations import collect

    with pytest.raises(ValueError, match="evaluation seeds"):
        collect(IRB, 2, "train", EVAL_SEEDS[0] - 1, env_kwargs=IRB_KWARGS, data_path=root)
    with pytest.raises(ValueError, match="exists already"):
        collect(IRB, 1, "train", 0, env_kwargs=IRB_KWARGS, data_path=root)
    with pytest.raises(ValueError, match="level"):
        collect(IRB, 1, "hard", 0, data_path=root)
    with pytest.raises(ValueError, match="contradicts"):
        collect(IRB, 1, "train", 0, env_kwargs={"randomize": "test"}, data_path=root)


@pytest.mark.parametrize("env_id, dataset_id", [(IRB, CASES[0][1]), (PUMA, CASES[1][1])])
def test_bc_trains_and_acts_in_bounds(root: str, tmp_path, env_id: str, dataset_id: str) -> None:
    pytest.importorskip("torch")
    from fpgym.learn import bc_training
    from fpgym.policies.bc_policy import BCPolicy

    dataset = minari.load_dataset(dataset_id)
    losses: list[float] = []
    policy = bc_training.train(
        dataset,
        bc_training.BCConfig(hidden=(32, 32), steps=20, batch_size=16),
        progress=lambda step, loss: losses.append(loss),
    )
    assert losses and all(np.isfinite(losses))
    assert policy.info["env_id"] == env_id and policy.info["datasets"] == [dataset_id]
    assert policy.info["env_version"] == 0 and policy.info["fpgym_version"] == fpgym.__version__
    assert policy.info["env_kwargs_resolved"] == resolved_kwargs(env_id, policy.info["env_kwargs"])
    env = gym.make(env_id, **(IRB_KWARGS if env_id == IRB else PUMA_KWARGS))
    policy.check(env)
    obs, _ = env.reset(seed=0)
    far = obs + 1e3 * np.abs(obs).max()  # far outside the data: the clipping must still hold
    episode_obs = dataset[0].observations[-1]
    for o in (obs, far, -far, episode_obs):
        action = policy(o)
        assert action.shape == env.action_space.shape and action.dtype == np.float32
        assert np.all(action >= -1.0) and np.all(action <= 1.0)
    loaded = BCPolicy.load(policy.save(str(tmp_path / "bc.npz")))
    assert np.array_equal(loaded(episode_obs), policy(episode_obs)) and loaded.info == policy.info
    other = gym.make(PUMA if env_id == IRB else IRB)
    with pytest.raises(ValueError, match="another env"):
        policy.check(other)
    kwargs = IRB_KWARGS if env_id == IRB else PUMA_KWARGS
    row = bc_training.rollout(loaded, env_id, 0, {**kwargs, "randomize": "test"})
    assert row["policy"] == "bc" and row["randomize"] == "test" and set(SCORECARD_KEYS) <= set(row)


def test_bc_fits_a_dataset_better_with_more_steps(root: str) -> None:
    pytest.importorskip("torch")
    from fpgym.learn import bc_training

    dataset = minari.load_dataset(CASES[0][1])
    short = bc_training.train(dataset, bc_training.BCConfig(hidden=(32,), steps=2, batch_size=32))
    longer = bc_training.train(dataset, bc_training.BCConfig(hidden=(32,), steps=300, batch_size=32))
    assert longer.info["loss"] < 0.5 * short.info["loss"]  # the MSE over every transition, standardised actions


def test_scripts_collect_train_and_score(tmp_path) -> None:
    pytest.importorskip("torch")
    collect = load_script("baselines/collect_demos.py")
    train = load_script("baselines/train_bc.py")
    path = str(tmp_path / "data")
    assert (
        collect.main(["--env", IRB, "--episodes", "1", "--seed", "5", "--path", path, "--set", "max_time_s=1.0"]) == 0
    )
    assert collect.main(["--env", IRB, "--episodes", "1", "--seed", "5", "--path", path]) == 2  # exists already
    model = str(tmp_path / "bc.npz")
    out = str(tmp_path / "rows.json")
    assert (
        train.main(["--env", IRB, "--path", path, "--out", model, "--steps", "5", "--episodes", "1", "--json", out])
        == 0
    )
    with open(out, encoding="utf-8") as f:
        rows = json.load(f)["episodes"]
    assert [(r["policy"], r["seed"], r["randomize"]) for r in rows] == [
        ("expert", EVAL_SEEDS[0], "test"),
        ("bc", EVAL_SEEDS[0], "test"),
    ]
    assert rows[0]["steps"] == 33 and rows[1]["steps"] <= 33  # the dataset's kwargs (max_time_s=1.0) reach them
    assert train.main(["--load", model, "--episodes", "1", "--no-eval"]) == 0


def test_import_fpgym_imports_neither_minari_nor_torch() -> None:
    code = (
        "import sys, fpgym, fpgym.learn.demonstrations, fpgym.learn.bc_training; "
        "assert 'minari' not in sys.modules and 'torch' not in sys.modules, sorted(sys.modules)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
