"""Demonstrations that teach (issue 25): datasets carry the policy observation and the expert's action, rebuilt
online value for value; mixed-quality datasets (expert, noisy, replay); BC on the policy observation."""

from __future__ import annotations

import copy
import subprocess
import sys
import types
from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest

from fpgym.eval.protocol import EVAL_SEEDS

minari = pytest.importorskip("minari")

IRB, PUMA = "fpgym/Irb140Polish-v0", "fpgym/PumaPolish-v0"
SHORT = {IRB: {"max_time_s": 1.0}, PUMA: {"duration_s": 0.2, "ramp_s": 0.05}}
SEED0 = 7


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A Minari root with short expert datasets of both robots, a noisy and a replay one of the IRB140 and one
    recorded without the policy observation."""
    from fpgym.learn.demonstrations import collect

    path = str(tmp_path_factory.mktemp("minari"))
    collect(IRB, 2, "train", SEED0, env_kwargs=SHORT[IRB], data_path=path)
    collect(PUMA, 1, "train", SEED0, env_kwargs=SHORT[PUMA], data_path=path)
    collect(IRB, 1, "train", SEED0, env_kwargs=SHORT[IRB], data_path=path, noise=2.0)
    collect(IRB, 1, "train", SEED0, env_kwargs=SHORT[IRB], data_path=path, actors=["zero"])
    collect(IRB, 1, "train", SEED0, "fpgym/Irb140Polish/bare-train-v0", SHORT[IRB], path, policy_observation=False)
    yield path


def _ids(env_id: str, quality: str = "expert") -> str:
    from fpgym.learn.demonstrations import default_dataset_id

    return default_dataset_id(env_id, "train", quality)


@pytest.mark.parametrize("env_id", [IRB, PUMA])
def test_the_dataset_carries_the_policy_observation_and_says_how_to_rebuild_it(root: str, env_id: str) -> None:
    from fpgym.learn.demonstrations import (
        EXPERT_ACTION_KEY,
        POLICY_OBS_KEY,
        load,
        policy_observation_record,
        transitions,
    )

    dataset = load(_ids(env_id), root)
    record = policy_observation_record(dataset)
    assert record["key"] == POLICY_OBS_KEY and "fpgym.wrappers.Residual" in record["rebuild"]
    assert list(record["layout"]) == ["env", "expert", "task_error", "history"]
    n_obs = dataset.observation_space.shape[0]
    assert record["layout"]["env"] == [0, n_obs] and record["signals"][-1] == "action"
    for episode in dataset.iterate_episodes():
        steps = len(episode.actions)
        assert episode.infos[POLICY_OBS_KEY].shape == (steps + 1, record["size"])
        assert np.array_equal(episode.infos[POLICY_OBS_KEY][:, :n_obs], episode.observations)
        labels = episode.infos[EXPERT_ACTION_KEY]
        assert np.array_equal(labels[:-1], episode.actions) and not labels[-1].any()  # the expert acted
    obs, act = transitions([dataset], "policy", "expert")
    assert obs.shape == (dataset.total_steps, record["size"]) and act.shape[0] == dataset.total_steps


@pytest.mark.parametrize("env_id", [IRB, PUMA])
def test_the_residual_wrapper_rebuilds_the_recorded_policy_observation_online(root: str, env_id: str) -> None:
    """What the metadata say: Residual(env, observation='policy', history=...) with zero residuals."""
    from fpgym.learn.demonstrations import POLICY_OBS_KEY, episode_metadata, load, policy_observation_record
    from fpgym.wrappers import Residual

    dataset = load(_ids(env_id), root)
    history = policy_observation_record(dataset)["history"]
    for meta, episode in zip(episode_metadata(dataset), dataset.iterate_episodes()):
        env = Residual(
            gym.make(env_id, randomize="train", **SHORT[env_id]), observation="policy", history=history, reward="env"
        )
        online = [env.reset(seed=meta["seed"])[0]]
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        for _ in episode.actions:
            online.append(env.step(zero)[0])
        assert np.array_equal(np.array(online), episode.infos[POLICY_OBS_KEY]), f"episode {episode.id}"


def test_noisy_and_replay_datasets_hold_their_actions_with_the_experts_labels(root: str) -> None:
    from fpgym.learn.demonstrations import EXPERT_ACTION_KEY, episode_metadata, fpgym_metadata, load, recover_env

    noisy, replay = load(_ids(IRB, "noisy"), root), load(_ids(IRB, "replay"), root)
    assert fpgym_metadata(noisy)["policy"] == "noisy" and fpgym_metadata(noisy)["noise_std"] == pytest.approx(6e-4)
    assert fpgym_metadata(replay)["actors"] == ["zero"]
    for dataset in (noisy, replay):
        env = recover_env(dataset)
        for meta, episode in zip(episode_metadata(dataset), dataset.iterate_episodes()):
            labels = episode.infos[EXPERT_ACTION_KEY][:-1]
            assert not np.array_equal(labels, episode.actions)  # what acted is not the expert
            assert np.abs(labels).max() > 0 and "scorecard" in meta
            obs, _ = env.reset(seed=meta["seed"])  # replay stays bit-exact
            assert np.array_equal(obs, episode.observations[0])
            for k, action in enumerate(episode.actions):
                obs, *_ = env.step(action)
                assert np.array_equal(obs, episode.observations[k + 1]), f"{dataset.id} step {k}"
    assert not load(_ids(IRB, "replay"), root)[0].actions.any()  # the zero policy's actions


def test_collection_refuses_eval_seeds_bad_noise_and_saved_runs(root: str) -> None:
    from fpgym.learn.demonstrations import check_collection, collect

    with pytest.raises(ValueError, match="evaluation seeds"):
        collect(IRB, 1, "train", EVAL_SEEDS[5], env_kwargs=SHORT[IRB], data_path=root, noise=1.0)
    with pytest.raises(ValueError, match="evaluation seeds"):
        collect(IRB, 1, "train", EVAL_SEEDS[-1], env_kwargs=SHORT[IRB], data_path=root, actors=["zero"])
    with pytest.raises(ValueError, match="noise"):
        check_collection(IRB, 1, "train", 0, quality="noisy", noise=0.0, data_path=root)
    with pytest.raises(ValueError, match="noise"):
        check_collection(IRB, 1, "train", 0, noise=-1.0, data_path=root)
    with pytest.raises(ValueError, match="history"):
        check_collection(IRB, 1, "train", 0, history=-1, data_path=root)
    with pytest.raises(ValueError, match="model.zip: no such model file"):  # a saved run is checked before acting
        collect(IRB, 1, "train", 50, "fpgym/Irb140Polish/replay2-train-v0", SHORT[IRB], root, actors=["model.zip"])


def test_a_dataset_without_the_policy_observation_is_refused_for_it(root: str) -> None:
    from fpgym.learn.demonstrations import load, policy_observation_record, transitions

    bare = load("fpgym/Irb140Polish/bare-train-v0", root)
    assert policy_observation_record(bare) is None
    assert transitions([bare])[0].shape[1] == bare.observation_space.shape[0]  # the env's observations are there
    with pytest.raises(ValueError, match="no policy observation"):
        transitions([bare], "policy")


def test_a_tampered_policy_observation_record_is_refused(root: str) -> None:
    from fpgym.learn.demonstrations import load, policy_observation_record

    dataset = load(_ids(IRB), root)
    assert policy_observation_record(dataset) is not None
    for key, value in (("layout", {"env": [0, 5]}), ("size", 3), ("history", 1000), ("key", "observations")):
        metadata = copy.deepcopy(dataset.storage.metadata)
        metadata["fpgym"]["policy_observation"][key] = value
        stub = types.SimpleNamespace(
            storage=types.SimpleNamespace(metadata=metadata, data_path=dataset.storage.data_path)
        )
        with pytest.raises(ValueError, match="policy_observation"):
            policy_observation_record(stub)


@pytest.mark.parametrize("base", ["none", "expert", "command"])
def test_bc_on_the_policy_observation_acts_with_its_expert_riding_along(root: str, tmp_path, base: str) -> None:
    pytest.importorskip("torch")
    from fpgym.learn import bc_training
    from fpgym.learn.demonstrations import load, policy_observation_record
    from fpgym.policies.bc_policy import BCPolicy
    from fpgym.policies.registry import make_policy
    from fpgym.residual.observation import ExpertObserved
    from fpgym.wrappers import Scorecard

    dataset = load(_ids(IRB), root)
    record = policy_observation_record(dataset)
    config = bc_training.BCConfig(
        hidden=(32,), steps=30, batch_size=16, observation="policy", label="expert", base=base
    )
    policy = bc_training.train(dataset, config)
    assert policy.obs_shape == (record["size"],)
    assert policy.info["observation"] == "policy" and policy.info["history"] == record["history"]
    path = policy.save(str(tmp_path / "bc.npz"))
    loaded = BCPolicy.load(path)
    assert loaded.base == policy.base and (loaded.base is None) == (base == "none")
    env = Scorecard(gym.make(IRB, randomize="test", **SHORT[IRB]))
    acting = make_policy(path, env, 0)  # the registry builds it with its expert
    assert isinstance(acting, ExpertObserved)
    acting.check(env)
    obs, _ = env.reset(seed=EVAL_SEEDS[0])
    for _ in range(5):
        action = acting(obs)
        assert action.shape == env.action_space.shape and acting.expert_action is not None
        obs, *_ = env.step(action)
    assert acting.queries == 5
    with pytest.raises(ValueError, match="another env"):
        acting.check(Scorecard(gym.make(IRB, **SHORT[IRB])))
    puma = Scorecard(gym.make(PUMA, **SHORT[PUMA]))
    with pytest.raises(ValueError, match="another env"):
        make_policy(path, puma, 0).check(puma)  # the PUMA's policy observation is not the size it takes
    with pytest.raises(ValueError, match="observation='policy'"):
        bc_training.BCConfig(base="expert")
    if base == "command":  # the IRB140's last joint targets, as the action that commands them
        q_cmd = env.unwrapped.obs_layout["q_cmd"]
        assert loaded.base == (q_cmd.start, q_cmd.stop)
        assert np.allclose(
            loaded.base_scale * obs[q_cmd] + loaded.base_offset,
            env.unwrapped.interface.normalize(obs[q_cmd]),
            atol=1e-6,
        )
        with pytest.raises(ValueError, match="holds no command"):
            bc_training.train(load(_ids(PUMA), root), config)  # the PUMA's voltages are not observed


def test_ignored_parts_of_the_observation_do_not_move_the_action(root: str) -> None:
    pytest.importorskip("torch")
    from fpgym.learn import bc_training
    from fpgym.learn.demonstrations import load

    dataset = load(_ids(IRB), root)
    config = bc_training.BCConfig(hidden=(16,), steps=20, batch_size=16, ignore=("q_cmd", "time"))
    policy = bc_training.train(dataset, config)
    assert policy.info["ignored"] == list(range(0, 6)) + [12]
    obs = dataset[0].observations[5].copy()
    moved = obs.copy()
    moved[:6] += 0.3
    moved[12] += 5.0
    assert np.array_equal(policy(obs), policy(moved))
    moved[6] += 1.0  # the force is seen
    assert not np.array_equal(policy(obs), policy(moved))
    with pytest.raises(ValueError, match="not parts of the observation"):
        bc_training.train(dataset, bc_training.BCConfig(steps=2, ignore=("elbow",)))


def test_a_policy_file_with_a_bad_base_or_observation_is_refused(tmp_path) -> None:
    from fpgym.policies.bc_policy import BCPolicy

    layers = [(np.ones((4, 2)), np.zeros(2))]
    ones, zeros = np.ones(4), np.zeros(2)
    good = BCPolicy(layers, np.zeros(4), ones, zeros, np.ones(2), -np.ones(2), np.ones(2), base=(1, 3))
    loaded = BCPolicy.load(good.save(str(tmp_path / "good.npz")))
    obs = np.array([0.0, 0.25, -0.5, 0.0])
    assert np.allclose(loaded(obs), np.clip(obs[1:3] + obs.sum(), -1, 1))  # the base is added
    for base, info in (
        ((2, 5), {}),
        ((0, 1), {}),
        (None, {"observation": "pixels"}),
        (None, {"observation": "policy", "history": -1}),
    ):
        bad = BCPolicy(layers, np.zeros(4), ones, zeros, np.ones(2), -np.ones(2), np.ones(2), info=info)
        bad.base = base
        path = bad.save(str(tmp_path / "bad.npz"))
        with pytest.raises(ValueError, match="bad.npz"):
            BCPolicy.load(path)


def test_import_fpgym_imports_neither_minari_torch_nor_d3rlpy() -> None:
    code = (
        "import sys, fpgym, fpgym.learn.demonstrations, fpgym.learn.bc_training, fpgym.learn.dagger, "
        "fpgym.residual.observation; "
        "bad = [m for m in ('minari', 'torch', 'd3rlpy') if m in sys.modules]; assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
