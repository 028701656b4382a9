"""baselines/reproduce_filaretov2013.py runs, prints its table beside the paper's figures, writes the plots."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import load_script

SCRIPT = "baselines/reproduce_filaretov2013.py"


def test_reproduction_script(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("matplotlib")
    module = load_script(SCRIPT)
    assert module.main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "paper [FZ]" in out and "| ours |" in out and "| paper |" in out
    rows = {r["variant"]: r for r in json.loads((tmp_path / "results.json").read_text())["rows"]}
    assert rows["ours"]["e1_max_m"] <= 3.2e-4 and rows["ours"]["e2_max_m"] <= 2.1e-4
    for name in ("fig11_desired_joint_angles", "fig12_desired_external_torques", "fig13_joint_errors",
                 "fig14_torque_errors", "fig15_e1_e2_e3"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000


def test_scorecard_equals_the_reproduction_figures() -> None:
    """The PUMA polish expert's scorecard (evaluate.py's numbers) is what the reproduction script reports."""
    from fpgym.evaluation import rollout

    module = load_script(SCRIPT)
    card, _ = rollout("fpgym/PumaPolish-v0", "expert", 0)
    free, _ = rollout("fpgym/PumaPolish-v0", "expert", 0, {"contact": False})
    row = next(r for r in module.run({})[0] if r["variant"] == "ours")
    assert row["e1_max_m"] == card["pos_err_max_m"] and row["e3_rms_n"] == card["force_err_rms_n"]
    assert row["e3_max_n"] == card["force_err_max_n"] and row["torque_err_max_nm"] == card["torque_err_max_nm"]
    assert row["e2_max_m"] == free["pos_err_free_max_m"]
