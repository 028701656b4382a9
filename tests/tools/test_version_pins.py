"""Every id's expert scorecard is pinned per id and version (fpgym.tools.pins, tests/pins/expert_scorecards.json):
a change to a pinned figure fails until the id's version is bumped or the pin is re-pinned and justified
(docs/versioning.md)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import gymnasium as gym
import pytest

import fpgym
from fpgym.tools import pins

IRB = "fpgym/Irb140Polish-v0"


PIN_FILE = Path(__file__).resolve().parents[1] / "pins" / "expert_scorecards.json"
"""This checkout's pins (fpgym itself may be installed into site-packages, away from the tests)."""


@pytest.fixture(scope="module")
def pinned() -> dict:
    assert PIN_FILE.is_file(), f"{PIN_FILE} is missing"
    return pins.read_pins(PIN_FILE)


@pytest.mark.parametrize("env_id", fpgym.registered_ids())
def test_the_experts_scorecard_is_the_pinned_one(pinned: dict, env_id: str) -> None:
    problems = pins.check_id(env_id, pinned)
    assert not problems, "\n".join(problems)


def test_every_registered_id_has_a_pin_and_every_pin_an_id(pinned: dict) -> None:
    ids = fpgym.registered_ids()
    assert sorted(pinned["pins"]) == sorted(ids), (
        "run `python -m fpgym.tools.pins --write`: pins for "
        f"{sorted(set(ids) - set(pinned['pins']))} are missing, "
        f"{sorted(set(pinned['pins']) - set(ids))} are stale"
    )
    for env_id in ids:
        cases = [(c["seed"], c["level"]) for c in pinned["pins"][env_id]["cases"]]
        assert cases == list(pins.cases(env_id))
        for case in pinned["pins"][env_id]["cases"]:
            assert {"return", "success", "steps", "pos_err_max_m"} <= set(case["figures"])


def test_an_id_without_a_pin_fails_naming_the_command(pinned: dict) -> None:
    problems = pins.check_id(IRB, {"pins": {k: v for k, v in pinned["pins"].items() if k != IRB}}, measured=[])
    assert problems == [f"{IRB} has no pinned expert scorecard: pin it with `python -m fpgym.tools.pins --write`"]


def test_a_moved_figure_fails_saying_how_to_bump_or_repin(pinned: dict) -> None:
    measured = copy.deepcopy(pinned["pins"]["fpgym/PumaInsert-v0"]["cases"])
    measured[0]["figures"]["force_err_rms_n"] *= 1 + 1e-7
    measured[0]["figures"]["success"] = not measured[0]["figures"]["success"]
    (problem,) = pins.check_id("fpgym/PumaInsert-v0", pinned, measured)
    assert "force_err_rms_n" in problem and "success" in problem and "\n" not in problem
    assert 'rename envs/PumaInsert-v0.toml to envs/PumaInsert-v1.toml with id = "fpgym/PumaInsert-v1"' in problem
    assert "`python -m fpgym.tools.pins --repin fpgym/PumaInsert-v0` and justify that in CHANGELOG.md" in problem
    assert f"Pinned on {pinned['platform']['machine']} with mujoco {pinned['platform']['mujoco']}" in problem


def test_the_tolerance_passes_rounding_and_nothing_more() -> None:
    base = {"a": 0.123456789, "b": 1e-6, "c": None, "d": True, "n": 440}
    assert pins.differences(base, {**base, "a": 0.123456789 * (1 + 1e-12), "b": 1e-6 + 1e-13}) == []
    assert pins.differences(base, {**base, "a": 0.123456789 * (1 + 1e-8)}) == [
        f"a 0.123456789 -> {0.123456789 * (1 + 1e-8)!r}"
    ]
    assert pins.differences(base, {**base, "b": 1e-6 + 1e-11}) != []  # absolute: a µm figure moved by 10 pm
    assert pins.differences(base, {**base, "c": 0.0}) != []  # nan pinned, a number measured
    assert pins.differences(base, {**base, "d": 1}) != []  # a bool is not a number
    assert pins.differences(base, {**base, "n": 441}) != []
    assert pins.differences(base, {k: v for k, v in base.items() if k != "n"}) == ["n 440 -> (no longer measured)"]


def test_another_platform_is_compared_loosely_but_a_change_still_fails(pinned: dict) -> None:
    """Pins read on another CPU or library build: rounding there passes, a behaviour change still fails."""
    assert pins.same_platform(pinned) and pins.tolerance(pinned) == (pins.REL_TOL, pins.ABS_TOL)
    elsewhere = {**pinned, "platform": {**pinned["platform"], "numpy": "0.0.0-elsewhere"}}
    assert not pins.same_platform(elsewhere)
    rel, tol = pins.tolerance(elsewhere)
    assert (rel, tol) == (pins.PORTABLE_REL_TOL, pins.PORTABLE_ABS_TOL)
    case = pinned["pins"][IRB]["cases"][0]
    rounded = {k: v * (1 + 1e-7) if isinstance(v, float) else v for k, v in case["figures"].items()}
    assert pins.check_id(IRB, elsewhere, [{**case, "figures": rounded}]) == []
    assert pins.check_id(IRB, pinned, [{**case, "figures": rounded}]) != []  # exact on the pins' own platform
    moved = {k: v * (1 + 1e-3) if isinstance(v, float) and abs(v) > 1e-6 else v for k, v in case["figures"].items()}
    (problem,) = pins.check_id(IRB, elsewhere, [{**case, "figures": moved}])
    assert "here: another platform, compared to relative 0.0001" in problem


def test_a_changed_default_in_a_spec_file_fails_the_pin(pinned: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    """What the pins are for: a behaviour change under the same id (here the surface friction, as a spec file's
    default would change it) is caught."""
    spec = gym.spec(IRB)
    monkeypatch.setitem(spec.kwargs, "friction", float(spec.kwargs["friction"]) * 1.05)
    (problem,) = pins.check_id(IRB, pinned)
    assert "the expert's scorecard changed" in problem and "bumps its version" in problem


def test_the_script_pins_checks_repins_and_drops(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    file = tmp_path / "pins.json"
    assert pins.main(["--file", str(file), "--repin", IRB]) == 0
    data = json.loads(file.read_text())
    assert list(data["pins"]) == [IRB] and data["platform"]["mujoco"] and data["tolerance"]["rel"] == pins.REL_TOL
    assert pins.main(["--file", str(file), "--env", IRB]) == 0
    data["pins"][IRB]["cases"][0]["figures"]["return"] += 1.0
    data["pins"]["fpgym/Irb140Polish-v9"] = data["pins"][IRB]  # a stale version
    file.write_text(json.dumps(data))
    capsys.readouterr()
    assert pins.main(["--file", str(file), "--env", IRB]) == 1
    err = capsys.readouterr().err
    assert "return" in err and "fpgym/Irb140Polish-v9 is pinned but not registered" in err
    every = pins.read_pins(PIN_FILE)  # every id pinned: --write measures nothing, but drops the stale id
    file.write_text(
        json.dumps(
            {**every, "pins": {**every["pins"], IRB: data["pins"][IRB], "fpgym/Irb140Polish-v9": data["pins"][IRB]}}
        )
    )
    assert pins.main(["--file", str(file), "--write"]) == 0
    assert "dropped the pin of fpgym/Irb140Polish-v9" in capsys.readouterr().out
    after = json.loads(file.read_text())
    assert sorted(after["pins"]) == fpgym.registered_ids()
    assert after["pins"][IRB] == data["pins"][IRB]  # an existing pin is never changed by --write
    assert pins.main(["--file", str(file), "--env", "fpgym/Nope-v0"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    file.write_text("[]")
    assert pins.main(["--file", str(file)]) == 2
