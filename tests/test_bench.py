"""The benchmark suite runs and reports consistent figures (a smoke test: speed is never asserted here)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fpgym import bench


def test_bench_suite_reports_every_figure(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    md = tmp_path / "bench.md"
    assert bench.main(["--env", "fpgym/Irb140Polish-v0", "--repeats", "1", "--episodes", "2",
                       "--physics-steps", "1000", "--training", "fpgym/Irb140Polish-v0", "--training-steps", "150",
                       "--json", str(out), "--markdown", str(md)]) == 0
    data = json.loads(out.read_text())
    (r,) = data["results"]
    assert r["env"] == "fpgym/Irb140Polish-v0" and r["substeps"] == 60 and r["env_steps"] * 60 >= 1000
    for key in ("raw_physics_steps_per_s", "zero_env_steps_per_s", "expert_env_steps_per_s", "rtf_physics_on_expert_trajectory",
                "residual_env_steps_per_s", "expert_us_per_step", "rss_peak_mb"):
        assert r[key] > 0, key
    assert r["ratio_zero_vs_raw"] == r["zero_env_steps_per_s"] * 60 / r["raw_physics_steps_per_s"]
    assert r["rtf_expert"] == pytest.approx(r["expert_env_steps_per_s"] * r["control_dt_s"], rel=1e-12)
    assert r["rss_peak_mb"] >= r["rss_imports_mb"] > 0
    assert r["workers"]["speedup_2_vs_1"] == r["workers"]["episodes_per_s_2"] / r["workers"]["episodes_per_s_1"]
    assert data["machine"]["usable_cpus"] >= 1
    table = md.read_text()
    assert "| Irb140Polish-v0 | 0.5 ms / 30 ms |" in table and "Machine:" in table
    (t,) = data["training"]
    assert t["train_policy_steps_per_s"] > 0 and t["env_policy_steps_per_s"] > 0 and "residual SAC training" in table
