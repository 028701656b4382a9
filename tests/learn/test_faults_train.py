"""Training sweeps that survive faults (issue 27, its training half): a run that fails is named in one line (exit 1)
without discarding the others, whose folders are whole and listed in sweep.json / sweep.md; a retried run continues
from its last checkpoint (its recorded start step is the checkpoint's, not 0); a stuck run is cancelled at its
timeout; an impossible CPU request ends in one line (exit 2) before anything is made; ``--resume`` skips the
complete runs and continues the rest; nothing temporary is left but a failed run's checkpoint, kept on purpose —
on the local backend and on a local ``ray.init(num_cpus=2)``.

Faults come from ``tests/faults.py`` through the job hook (:mod:`fpgym.eval.job_hook`), which a training run
fires after each checkpoint it writes (``seed=<its training seed>:...``)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pytest
from conftest import load_script

pytest.importorskip("stable_baselines3")

from faults import hook  # noqa: E402

from fpgym.eval.job_hook import HOOK_ENV  # noqa: E402

pytestmark = pytest.mark.timeout(150)  # every test bounded; the ones that train have their own

ENV = "fpgym/Irb140Polish-v0"
TINY = [
    "--sweep",
    "--env",
    ENV,
    "--set",
    "max_time_s=0.5",
    "--timesteps",
    "200",
    "--checkpoint-freq",
    "100",
    "--learning-starts",
    "150",
    "--batch-size",
    "16",
    "--net-arch",
    "16",
    "--eval-episodes",
    "1",
    "--eval-freq",
    "100000",
    "--no-progress-bar",
]
"""Two checkpoints per run (steps 100 and 200), gradient steps after step 150 (so the replay buffer matters)."""


def _name(seed: int) -> str:
    return f"Irb140Polish-v0_sac_seed{seed}"


def _main(capsys, *args: str) -> tuple[int, list[str]]:
    """train.py's main in this process: (exit status, its own lines on stderr: ``train.py: ...`` and argparse's
    ``<prog>: error: ...``; not Ray's log lines)."""
    capsys.readouterr()
    try:
        code = load_script("train.py").main(list(args))
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err.splitlines()
    return code, [line for line in err if line.startswith("train.py:") or line.startswith(f"{Path(sys.argv[0]).name}:")]


def _start_step(folder: Path) -> int:
    return json.loads((folder / "scorecards.json").read_text())["start_step"]


def _assert_whole(folder: Path) -> None:
    """A complete run folder: the loader's checks pass, the checkpoints for users are there, no resumable state."""
    from fpgym.policies.saved_run import load_run

    load_run(str(folder))
    assert sorted(p.name for p in (folder / "checkpoints").iterdir()) == ["model_100_steps.zip", "model_200_steps.zip"]


def _on_disk(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir())


# --- the local backend (this process) ------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.timeout(150)
def test_local_failure_keeps_the_others_and_resume_continues_it(tmp_path: Path, monkeypatch, capsys) -> None:
    out = tmp_path / "sweep"
    args = [*TINY, "--backend", "local", "--seed", "0", "1", "--out", str(out)]
    monkeypatch.setenv(HOOK_ENV, hook("seed=0:raise"))  # after its first checkpoint, every time
    code, lines = _main(capsys, *args)
    assert code == 1 and len(lines) == 1
    (line,) = lines
    assert line.startswith(
        f"train.py: 1 of 2 runs failed: {ENV} · sac · seed 0 · scale 0.5 · policy_period 1 · "
        "randomize train: RuntimeError: injected fault"
    ), line
    assert f"its checkpoint at step 100 is kept in {out / _name(0)}.partial" in line
    assert f"the 1 finished runs are in {out} (sweep.json, sweep.md); --resume runs only the rest" in line
    assert _on_disk(out) == [f"{_name(0)}.partial", _name(1), "sweep.json", "sweep.md"]  # no lock, no token
    _assert_whole(out / _name(1))
    sweep = json.loads((out / "sweep.json").read_text())
    assert [run["config"]["seed"] for run in sweep["runs"]] == [1]
    assert [(f["kind"], f["checkpoint_step"]) for f in sweep["failed"]] == [("error", 100)]
    assert "seed 0" in (out / "sweep.md").read_text() and _name(1) in (out / "sweep.md").read_text()
    finished = (out / _name(1) / "model.zip").read_bytes()

    monkeypatch.delenv(HOOK_ENV)
    code, lines = _main(capsys, *args)  # without --resume a finished run is refused, as before
    assert code == 2 and "holds a run already" in lines[-1] and "--resume" in lines[-1]
    monkeypatch.setenv(HOOK_ENV, hook("seed=1:raise"))  # seed 1 is complete: it must not run again
    code, lines = _main(capsys, *args, "--resume")
    assert code == 0 and lines == []
    assert _start_step(out / _name(0)) == 100  # continued from the kept checkpoint
    assert (out / _name(1) / "model.zip").read_bytes() == finished
    _assert_whole(out / _name(0))
    assert _on_disk(out) == [_name(0), _name(1), "sweep.json", "sweep.md"]
    assert [run["config"]["seed"] for run in json.loads((out / "sweep.json").read_text())["runs"]] == [0, 1]


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_local_exception_retried_only_when_asked_from_its_checkpoint(tmp_path: Path, monkeypatch, capsys) -> None:
    marker = tmp_path / "marker"
    monkeypatch.setenv(HOOK_ENV, hook(f"seed=1:raise-once:{marker}"))
    out = tmp_path / "sweep"
    code, lines = _main(capsys, *TINY, "--backend", "local", "--seed", "1", "--out", str(out))
    assert code == 1 and "seed 1 · scale 0.5 · policy_period 1 · randomize train: RuntimeError" in lines[-1]
    marker.unlink()
    code, _ = _main(capsys, *TINY, "--backend", "local", "--seed", "1", "--retry-exceptions", "--out", str(out))
    assert code == 0 and marker.exists()  # it did raise once, and was rerun
    assert _start_step(out / _name(1)) == 100
    _assert_whole(out / _name(1))
    assert _on_disk(out) == [_name(1), "sweep.json", "sweep.md"]


def test_a_resumed_run_ignores_a_checkpoint_that_is_not_whole_or_of_other_settings(tmp_path: Path) -> None:
    from fpgym.learn.rl_training import STATE_FILE, TrainConfig, latest_checkpoint

    cfg = TrainConfig(env=ENV, timesteps=200, out=str(tmp_path / "run"))
    state = tmp_path / "run.partial" / "checkpoints" / "state_100"
    state.mkdir(parents=True)
    for name in ("model.zip", "vecnormalize.pkl"):
        (state / name).write_bytes(name.encode())
    from fpgym.learn.rl_training import comparable_config
    from fpgym.policies.saved_run import sha256

    record = {
        "step": 100,
        "config": comparable_config(cfg),
        "curve": {},
        "files": {name: sha256(name.encode()) for name in ("model.zip", "vecnormalize.pkl")},
    }
    (state / STATE_FILE).write_text(json.dumps(record))
    staging = str(tmp_path / "run.partial")
    assert latest_checkpoint(staging, cfg)[0] == str(state)
    assert latest_checkpoint(staging, TrainConfig(env=ENV, timesteps=200, seed=1, out=cfg.out)) is None
    assert latest_checkpoint(staging, TrainConfig(env=ENV, timesteps=50, out=cfg.out)) is None  # past its end
    (state / "model.zip").write_bytes(b"cut")
    assert latest_checkpoint(staging, cfg) is None


@pytest.mark.slow
@pytest.mark.timeout(90)
def test_a_task_away_from_the_drivers_folder_trains_in_scratch_and_ships_its_files(tmp_path: Path, monkeypatch) -> None:
    """A Ray task whose worker does not find the driver's token in the staging folder (another node, no shared
    filesystem) trains in a scratch folder named after the token, returns the run's files and removes it."""
    import tempfile
    from dataclasses import asdict

    from fpgym.learn.rl_training import TrainConfig
    from fpgym.learn.sweep import _train_task

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "node-tmp"))
    (tmp_path / "node-tmp").mkdir()
    staging = tmp_path / "run.partial"
    staging.mkdir()  # the driver's, seen without its token
    cfg = TrainConfig(
        env=ENV,
        env_kwargs={"max_time_s": 0.5},
        timesteps=100,
        checkpoint_freq=50,
        eval_episodes=1,
        eval_freq=100_000,
        net_arch=(16,),
        out=str(tmp_path / "run"),
    )
    result = _train_task(asdict(cfg), str(staging), "token123")
    assert {"run.json", "policy.pt", "model.zip", "checkpoints/model_100_steps.zip"} <= set(result["files"])
    assert not any(name.startswith("checkpoints/state_") for name in result["files"])
    assert result["summary"]["start_step"] == 0
    assert [name for name in _on_disk(tmp_path / "node-tmp") if name.startswith("fpgym-run-")] == []  # (torch's own
    assert _on_disk(staging) == []  # caches may be there)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--backend", "local", "--timeout", "10"], "--timeout needs --sweep on the ray backend"),
        (["--timeout", "0"], "--timeout must be > 0"),
        (["--retries", "-1"], "--retries must be >= 0"),
    ],
)
def test_bad_fault_arguments_are_one_line_errors(args: list[str], message: str, tmp_path: Path, capsys) -> None:
    code, lines = _main(capsys, *TINY, *args, "--out", str(tmp_path / "never"))
    assert code == 2 and message in lines[-1]
    assert _on_disk(tmp_path) == []


def test_the_default_timeout_grows_with_the_run() -> None:
    from fpgym.learn.rl_training import TrainConfig
    from fpgym.learn.sweep import default_timeout

    assert default_timeout(TrainConfig(env=ENV, timesteps=200, eval_episodes=1)) == 120 + 20 + 180
    assert default_timeout(TrainConfig(env=ENV, timesteps=60_000, eval_episodes=5)) == 120 + 6000 + 900


# --- Ray -----------------------------------------------------------------------------------------------------------


@pytest.mark.timeout(150)
def test_ray_killed_worker_is_retried_from_its_checkpoint(local_ray, tmp_path: Path, monkeypatch, capsys) -> None:
    marker = tmp_path / "marker"
    monkeypatch.setenv(HOOK_ENV, hook(f"seed=1:kill:{marker};seed=0:raise"))  # seed 1's worker dies once; seed 0 raises
    out = tmp_path / "sweep"
    code, lines = _main(capsys, *TINY, "--seed", "0", "1", "--out", str(out))
    assert code == 1 and marker.exists()
    (line,) = lines
    assert line.startswith(f"train.py: 1 of 2 runs failed: {ENV} · sac · seed 0 · ") and "Traceback" not in line
    assert "RuntimeError: injected fault" in line and "at step 100 is kept" in line
    assert _start_step(out / _name(1)) == 100  # the retry continued from the checkpoint of the killed attempt
    _assert_whole(out / _name(1))
    assert _on_disk(out) == [f"{_name(0)}.partial", _name(1), "sweep.json", "sweep.md"]

    monkeypatch.delenv(HOOK_ENV)
    code, lines = _main(capsys, *TINY, "--seed", "0", "1", "--out", str(out), "--resume")
    assert code == 0 and lines == []
    assert _start_step(out / _name(0)) == 100
    _assert_whole(out / _name(0))
    assert _on_disk(out) == [_name(0), _name(1), "sweep.json", "sweep.md"]
    assert len(json.loads((out / "sweep.json").read_text())["runs"]) == 2


@pytest.mark.timeout(120)
def test_ray_cancels_a_frozen_run_at_its_timeout(local_ray, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv(HOOK_ENV, hook("seed=0:stop"))  # its worker SIGSTOPs itself after the first checkpoint
    out = tmp_path / "sweep"
    start = time.monotonic()
    code, lines = _main(capsys, *TINY, "--seed", "0", "--timeout", "20", "--out", str(out))
    assert code == 1 and time.monotonic() - start < 60
    (line,) = lines
    assert f"{ENV} · sac · seed 0 · scale 0.5 · policy_period 1 · randomize train: timed out after 20 s" in line
    kept = [name for name in _on_disk(out) if name.endswith(".partial")]
    assert _on_disk(out) == [*kept, "sweep.json", "sweep.md"]  # a checkpoint, if it got one, and nothing else
    assert ("kept in" in line) == bool(kept)
    assert json.loads((out / "sweep.json").read_text())["failed"][0]["kind"] == "timeout"


def test_ray_impossible_resources_exit_2(local_ray, tmp_path: Path, capsys) -> None:
    out = tmp_path / "sweep"
    code, lines = _main(capsys, *TINY, "--seed", "0", "--n-envs", "3", "--out", str(out))
    assert code == 2
    assert lines == [
        "train.py: error: a task asks for 3 CPUs but the Ray cluster has 2 in all: it would never "
        "start (ask for fewer CPUs per task, or use a bigger cluster)"
    ]
    assert _on_disk(tmp_path) == []  # no folder, no lock, no staging
