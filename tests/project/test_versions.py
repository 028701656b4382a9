"""Versioned behaviour (issue 24, item 6): an id's version and its resolved kwargs; run.json records them with
fpgym's version; a run of another version, of kwargs that resolve otherwise, or of no version is refused in one line
or, under a flag, evaluated with a loud warning (fpgym.policies.versions, docs/versioning.md)."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

import gymnasium as gym
import pytest
from conftest import load_script, per_id

import fpgym
from fpgym.env import resolved_kwargs
from fpgym.registration import current_id, env_version, split_version

PUMA = "fpgym/PumaPolish-v0"
SHORT = ["--set", "duration_s=0.4", "ramp_s=0.1"]
KEYS = ("env_id", "env_version", "fpgym_version", "env_kwargs_resolved")


@pytest.fixture(autouse=True)
def no_allowance(monkeypatch: pytest.MonkeyPatch) -> None:
    """No mismatch allowed from the environment, and none left behind (evaluate.py's flag sets the variable)."""
    from fpgym.policies.versions import ALLOW_ENV

    monkeypatch.delenv(ALLOW_ENV, raising=False)


def test_an_ids_version_is_its_suffix() -> None:
    assert split_version("fpgym/PumaInsert-v0") == ("fpgym/PumaInsert", 0)
    assert env_version("fpgym/PumaInsert-v12") == 12
    with pytest.raises(ValueError, match="does not end in a version -vN"):
        env_version("fpgym/PumaInsert")
    assert current_id("fpgym/PumaInsert-v0") == "fpgym/PumaInsert-v0"  # kept beside -v1
    assert current_id("fpgym/PumaInsert-v1") == "fpgym/PumaInsert-v1"
    assert current_id("fpgym/PumaInsert-v7") == "fpgym/PumaInsert-v1"  # the newest version registered here
    assert current_id("fpgym/PumaJuggle-v0") is None
    assert fpgym.__version__ == _pyproject_version()


def _pyproject_version() -> str:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    with open(Path(__file__).resolve().parents[2] / "pyproject.toml", "rb") as f:
        return tomllib.load(f)["project"]["version"]


@pytest.mark.parametrize("env_id", per_id(fpgym.registered_ids()))
def test_resolved_kwargs_are_what_the_env_is_built_with(env_id: str) -> None:
    given = {"randomize": "train", "w_ctrl": 0.02} if "Puma" in env_id else {"randomize": "train"}
    env = gym.make(env_id, **given)
    try:
        resolved = env.unwrapped.resolved_kwargs
    finally:
        env.close()
    assert resolved == resolved_kwargs(env_id, given)
    assert json.loads(json.dumps(resolved, allow_nan=False)) == resolved  # plain JSON
    assert resolved["randomize"] == "train" and resolved["robot"] == gym.spec(env_id).kwargs["robot"]
    assert set(gym.spec(env_id).kwargs) < set(resolved)  # the spec file's, and the env's own (width, camera, ...)
    if "Puma" in env_id:
        assert resolved["w_ctrl"] == 0.02 and resolved_kwargs(env_id)["w_ctrl"] != 0.02
    with pytest.raises(ValueError, match="takes no kwarg 'w_ctr'"):
        resolved_kwargs(env_id, {"w_ctr": 0.02})


def test_make_env_resolves_as_gym_make() -> None:
    env = fpgym.make_env("puma", "insert", timestep=0.0001)
    assert env.resolved_kwargs == resolved_kwargs("fpgym/PumaInsert-v0", {"timestep": 0.0001})
    env.close()


def test_run_json_records_the_versions_and_the_resolved_kwargs(tiny_run: Path) -> None:
    record = json.loads((tiny_run / "run.json").read_text())
    assert record["env_id"] == record["env"] == PUMA and record["env_version"] == 0
    assert record["fpgym_version"] == fpgym.__version__
    env = gym.make(record["env"], **record["env_kwargs"])  # the training env, as train.py builds it
    assert record["env_kwargs_resolved"] == env.unwrapped.resolved_kwargs
    env.close()
    assert record["env_kwargs_resolved"]["timestep"] == gym.spec(PUMA).kwargs["timestep"]  # a default, not given
    assert record["env_kwargs_resolved"]["randomize"] == record["env_kwargs"]["randomize"]


def _edited(tiny_run: Path, tmp_path: Path, edit) -> Path:
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    record = json.loads((run / "run.json").read_text())
    edit(record)
    (run / "run.json").write_text(json.dumps(record))  # run.json vouches for the others; nothing vouches for it
    return run


def _newer(record: dict) -> None:
    """A run trained on a version of its id this fpgym does not have (v7; here: v0 and v1)."""
    record.update(env="fpgym/PumaPolish-v7", env_id="fpgym/PumaPolish-v7", env_version=7, fpgym_version="9.9.0")


def _other_default(record: dict) -> None:
    """A run trained when a spec file's default was another (the physics step) under the same id, and with a
    kwarg this version no longer takes."""
    record["env_kwargs_resolved"].update(timestep=0.0002, old_knob=3)


def _unversioned(record: dict) -> None:
    """A run folder written before fpgym recorded versions."""
    for key in KEYS:
        del record[key]


def test_a_run_of_another_version_is_refused_in_one_line(tiny_run: Path, tmp_path: Path) -> None:
    from fpgym.policies.saved_run import RunFileError, load_run

    run = _edited(tiny_run, tmp_path, _newer)
    with pytest.raises(RunFileError) as info:
        load_run(str(run))
    text = str(info.value)
    assert "\n" not in text
    assert (
        f"{run / 'model.zip'}: run.json: trained on fpgym/PumaPolish-v7 (fpgym 9.9.0) but evaluating "
        f"fpgym/PumaPolish-v1 (fpgym {fpgym.__version__}); evaluate.py --allow-version-mismatch"
    ) in text


def test_a_run_of_other_resolved_kwargs_is_refused_naming_them(tiny_run: Path, tmp_path: Path) -> None:
    from fpgym.policies.saved_run import RunFileError, load_run

    run = _edited(tiny_run, tmp_path, _other_default)
    with pytest.raises(
        RunFileError,
        match=r"with other resolved kwargs than fpgym/PumaPolish-v0 here .*"
        r"timestep=0.0002, here 0.0001; old_knob=3 \(a kwarg it no longer takes\)",
    ) as info:
        load_run(str(run))
    assert "\n" not in str(info.value)
    camera = _edited(tiny_run, tmp_path / "camera", lambda r: r["env_kwargs_resolved"].update(camera="closeup"))
    assert load_run(str(camera)).spec.env == PUMA  # how an env is drawn is no difference


def test_an_unversioned_run_is_refused_and_allowed_with_a_warning(tiny_run: Path, tmp_path: Path) -> None:
    from fpgym.policies.saved_run import RunFileError, load_run
    from fpgym.policies.versions import VersionMismatchWarning

    run = _edited(tiny_run, tmp_path, _unversioned)
    with pytest.raises(RunFileError, match="by an fpgym that recorded no env version"):
        load_run(str(run))
    with pytest.warns(VersionMismatchWarning, match="VERSION MISMATCH, evaluated anyway: .*recorded no env version"):
        policy = load_run(str(run), allow_version_mismatch=True)
    assert policy.spec.env == PUMA and policy.versions == {}


def test_allowed_a_run_of_another_version_acts_in_the_current_one(
    tiny_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from fpgym.policies.saved_run import load_run
    from fpgym.policies.versions import ALLOW_ENV, VersionMismatchWarning

    run = _edited(tiny_run, tmp_path, _newer)
    monkeypatch.setenv(ALLOW_ENV, "1")  # as evaluate.py's flag sets it for its workers
    with pytest.warns(VersionMismatchWarning, match="trained on fpgym/PumaPolish-v7"):
        policy = load_run(str(run))
    assert policy.spec.env == "fpgym/PumaPolish-v1" and policy.versions["env_version"] == 7  # the newest here
    with pytest.raises(ValueError, match="recorded no env version|fpgym/PumaPolish-v7"):
        load_run(str(run), allow_version_mismatch=False)  # the caller's word over the environment's


def test_a_malformed_or_unknown_version_record_is_refused_even_when_allowed(tiny_run: Path, tmp_path: Path) -> None:
    from fpgym.policies.saved_run import RunFileError, load_run

    bad = _edited(tiny_run, tmp_path / "bad", lambda r: r.update(env_version="0"))
    with pytest.raises(RunFileError, match="do not describe fpgym/PumaPolish-v0"):
        load_run(str(bad), allow_version_mismatch=True)
    gone = _edited(tiny_run, tmp_path / "gone", lambda r: r.update(env="fpgym/PumaJuggle-v0"))
    with pytest.raises(RunFileError, match="of which fpgym .* registers no version"):
        load_run(str(gone), allow_version_mismatch=True)


def _evaluate(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    module = load_script("baselines/evaluate.py")
    capsys.readouterr()
    try:
        code = module.main([*SHORT, *args])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_evaluate_refuses_a_mismatch_and_evaluates_it_under_the_flag(
    tiny_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    run = _edited(tiny_run, tmp_path, _unversioned)
    rows = str(tmp_path / "rows.jsonl")
    code, _, err = _evaluate(capsys, "--policy", str(run), "--rows", rows)
    assert code == 2 and err.strip().count("\n") == 0 and "recorded no env version" in err
    from fpgym.policies.versions import VersionMismatchWarning

    with pytest.warns(VersionMismatchWarning, match="VERSION MISMATCH, evaluated anyway: .*recorded no env version"):
        code, out, err = _evaluate(capsys, "--policy", str(run), "--rows", rows, "--allow-version-mismatch")
    assert code == 0, err
    assert PUMA in out


def test_every_package_of_fpgym_is_shipped() -> None:
    """The wheel lists its packages by name (pyproject.toml, [tool.setuptools] packages): a package folder missing
    there is missing from every non-editable install (fpgym.residual and fpgym.experts were, once)."""
    root = Path(__file__).resolve().parents[2]
    with open(root / "pyproject.toml", "rb") as f:
        listed = set(tomllib.load(f)["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "fpgym").rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)
