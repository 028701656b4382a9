"""Rendering (headless, MUJOCO_GL=egl), video recording, Rerun recordings and plots, on every registered id."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import per_id, short_kwargs

import fpgym

SHORT = dict(duration_s=0.2, ramp_s=0.05)  # the PUMA polish env, for the plot tests


def _rerun(*args: str) -> str:
    """What the ``rerun`` CLI (the one :func:`fpgym.wrappers.rerun_recorder.optimize_rrd` runs) prints."""
    from fpgym.wrappers.rerun_recorder import rerun_command

    return subprocess.run(
        [*rerun_command(), *args],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
    ).stdout


def _expert_episode(env: gym.Env) -> None:
    """Runs the env's expert from a seeded reset to the end of the episode."""
    obs, _ = env.reset(seed=0)
    expert = fpgym.make_expert(env)
    while True:
        obs, _, terminated, truncated, _ = env.step(expert(obs))
        if terminated or truncated:
            return


@pytest.mark.parametrize("env_id", per_id())
@pytest.mark.parametrize("camera", ["overview", "closeup"])
def test_headless_frame_shows_the_robot(env_id: str, camera: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array", camera=camera, width=160, height=120, **short_kwargs(env_id))
    obs, _ = env.reset(seed=0)
    expert = fpgym.make_expert(env)
    for _ in range(100):
        obs, *_ = env.step(expert(obs))
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # not blank
    base = env.unwrapped
    option = mujoco.MjvOption()
    option.geomgroup[1] = 0  # the robot's (and pedestal's) visual geoms
    with mujoco.Renderer(base.model, 120, 160) as renderer:
        renderer.update_scene(base.data, camera=camera, scene_option=option)
        empty = renderer.render()
    assert np.abs(frame.astype(int) - empty.astype(int)).mean() > 2.0  # the robot is in the picture
    env.close()


@pytest.mark.parametrize("env_id", per_id(fast=("fpgym/Irb140Polish-v1",)))  # a PUMA video renders 50 frames
def test_record_video(env_id: str, tmp_path: Path) -> None:
    pytest.importorskip("moviepy")
    tiny = dict(max_time_s=0.3) if "Irb140" in env_id else dict(duration_s=0.05, ramp_s=0.01)
    env = gym.make(env_id, render_mode="rgb_array", width=96, height=64, **tiny)
    env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda _: True, disable_logger=True)
    _expert_episode(env)
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


@pytest.mark.parametrize("env_id", per_id())
def test_rerun_recording_is_written_and_reads_back(env_id: str, tmp_path: Path) -> None:
    pytest.importorskip("rerun")
    from fpgym.wrappers import RerunRecorder

    path = tmp_path / "episode.rrd"
    env = RerunRecorder(gym.make(env_id, **short_kwargs(env_id)), path=str(path), every=5)
    _expert_episode(env)
    env.close()
    del env
    out = _rerun("rrd", "print", str(path))
    entities = ["/world/bodies/tool", "/world/workpiece", "/signals/force_n", "/signals/joint_err_deg/j1", "/phase"]
    if "Puma" in env_id:
        entities += ["/world/reference_path", "/world/contact_force", "/motor/current/j1"]
    for entity in entities:
        assert entity in out, entity


def test_episode_plot_is_written(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from fpgym.eval.runner import rollout
    from fpgym.tools.plots import episode_figure

    _, traces = rollout("fpgym/PumaPolish-v0", "expert", 0, SHORT, trace=True)
    path = episode_figure(traces, str(tmp_path / "episode.png"), "test")
    assert Path(path).stat().st_size > 10_000


def test_evaluate_cli_writes_rerun_and_plots(tmp_path: Path) -> None:
    pytest.importorskip("rerun")
    pytest.importorskip("matplotlib")
    script = Path(__file__).resolve().parents[2] / "baselines" / "evaluate.py"
    rrd, plots = tmp_path / "eval.rrd", tmp_path / "plots"
    subprocess.run(
        [
            sys.executable,
            str(script),
            "--policy",
            "expert",
            "--rerun",
            str(rrd),
            "--plots",
            str(plots),
            "--set",
            "duration_s=0.2",
            "ramp_s=0.05",
        ],
        check=True,
        capture_output=True,
    )
    assert rrd.stat().st_size > 10_000 and len(list(plots.glob("*.png"))) == 1


def _chunks(path: Path) -> int:
    stats = _rerun("rrd", "stats", str(path)).splitlines()
    line = next(line for line in stats if line.strip().startswith("num_chunks ="))
    return int("".join(ch for ch in line.split("=")[1] if ch.isdigit()))  # "2 505": digit groups separated


def test_rerun_recordings_are_compacted_on_close(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The recorder's file is optimised when it is closed: far fewer chunks than it was written with.

    How many chunks the SDK writes depends on its flush timer (a fast machine logs a short episode in one tick), so
    the SDK is told to write one chunk per logged row, as a long recording written over many ticks does.
    """
    pytest.importorskip("rerun")
    monkeypatch.setenv("RERUN_FLUSH_NUM_ROWS", "1")
    from fpgym.wrappers import RerunRecorder

    def record(path: Path, compact: bool) -> int:
        env = RerunRecorder(gym.make("fpgym/PumaPolish-v0", **SHORT), path=str(path), every=5)
        _expert_episode(env)
        if not compact:
            env._owns_file = False  # as written, for the comparison
            env.recording.disconnect()
        env.close()
        return _chunks(path)

    raw, compacted = record(tmp_path / "raw.rrd", False), record(tmp_path / "compact.rrd", True)
    assert raw > 1000 and compacted < 0.1 * raw, (compacted, raw)


def test_the_drawn_path_is_simplified_within_its_tolerance() -> None:
    """The path overlay keeps the fewest points whose polyline stays within 0.2 mm of every sampled point (a line:
    its two ends), so a frame renders a few capsules instead of 199, and the picture does not change."""
    from fpgym.plant.overlay import simplify_polyline

    line = np.linspace([0.0, 0.0, 0.3], [0.0, 0.4, 0.3], 200)
    assert np.array_equal(simplify_polyline(line), line[[0, -1]])
    theta = np.linspace(0.0, 2 * np.pi, 200)
    circle = np.stack([0.5 + 0.1 * np.cos(theta), 0.1 * np.sin(theta), np.full(200, 0.3)], axis=1)
    kept = simplify_polyline(circle, 2e-4)
    assert 10 < len(kept) < 200 and np.array_equal(kept[0], circle[0]) and np.array_equal(kept[-1], circle[-1])

    def distance_to_polyline(p: np.ndarray) -> float:
        a, b = kept[:-1], kept[1:]
        t = np.clip(np.einsum("ij,ij->i", p - a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0.0, 1.0)
        return float(np.min(np.linalg.norm(a + t[:, None] * (b - a) - p, axis=1)))

    assert max(distance_to_polyline(p) for p in circle) <= 2e-4
    assert len(simplify_polyline(circle, 1e-6)) > len(kept)  # a tighter tolerance keeps more: the bound binds
    frames = []
    for full in (False, True):
        env = gym.make("fpgym/PumaCurved-v0", render_mode="rgb_array", width=160, height=120, camera="closeup")
        env.reset(seed=0)
        if full:
            env.unwrapped._drawn_path = env.unwrapped.path_points
        frames.append(env.render().astype(int))
        env.close()
    assert len(simplify_polyline(env.unwrapped.path_points)) < 20
    assert np.abs(frames[0] - frames[1]).mean() < 0.1  # the same picture
