"""The benchmark suite runs and reports consistent figures (a smoke test: speed is never asserted here)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fpgym.tools import speed


@pytest.mark.slow
def test_bench_suite_reports_every_figure(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    md = tmp_path / "bench.md"
    assert (
        speed.main(
            [
                "--env",
                "fpgym/Irb140Polish-v0",
                "--repeats",
                "1",
                "--episodes",
                "2",
                "--physics-steps",
                "1000",
                "--training",
                "fpgym/Irb140Polish-v0",
                "--training-steps",
                "150",
                "--json",
                str(out),
                "--markdown",
                str(md),
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    (r,) = data["results"]
    assert r["env"] == "fpgym/Irb140Polish-v0" and r["substeps"] == 60 and r["env_steps"] * 60 >= 1000
    for key in (
        "raw_physics_steps_per_s",
        "zero_env_steps_per_s",
        "expert_env_steps_per_s",
        "rtf_physics_on_expert_trajectory",
        "residual_env_steps_per_s",
        "expert_us_per_step",
        "rss_peak_mb",
    ):
        assert r[key] > 0, key
    assert r["ratio_zero_vs_raw"] == r["zero_env_steps_per_s"] * 60 / r["raw_physics_steps_per_s"]
    assert r["rtf_expert"] == pytest.approx(r["expert_env_steps_per_s"] * r["control_dt_s"], rel=1e-12)
    assert r["rss_peak_mb"] >= r["rss_imports_mb"] > 0
    assert r["workers"]["speedup_2_vs_1"] == r["workers"]["episodes_per_s_2"] / r["workers"]["episodes_per_s_1"]
    assert data["machine"]["usable_cpus"] >= 1
    split = r["split_us"]
    assert set(split) == {"physics", "env", "expert", "wrapper"} and split["physics"] > 0 and split["expert"] > 0
    loop_us = 1e6 / r["expert_env_steps_per_s"]
    assert split["physics"] + split["env"] + split["expert"] == pytest.approx(loop_us, rel=1e-9)
    table = md.read_text()
    assert "| Irb140Polish-v0 | 0.5 ms / 30 ms |" in table and "Machine:" in table
    assert "Per control step, with the expert in the loop" in table
    (t,) = data["training"]
    assert t["train_policy_steps_per_s"] > 0 and t["env_policy_steps_per_s"] > 0 and "residual SAC training" in table


@pytest.mark.slow
def test_side_by_side_row_with_a_peer_interpreter(tmp_path: Path) -> None:
    """``--peer-python`` runs fpgym/tools/peer_robosuite.py with another interpreter and reports the two real-time
    factors side by side (here a stand-in peer that prints what robosuite's script prints)."""
    peer = tmp_path / "peer-python"
    line = json.dumps(
        {
            "env": "stand-in Wipe",
            "rtf": 2.5,
            "steps": 200,
            "control_hz": 20.0,
            "timestep_s": 0.002,
            "robosuite": "1.5.2",
            "mujoco": "3.3.0",
        }
    )
    peer.write_text(f"#!/bin/sh\necho '{line}'\n")
    peer.chmod(0o755)
    out = tmp_path / "bench.json"
    assert (
        speed.main(
            [
                "--env",
                "fpgym/Irb140Polish-v0",
                "--repeats",
                "1",
                "--episodes",
                "0",
                "--physics-steps",
                "600",
                "--training",
                "--peer-python",
                str(peer),
                "--peer-rounds",
                "1",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    side = json.loads(out.read_text())["side_by_side"]
    assert side["env"] == "fpgym/PumaPolish-v0" and side["peer_rtf"] == 2.5 and side["rtf"] > 0
    assert side["ratio"] == pytest.approx(side["rtf"] / 2.5)


def test_a_failing_peer_is_reported(tmp_path: Path) -> None:
    peer = tmp_path / "peer-python"
    peer.write_text("#!/bin/sh\necho 'No module named robosuite' >&2\nexit 1\n")
    peer.chmod(0o755)
    with pytest.raises(RuntimeError, match="robosuite"):
        speed.side_by_side(str(peer), rounds=1)


def test_set_for_names_an_interface_or_a_measured_id() -> None:
    with pytest.raises(SystemExit):
        speed.main(["--env", "fpgym/Irb140Polish-v0", "--set", "timestep=0.001", "--set-for", "fpgym/PumaPolish-v0"])
    with pytest.raises(SystemExit):
        speed.main(["--env", "fpgym/Irb140Polish-v0", "--set", "timestep=0.001", "--set-for", "arm"])


@pytest.mark.slow
def test_a_saved_models_episode_is_timed_against_the_experts(tiny_run, capsys) -> None:
    """``--model RUN``: the saved policy's evaluation episode beside the expert's on the run's env (the ratio the
    issue's 1.5x target is read from; a smoke test, the speed itself is never asserted)."""
    pytest.importorskip("stable_baselines3")
    m = speed.model_vs_expert(str(tiny_run), repeats=1)
    assert m["env"] == "fpgym/PumaPolish-v0" and m["model_episode_s"] > 0 and m["expert_episode_s"] > 0
    assert m["ratio"] == m["model_episode_s"] / m["expert_episode_s"]
