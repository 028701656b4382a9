"""baselines/reproduce_irb140_thesis.py runs both experiments and writes its figures."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import load_script

SCRIPT = "baselines/reproduce_irb140_thesis.py"


@pytest.mark.slow
def test_irb140_reproduction_script(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("matplotlib")
    module = load_script(SCRIPT)
    assert module.main(["--seeds", "1", "--ablation-seeds", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "moment experiment" in out and "FORCE_STAB" in out
    results = json.loads((tmp_path / "results.json").read_text())
    force = results["force_experiment"][0]
    assert force["task_force_err_rms_n"] <= 0.3 and [s for _, s in force["timeline"]][-1] == "STOP"
    on, off = results["moment_experiment"]
    assert on["success"] and on["moment_max_nm"] < off["moment_max_nm"]
    assert results["moment_ablation"]["on"] == {"inserted": 2, "crossed": 2, "seeds": 2}
    for name in ("fig4_force_experiment", "fig6_moment_experiment"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
