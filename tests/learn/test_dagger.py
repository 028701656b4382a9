"""DAgger with the expert as the online teacher (fpgym.learn.dagger, baselines/dagger.py), and the success
criterion a learner is scored by: tiny budgets, one short IRB140 episode length."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import load_script

from fpgym.eval.protocol import EVAL_SEEDS

minari = pytest.importorskip("minari")
pytest.importorskip("torch")

IRB = "fpgym/Irb140Polish-v0"
SHORT = {"max_time_s": 1.0}
SEED0 = 21


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    from fpgym.learn.demonstrations import collect

    path = str(tmp_path_factory.mktemp("minari"))
    collect(IRB, 2, "train", SEED0, env_kwargs=SHORT, data_path=path)
    yield path


def _tiny(**kwargs):
    from fpgym.learn.bc_training import BCConfig
    from fpgym.learn.dagger import DAggerConfig

    bc = BCConfig(hidden=(16,), steps=10, batch_size=16, observation="policy", label="expert", base="expert")
    return DAggerConfig(bc=bc, **kwargs)


def test_the_dagger_loop_queries_the_expert_and_grows_the_dataset(root: str, tmp_path) -> None:
    from fpgym.learn import dagger
    from fpgym.learn.demonstrations import load
    from fpgym.policies.bc_policy import BCPolicy

    dataset = load("fpgym/Irb140Polish/expert-train-v0", root)
    out = str(tmp_path / "rounds")
    lines: list[str] = []
    policy = dagger.run(dataset, _tiny(rounds=2, episodes=1, seed0=500), out, progress=lines.append)
    log = policy.info["dagger"]
    rounds = log["rounds"]
    assert [r["round"] for r in rounds] == [1, 2] and [r["seeds"] for r in rounds] == [[500], [501]]
    queries = sum(sum(r["steps"]) for r in rounds)  # one query per step the learner took
    assert log["expert_queries"] == queries == rounds[-1]["expert_queries"] > 0
    assert log["initial_transitions"] == dataset.total_steps
    assert policy.info["transitions"] == dataset.total_steps + queries == rounds[-1]["transitions"]
    assert rounds[0]["transitions"] < rounds[1]["transitions"]
    assert sorted(os.listdir(out)) == ["round0.npz", "round1.npz", "round2.npz"] and len(lines) == 3
    saved = BCPolicy.load(os.path.join(out, "round2.npz"))
    assert saved.info["dagger"]["expert_queries"] == queries and saved.base == policy.base


def test_the_teacher_labels_are_the_experts_actions(root: str) -> None:
    """With the expert's action executed at every step (β → 1), the rollout is the expert's episode: its labels
    are the dataset's actions of the same seed, bit for bit."""
    from fpgym.learn import bc_training, dagger
    from fpgym.learn.demonstrations import episode_metadata, load

    dataset = load("fpgym/Irb140Polish/expert-train-v0", root)
    policy = bc_training.train(dataset, _tiny().bc)
    meta, episode = episode_metadata(dataset)[0], dataset[0]
    states, labels, card = dagger.rollout(IRB, {**SHORT, "randomize": "train"}, policy, meta["seed"], beta=1.0 - 1e-12)
    assert np.array_equal(labels, episode.actions) and card["steps"] == len(episode.actions)
    assert np.array_equal(states, episode.infos["policy_observation"][:-1])


def test_dagger_refuses_eval_seeds_and_a_learner_blind_to_the_expert(root: str, tmp_path) -> None:
    from fpgym.learn import dagger
    from fpgym.learn.bc_training import BCConfig
    from fpgym.learn.dagger import DAggerConfig
    from fpgym.learn.demonstrations import load

    with pytest.raises(ValueError, match="evaluation seeds"):
        _tiny(rounds=2, episodes=3, seed0=EVAL_SEEDS[0] - 4)
    with pytest.raises(ValueError, match="beta"):
        _tiny(beta=1.0)
    with pytest.raises(ValueError, match="rounds"):
        _tiny(rounds=0)
    dataset = load("fpgym/Irb140Polish/expert-train-v0", root)
    with pytest.raises(ValueError, match="policy observation"):
        dagger.run(dataset, DAggerConfig(bc=BCConfig(steps=2)), str(tmp_path))


def test_zero_and_random_fail_the_success_criterion_where_the_expert_passes() -> None:
    """What a learner's success is measured against: the zero and random actions fail the criterion on the
    protocol's first evaluation seed where the expert passes it."""
    from fpgym.eval.runner import rollout

    rows = {name: rollout(IRB, name, EVAL_SEEDS[1], {"randomize": "test"})[0] for name in ("expert", "zero", "random")}
    assert rows["expert"]["success"]
    assert not rows["zero"]["success"] and not rows["random"]["success"]


def test_the_script_trains_scores_and_refuses(root: str, tmp_path) -> None:
    script = load_script("baselines/dagger.py")
    out, rows = str(tmp_path / "rounds"), str(tmp_path / "rows.json")
    assert (
        script.main(
            [
                "--env",
                IRB,
                "--path",
                root,
                "--out",
                out,
                "--rounds",
                "1",
                "--rollouts",
                "1",
                "--steps",
                "5",
                "--hidden",
                "8",
                "--episodes",
                "1",
                "--json",
                rows,
            ]
        )
        == 0
    )
    with open(rows, encoding="utf-8") as f:
        report = json.load(f)
    assert [r["policy"] for r in report["episodes"]] == ["expert", "bc-policy-obs", "dagger"]
    assert all(r["seed"] == EVAL_SEEDS[0] and r["randomize"] == "test" for r in report["episodes"])
    assert report["info"]["dagger"]["expert_queries"] > 0
    assert script.main(["--env", IRB, "--path", str(tmp_path / "nowhere"), "--out", out]) == 2
    with pytest.raises(SystemExit) as exit_:
        script.main(["--env", IRB, "--path", root, "--seed0", str(EVAL_SEEDS[0])])
    assert exit_.value.code == 2
