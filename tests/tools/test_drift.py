"""The engine guard (issue 35): the pins name the MuJoCo they were written with and a mismatch fails saying what to
do (fpgym.tools.pins.engine_problem); the drift tool (fpgym.tools.drift) reports which pinned figures and grid
episodes a candidate environment moves."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from conftest import REPO

from fpgym.tools import drift, pins

PIN_FILE = Path(__file__).resolve().parents[1] / "pins" / "expert_scorecards.json"
IRB = "fpgym/Irb140Polish-v0"


@pytest.fixture(scope="module")
def pinned() -> dict:
    return pins.read_pins(PIN_FILE)


def test_this_environment_runs_the_engine_the_pins_were_written_with(pinned: dict) -> None:
    """pyproject.toml allows only the MuJoCo minor version the pins hold for; this checks it did its job."""
    assert pins.engine_problem(pinned) is None, pins.engine_problem(pinned)


def test_another_engine_minor_fails_naming_both_versions_and_what_to_do(pinned: dict) -> None:
    written = pinned["platform"]["mujoco"]
    major, minor = (int(x) for x in written.split(".")[:2])
    newer = {**pinned["platform"], "mujoco": f"{major}.{minor + 1}.0"}
    problem = pins.engine_problem(pinned, newer)
    assert problem is not None and "\n" not in problem
    assert f"runs MuJoCo {major}.{minor + 1}.0" in problem and f"written with MuJoCo {written}" in problem
    assert f'pip install "mujoco>={major}.{minor},<{major}.{minor + 1}"' in problem
    assert f"python -m fpgym.tools.drift --with mujoco=={major}.{minor + 1}.0" in problem
    assert 'docs/versioning.md, "Engine versions"' in problem
    patch = {**pinned["platform"], "mujoco": f"{major}.{minor}.9"}  # a patch release: compared loosely, no failure
    assert pins.engine_problem(pinned, patch) is None and not pins.same_platform(pinned, patch)


def test_a_moved_figure_on_another_engine_names_the_engine_first(pinned: dict) -> None:
    case = copy.deepcopy(pinned["pins"][IRB]["cases"][0])
    case["figures"]["force_err_rms_n"] *= 1.01
    newer = {**pinned["platform"], "mujoco": "99.0.0"}
    (problem,) = pins.check_id(IRB, pinned, [case], platform=newer)
    assert "runs MuJoCo 99.0.0" in problem and "force_err_rms_n" in problem and "bumps its version" in problem
    assert "mujoco 99.0.0" in problem  # the measuring platform, not this process's
    assert pins.check_id(IRB, pinned, [pinned["pins"][IRB]["cases"][0]], platform=newer) == []


def test_the_pin_script_fails_on_another_engine(pinned: dict, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    other = {**pinned, "platform": {**pinned["platform"], "mujoco": "0.1.0"}, "pins": {IRB: pinned["pins"][IRB]}}
    file = tmp_path / "pins.json"
    file.write_text(json.dumps(other))
    assert pins.main(["--file", str(file), "--env", IRB]) == 1
    assert "written with MuJoCo 0.1.0" in capsys.readouterr().err


def test_candidate_requirements_lift_and_replace() -> None:
    deps = ["gymnasium>=1.0", "mujoco>=4.1,<4.2", "pin>=4.1,<4.2", "tomli>=2; python_version<'3.11'"]
    assert drift.candidate_requirements(deps) == deps
    assert drift.candidate_requirements(deps, lift=["mujoco"]) == [
        "gymnasium>=1.0",
        "mujoco",
        "pin>=4.1,<4.2",
        "tomli>=2; python_version<'3.11'",
    ]
    assert drift.candidate_requirements(deps, extra=["mujoco==4.2.0"]) == [
        "gymnasium>=1.0",
        "pin>=4.1,<4.2",
        "tomli>=2; python_version<'3.11'",
        "mujoco==4.2.0",
    ]
    assert drift.candidate_requirements(deps, lift=["tomli"])[-1] == "tomli; python_version<'3.11'"
    assert "mujoco>=4.1,<4.2" in drift.project_dependencies(REPO)  # the checkout's own constraint
    with pytest.raises(ValueError, match="run the drift check from the repository's root"):
        drift.project_dependencies(REPO / "tests")


def _measurement(pinned: dict, mujoco: str, rms: float, grid: dict) -> dict:
    return {
        "format": drift.FORMAT,
        "platform": {**pinned["platform"], "mujoco": mujoco},
        "pins": {
            IRB: [
                {
                    **pinned["pins"][IRB]["cases"][0],
                    "figures": {**pinned["pins"][IRB]["cases"][0]["figures"], "force_err_rms_n": rms},
                }
            ]
        },
        "grid": grid,
    }


def test_the_report_names_what_moved_and_only_that(pinned: dict) -> None:
    rms = pinned["pins"][IRB]["cases"][0]["figures"]["force_err_rms_n"]
    episode = {"force_err_rms_n": 0.5, "pos_err_max_m": 1e-5, "success": True, "return": -3.0}
    grid = {f"{IRB}|test|expert|{seed}": dict(episode) for seed in range(2)}
    here = _measurement(pinned, pinned["platform"]["mujoco"], rms, grid)
    text, moved = drift.report(here, copy.deepcopy(here), pinned)
    assert not moved and f"- {IRB}: as pinned" in text and "| 2/2 |" in text and "+0.0%" in text
    worse = {**episode, "force_err_rms_n": 0.6, "success": False}
    there = _measurement(pinned, "99.0.0", rms * 1.06, {**grid, f"{IRB}|test|expert|1": worse})
    text, moved = drift.report(here, there, pinned)
    assert moved
    assert f"- {IRB}: MOVED (force_err_rms_n" in text and "the candidate runs MuJoCo 99.0.0" in text
    (row,) = [line for line in text.splitlines() if line.startswith(f"| {IRB} | test | expert")]
    assert row == f"| {IRB} | test | expert | 1/2 | 0.5 | 0.55 | +10.0% | 1 | 0.5 |"


def test_the_measure_and_report_commands(pinned: dict, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """``measure`` writes what ``report`` reads; a file that is not a measurement is refused in one line."""
    out = tmp_path / "here.json"
    assert (
        drift.main(
            [
                "measure",
                "--out",
                str(out),
                "--env",
                IRB,
                "--levels",
                "none",
                "--policies",
                "expert",
                "--seeds",
                "1",
                "--workers",
                "1",
            ]
        )
        == 0
    )
    data = drift.read(out)
    assert list(data["grid"]) == [f"{IRB}|none|expert|0"] and list(data["pins"]) == [IRB]
    capsys.readouterr()
    assert drift.main(["report", str(out), str(out)]) == 0  # this environment against itself: nothing moved
    text = capsys.readouterr().out
    assert f"- {IRB}: as pinned" in text and f"| {IRB} | none | expert | 1/1 |" in text
    (tmp_path / "bad.json").write_text("[]")
    assert drift.main(["report", str(out), str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a drift measurement" in err
