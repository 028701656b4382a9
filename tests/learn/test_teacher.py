"""The teacher of a dataset and of DAgger (``collect_demos.py --teacher``, ``dagger.py --teacher``): another
classical controller than the expert acts and labels, and the dataset says so; tiny episodes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import load_script

minari = pytest.importorskip("minari")

PUMA, IRB = "fpgym/PumaPolish-v0", "fpgym/Irb140Polish-v0"


def test_expert_wrist_acts_labels_and_is_recorded(tmp_path) -> None:
    from fpgym.experts import make_expert
    from fpgym.learn.demonstrations import fpgym_metadata, load, policy_observation_record, transitions

    script = load_script("baselines/collect_demos.py")
    assert (
        script.main(
            [
                "--env",
                PUMA,
                "--episodes",
                "1",
                "--seed",
                "500",
                "--teacher",
                "expert-wrist",
                "--set",
                "duration_s=0.2",
                "ramp_s=0.05",
                "--path",
                str(tmp_path),
            ]
        )
        == 0
    )
    data = load("fpgym/PumaPolish/expert-wrist-train-v0", str(tmp_path))  # the teacher names the default id
    record = fpgym_metadata(data)
    assert record["teacher"] == "expert-wrist" and record["env_kwargs"]["wrist_sensor"] is True  # its sensor added
    assert policy_observation_record(data)["expert"] == "expert-wrist"
    episode = data[0]
    env = gym.make(PUMA, **record["env_kwargs"])
    wrist, plain = make_expert(env, force_feedback="wrist"), make_expert(env)
    obs, _ = env.reset(seed=500)
    ours, theirs = [], []
    for action in episode.actions:  # the recorded actions are the wrist teacher's, not the plain expert's
        ours.append(wrist(obs))
        theirs.append(plain(obs))
        obs = env.step(action)[0]
    env.close()
    ours, theirs = np.array(ours, dtype=episode.actions.dtype), np.array(theirs, dtype=episode.actions.dtype)
    np.testing.assert_array_equal(episode.actions, ours)
    assert not np.allclose(episode.actions, theirs, atol=1e-6)
    np.testing.assert_array_equal(transitions([data], "env", "expert")[1], ours)


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--teacher", "nobody"], "unknown teacher 'nobody'"),
        (["--teacher", "expert-wrist", "--env", IRB], "does not apply to fpgym/Irb140Polish-v0"),
        (["--teacher", "expert-wrist", "--set", "wrist_sensor=False"], "needs the env kwargs"),
    ],
)
def test_a_bad_teacher_is_refused_in_one_line(tmp_path, capsys, argv: list[str], says: str) -> None:
    script = load_script("baselines/collect_demos.py")
    assert script.main(["--episodes", "1", "--path", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1
    assert not list(tmp_path.rglob("metadata.json"))  # refused before any episode


def test_bc_refuses_datasets_of_different_teachers(tmp_path) -> None:
    pytest.importorskip("torch")
    from fpgym.learn import bc_training
    from fpgym.learn.demonstrations import collect

    short = {"duration_s": 0.1, "ramp_s": 0.05, "wrist_sensor": True}  # the same spaces, two teachers
    plain = collect(PUMA, 1, "train", 510, env_kwargs=short, data_path=str(tmp_path))
    wrist = collect(PUMA, 1, "train", 511, env_kwargs=short, data_path=str(tmp_path), teacher="expert-wrist")
    bc = bc_training.BCConfig(hidden=(8,), steps=2, batch_size=8, observation="policy")
    assert bc_training.train([wrist], bc).info["expert"] == "expert-wrist"  # the clone acts with its teacher
    with pytest.raises(ValueError, match="different experts' signals"):
        bc_training.train([plain, wrist], bc)


def test_dagger_takes_another_teacher_for_its_labels(tmp_path, capsys) -> None:
    pytest.importorskip("torch")
    from fpgym.experts import make_expert
    from fpgym.learn import bc_training, dagger
    from fpgym.learn.demonstrations import collect

    data = collect(IRB, 1, "train", 600, env_kwargs={"max_time_s": 0.5}, data_path=str(tmp_path))
    bc = bc_training.BCConfig(
        hidden=(16,), steps=10, batch_size=16, observation="policy", label="expert", base="expert"
    )
    policy = bc_training.train([data], bc)
    kwargs = {"max_time_s": 4.0, "randomize": "test"}  # a stiff workpiece: the privileged gains differ in contact
    states, labels, _ = dagger.rollout(IRB, kwargs, policy, 701)
    same_states, taught, _ = dagger.rollout(IRB, kwargs, policy, 701, teacher="privileged")
    np.testing.assert_array_equal(states, same_states)  # the student sees the same: the learner acts, not the teacher
    assert not np.allclose(labels, taught)
    env = gym.make(IRB, **kwargs)
    obs, _ = env.reset(seed=701)
    np.testing.assert_array_equal(taught[0], np.asarray(make_expert(env, privileged=True)(obs), taught.dtype))
    env.close()
    with pytest.raises(ValueError, match="unknown teacher 'nobody'"):
        dagger.DAggerConfig(teacher="nobody")
    with pytest.raises(ValueError, match="does not apply to fpgym/Irb140Polish-v0"):  # before any fit
        dagger.run(
            [data], dagger.DAggerConfig(bc=bc, teacher="expert-wrist", rounds=1, episodes=1), str(tmp_path / "out")
        )
    assert not (tmp_path / "out").exists()
