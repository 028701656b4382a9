"""train.py: a run trains, saves a model that carries how it was trained, and evaluate.py scores it exactly as
trained (a residual over the expert, with its normalisation); bad arguments are one-line errors (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import run_main, run_python

pytest.importorskip("stable_baselines3")


_run = run_main  # the scripts' logic, in this process; tiny_run (conftest) and test_help_shows_the_defaults run
# train.py as a user does


def test_a_run_carries_how_it_was_trained(tiny_run: Path) -> None:
    files = {p.name for p in tiny_run.iterdir()}
    assert {
        "model.zip",
        "policy.pt",
        "run.json",
        "obs_norm.npz",
        "vecnormalize.pkl",
        "scorecards.json",
        "scorecards.md",
        "learning_curve.csv",
        "learning_curve.png",  # drawn by train.py beside the run
        "training_curve.csv",
        "checkpoints",
    } <= files
    run = json.loads((tiny_run / "run.json").read_text())
    assert run["env"] == "fpgym/PumaPolish-v0" and run["residual"] and run["scale"] == 0.0005
    assert run["policy_period"] == 10 and run["env_kwargs"] == {"randomize": "train"} and run["obs_shape"] == [60]
    assert run["extra"]["torch_threads"] == 1
    summary = json.loads((tiny_run / "scorecards.json").read_text())
    assert {r["policy"] for r in summary["episodes"]} == {"expert", "learned"}
    assert all(r["randomize"] == "test" and r["seed"] == 30_000 for r in summary["episodes"])  # VALIDATION_SEEDS


def test_evaluate_scores_the_model_as_trained(tiny_run: Path, tmp_path: Path) -> None:
    """evaluate.py --policy run/model.zip applies the residual over the expert: on the default env its e3 is
    within 5 % of the expert's (the authority is tiny) but not the expert's (the residual acts)."""
    out = tmp_path / "eval.json"
    _run("baselines/evaluate.py", "--policy", "expert", str(tiny_run / "model.zip"), "--json", str(out))
    expert, learned = json.loads(out.read_text())["episodes"]
    assert learned["success"] and learned["steps"] == expert["steps"] == 6500  # env steps: inside the wrapper
    e3, e3_expert = learned["force_err_rms_n"], expert["force_err_rms_n"]
    assert abs(e3 - e3_expert) <= 0.05 * e3_expert and e3 != e3_expert, (e3, e3_expert)


def test_a_model_that_does_not_fit_is_refused(tiny_run: Path) -> None:
    proc = _run(
        "baselines/evaluate.py", "--env", "fpgym/Irb140Polish-v0", "--policy", str(tiny_run / "model.zip"), check=False
    )
    assert proc.returncode == 2
    assert "was trained on fpgym/PumaPolish-v0, not fpgym/Irb140Polish-v0" in proc.stderr.splitlines()[-1]


def test_a_raw_model_with_other_observations_is_refused(tmp_path: Path) -> None:
    """A model without run files (a plain SB3 zip: loaded only with --trust), trained on 13-float IRB140
    observations, given the PUMA (45 floats)."""
    from conftest import save_tiny_ppo

    path = save_tiny_ppo(str(tmp_path / "ppo.zip"), max_time_s=0.3, steps=32)
    proc = _run("baselines/evaluate.py", "--env", "fpgym/PumaPolish-v0", "--policy", path, "--trust", check=False)
    assert proc.returncode == 2
    line = proc.stderr.splitlines()[-1]
    assert "expects observations of shape (13,)" in line and "fpgym/PumaPolish-v0" in line and "(45,)" in line


@pytest.mark.parametrize(
    "args, message",
    [
        (["--timesteps", "0"], "--timesteps must be >= 1"),
        (["--timesteps", "-5"], "--timesteps must be >= 1"),
        (["--n-envs", "0"], "--n-envs must be >= 1"),
        (["--eval-episodes", "0"], "--eval-episodes must be >= 1"),
        (["--eval-episodes", "21"], "--eval-episodes must be <= 20 (the validation seeds)"),
        (["--env", "fpgym/NoSuch-v0"], "unknown env"),
        (["--set", "force_n=-3"], "force_n must be >= 0"),
        (["--set", "randomize=test"], "--randomize"),
        (["--set", "wrist_sensor"], "KEY=VALUE"),
        (["--set", "nosuch=1"], "takes no kwarg 'nosuch'"),
    ],
)
def test_bad_arguments_are_one_line_errors(args: list[str], message: str, tmp_path: Path) -> None:
    proc = _run("train.py", *args, "--out", str(tmp_path / "never"), check=False)
    assert proc.returncode == 2 and message in proc.stderr.splitlines()[-1], proc.stderr
    assert not (tmp_path / "never").exists()


def test_an_existing_run_is_not_overwritten(tiny_run: Path) -> None:
    before = (tiny_run / "model.zip").read_bytes()
    proc = _run("train.py", "--timesteps", "10", "--out", str(tiny_run), check=False)
    assert proc.returncode == 2 and "--overwrite" in proc.stderr.splitlines()[-1]
    assert (tiny_run / "model.zip").read_bytes() == before


def test_help_shows_the_defaults() -> None:
    text = run_python("train.py", "--help").stdout
    for fragment in (
        "(default: ['fpgym/PumaPolish-v0'])",
        "PUMA 40000, IRB140 20000",
        "PUMA 10, a 100 Hz policy",
        "IRB140 task 0.5",
        "(default: 1)",
        "(default: ['sac'])",
    ):
        assert fragment in " ".join(text.split()), fragment


def test_warm_up_acts_with_a_zero_residual() -> None:
    """SAC's warm-up samples uniform random actions over the whole range; fpgym's acts near a zero residual."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    from fpgym.learn.rl_training import _zero_warmup

    env = gym.make("Pendulum-v1")
    model = _zero_warmup(SAC)("MlpPolicy", env, learning_starts=100, device="cpu")
    model._last_obs = np.zeros((1, 3), dtype=np.float32)
    warm = np.array([model._sample_action(100)[1] for _ in range(200)])  # normalised to [-1, 1]
    plain = SAC("MlpPolicy", env, learning_starts=100, device="cpu")
    plain._last_obs = model._last_obs
    uniform = np.array([plain._sample_action(100)[1] for _ in range(200)])
    assert np.abs(warm).max() < 0.5 and np.abs(uniform).max() > 0.9


@pytest.mark.slow
def test_learning_table_scores_runs_by_the_protocol(tiny_run: Path, tmp_path: Path) -> None:
    """baselines/learning_table.py: the expert and each method on the protocol's seeds, and the learning curves."""
    png, rows = tmp_path / "curves.png", tmp_path / "rows.json"
    proc = _run(
        "baselines/learning_table.py",
        str(tiny_run),
        "--episodes",
        "1",
        "--workers",
        "1",
        "--png",
        str(png),
        "--json",
        str(rows),
    )
    table = [line for line in proc.stdout.splitlines() if line.startswith("| PumaPolish-v0 |")]
    # the tiny run reads no wrist sensor: its track is puma-sensorless (baselines: the expert and the observer;
    # references: privileged, privileged-observer)
    shown = ["expert", "observer", "privileged (reference)", "privileged-observer (reference)"]
    assert [line.split("|")[2].strip() for line in table] == [
        *shown,
        "**strongest classical (puma-sensorless)**",
        "tiny",
    ]
    assert "| runs | episodes per run |" in proc.stdout
    assert [line.split("|")[3].strip() for line in table] == ["—"] * 5 + ["1"]  # training runs (classical: none)
    assert all(line.split("|")[4].strip() == "1" for line in table)
    strongest = table[4]
    assert (
        "(expert)" in strongest or "(observer)" in strongest
    ) and "(privileged" not in strongest  # per metric, named: a baseline, never a reference
    episodes = json.loads(rows.read_text())
    assert [(r["method"], r["seed"], r["randomize"]) for r in episodes] == [
        *((p, 20_000, "test") for p in ("expert", "observer", "privileged", "privileged-observer")),
        ("tiny", 20_000, "test"),
    ]
    assert episodes[-1]["force_err_rms_n"] == pytest.approx(episodes[0]["force_err_rms_n"], rel=0.05)  # scale 5e-4
    assert png.stat().st_size > 10_000
    curve = [line.split("|")[1:-1] for line in proc.stdout.splitlines() if line.startswith("| tiny | tiny |")]
    assert len(curve) == 1 and curve[0][2].strip() == "2"  # its learning curve: step 0 and the last step
    bad = _run("baselines/learning_table.py", str(tiny_run), "--episodes", "0", check=False)
    assert bad.returncode == 2 and "--episodes" in bad.stderr.splitlines()[-1]
