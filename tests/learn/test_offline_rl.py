"""The offline-RL baseline (fpgym.learn.offline_rl, baselines/train_offline.py): d3rlpy's TD3+BC on the datasets,
tiny budgets."""

from __future__ import annotations

import json
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import load_script

from fpgym.eval.protocol import EVAL_SEEDS

minari = pytest.importorskip("minari")
pytest.importorskip("d3rlpy")

IRB = "fpgym/Irb140Polish-v0"
SHORT = {"max_time_s": 1.0}


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    from fpgym.learn.demonstrations import collect

    path = str(tmp_path_factory.mktemp("minari"))
    collect(IRB, 2, "train", 31, env_kwargs=SHORT, data_path=path)
    collect(IRB, 1, "train", 41, env_kwargs=SHORT, data_path=path, noise=1.0)
    yield path


def test_the_episodes_become_transitions_with_rewards_and_episode_ends(root: str) -> None:
    from fpgym.learn.demonstrations import load
    from fpgym.learn.offline_rl import episode_arrays

    datasets = [load("fpgym/Irb140Polish/expert-train-v0", root), load("fpgym/Irb140Polish/noisy-train-v0", root)]
    arrays = episode_arrays(datasets)
    steps = sum(d.total_steps for d in datasets)
    assert arrays["observations"].shape[0] == arrays["actions"].shape[0] == steps == len(arrays["rewards"])
    ends = arrays["terminals"] + arrays["timeouts"]
    assert ends.sum() == 3 and ends[-1] == 1 and set(np.unique(ends)) == {0.0, 1.0}  # one end per episode
    episode = datasets[1][0]
    assert np.array_equal(arrays["actions"][-len(episode.actions) :], episode.actions)  # the executed, noisy ones
    assert np.array_equal(arrays["rewards"][-len(episode.actions) :], episode.rewards)


def test_td3_plus_bc_trains_and_is_scored_like_the_protocol(root: str) -> None:
    from fpgym.learn import offline_rl
    from fpgym.learn.demonstrations import load

    dataset = load("fpgym/Irb140Polish/expert-train-v0", root)
    algo, info = offline_rl.train(dataset, offline_rl.OfflineConfig(steps=4, batch_size=16))
    assert info["transitions"] == dataset.total_steps and info["observation"] == "policy" and info["history"] == 3
    rows = offline_rl.evaluate(algo, info, EVAL_SEEDS[:1], "test")
    assert [(r["policy"], r["seed"], r["randomize"]) for r in rows] == [("td3+bc", EVAL_SEEDS[0], "test")]
    assert rows[0]["steps"] >= 1 and "success" in rows[0]
    with pytest.raises(ValueError, match="steps"):
        offline_rl.OfflineConfig(steps=0)


def test_the_script_refuses_and_scores(root: str, tmp_path) -> None:
    script = load_script("baselines/train_offline.py")
    rows = str(tmp_path / "rows.json")
    assert (
        script.main(
            [
                "--env",
                IRB,
                "--path",
                root,
                "--steps",
                "2",
                "--batch-size",
                "8",
                "--episodes",
                "1",
                "--out",
                str(tmp_path / "m.d3"),
                "--json",
                rows,
            ]
        )
        == 0
    )
    with open(rows, encoding="utf-8") as f:
        assert [r["policy"] for r in json.load(f)["episodes"]] == ["expert", "td3+bc"]
    assert script.main(["--env", IRB, "--path", str(tmp_path / "nowhere")]) == 2
