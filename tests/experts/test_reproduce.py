"""baselines/reproduce_filaretov2013.py runs, prints its table beside the paper's figures, writes the plots."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import load_script

SCRIPT = "baselines/reproduce_filaretov2013.py"


@pytest.mark.slow
def test_reproduction_script(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("matplotlib")
    module = load_script(SCRIPT)
    assert module.main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "paper [FZ]" in out and "| default | ours |" in out and "| as published | paper |" in out
    rows = {(r["plant"], r["variant"]): r for r in json.loads((tmp_path / "results.json").read_text())["rows"]}
    assert len(rows) == 9
    ours = rows["default", "ours"]
    assert ours["e1_max_m"] <= 3.2e-4 and ours["e2_max_m"] <= 2.1e-4
    # the decomposition (README, "The expert"): the drives' friction the model does not match is most of e3 ...
    published, frictionless = rows["as published", "ours"], rows["as published, ζ = 0", "ours"]
    assert published["e3_rms_n"] < 0.2 * ours["e3_rms_n"]  # measured 1.01 → 0.105 N
    # ... the surface's stick and reversal at the stroke ends sets the peak ...
    assert published["e3_max_sliding_n"] < 0.4 * published["e3_max_n"]  # 0.265 vs 0.937 N
    assert frictionless["e3_max_n"] < 0.4 * published["e3_max_n"] and frictionless["e3_rms_n"] < published["e3_rms_n"]
    # ... and what is left is above the paper's 0.07 N at 1 kHz (0.28 N), the torque error below its 0.0135 N·m
    # on the motor side (0.0018)
    assert 0.07 < frictionless["e3_max_n"] < 0.4 and frictionless["torque_err_max_nm"] / 100 < 0.0135
    for name in (
        "fig11_desired_joint_angles",
        "fig12_desired_external_torques",
        "fig13_joint_errors",
        "fig14_torque_errors",
        "fig15_e1_e2_e3",
    ):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000


@pytest.mark.slow
def test_scorecard_equals_the_reproduction_figures() -> None:
    """The PUMA polish expert's scorecard (evaluate.py's numbers) is what the reproduction script reports."""
    from fpgym.eval.runner import rollout

    module = load_script(SCRIPT)
    card, _ = rollout("fpgym/PumaPolish-v0", "expert", 0)
    free, _ = rollout("fpgym/PumaPolish-v0", "expert", 0, {"contact": False})
    row = next(r for r in module.run({}, plants=("default",))[0] if r["variant"] == "ours")
    assert row["e1_max_m"] == card["pos_err_max_m"] and row["e3_rms_n"] == card["force_err_rms_n"]
    assert row["e3_max_n"] == card["force_err_max_n"] and row["torque_err_max_nm"] == card["torque_err_max_nm"]
    assert row["e2_max_m"] == free["pos_err_free_max_m"]
