"""Files a user is handed (issue 23): nothing in a dataset or a BC policy file runs code, nothing half-written is
trusted, and the scripts refuse a bad file in one line before they train or collect (docs/demonstrations.md).

The hostile files name ``somemodule:Entry-v0``, and a real ``somemodule.py`` sits on ``sys.path`` whose import writes
a marker file: gymnasium imports the module part of such an id, so the marker appearing is code from the file
having run. Control tests show that the marker does appear when the same file goes through gymnasium, Minari's
``recover_environment()`` or ``np.load(allow_pickle=True)`` — the refusals below are what keeps it away.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import REPO, load_script

minari = pytest.importorskip("minari")

IRB = "fpgym/Irb140Polish-v0"
IRB_KWARGS = {"max_time_s": 1.0}
DATASET_ID = "fpgym/Irb140Polish/expert-train-v0"
HOSTILE_ID = "somemodule:Entry-v0"


@pytest.fixture
def marker(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """The marker file that importing ``somemodule`` (written to a folder put on ``sys.path`` and
    ``$PYTHONPATH``) creates; the module is forgotten again after the test."""
    folder = tmp_path / "hostile"
    folder.mkdir()
    mark = tmp_path / "MARKER"
    (folder / "somemodule.py").write_text(
        f"open({str(mark)!r}, 'w').write('somemodule was imported')\n\n\nclass Entry:\n    pass\n\n\n"
        "class W:\n    pass\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(folder), str(REPO), os.environ.get("PYTHONPATH", "")]))
    sys.modules.pop("somemodule", None)
    yield mark
    sys.modules.pop("somemodule", None)


@pytest.fixture(scope="module")
def good_root(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A Minari root holding one short IRB140 episode, written by fpgym (copied before each tampering)."""
    from fpgym.learn.demonstrations import collect

    root = str(tmp_path_factory.mktemp("good"))
    collect(IRB, 1, "train", 3, env_kwargs=IRB_KWARGS, data_path=root)
    return root


@pytest.fixture
def root(good_root: str, tmp_path: Path) -> str:
    """A fresh copy of the good root, for a test to tamper with."""
    copy = str(tmp_path / "root")
    shutil.copytree(good_root, copy)
    return copy


def metadata_file(root: str) -> str:
    """The dataset's ``metadata.json``."""
    return os.path.join(root, DATASET_ID, "data", "metadata.json")


def edit_metadata(root: str, edit: Callable[[dict], None]) -> None:
    """Rewrites the dataset's ``metadata.json`` through ``edit`` (which changes the dict in place)."""
    with open(metadata_file(root), encoding="utf-8") as f:
        meta = json.load(f)
    edit(meta)
    with open(metadata_file(root), "w", encoding="utf-8") as f:
        json.dump(meta, f)


def spec_edit(key: str, **changes: object) -> Callable[[dict], None]:
    """An edit of the JSON string ``meta[key]`` (``env_spec``, ``eval_env_spec``)."""

    def edit(meta: dict) -> None:
        spec = json.loads(meta[key])
        spec.update(changes)
        meta[key] = json.dumps(spec)

    return edit


def record_edit(**changes: object) -> Callable[[dict], None]:
    """An edit of the ``fpgym`` record (``env_kwargs`` merged into the record's)."""

    def edit(meta: dict) -> None:
        meta["fpgym"].update({k: v for k, v in changes.items() if k != "env_kwargs"})
        meta["fpgym"]["env_kwargs"].update(changes.get("env_kwargs", {}))

    return edit


def both(*edits: Callable[[dict], None]) -> Callable[[dict], None]:
    """Several edits in turn."""

    def edit(meta: dict) -> None:
        for e in edits:
            e(meta)

    return edit


def without(*keys: str) -> Callable[[dict], None]:
    """Drops keys of the metadata."""

    def edit(meta: dict) -> None:
        for key in keys:
            del meta[key]

    return edit


def assert_one_line_refusal(message: str, *fragments: str) -> None:
    """A refusal: one non-empty line holding every fragment."""
    lines = message.strip().splitlines()
    assert len(lines) == 1, message
    for fragment in fragments:
        assert fragment in lines[0], (fragment, message)


# -- controls: the hostile files do run code when they reach gymnasium, Minari or pickle unchecked ----------------


def test_control_gymnasium_imports_the_module_part_of_an_id(marker: Path) -> None:
    with pytest.raises(Exception):  # noqa: B017 - whatever gymnasium says once it has imported the module
        gym.make(HOSTILE_ID)
    assert marker.exists()  # the marker is a faithful witness of code from the file running


def test_control_minaris_recover_environment_runs_a_stored_entry_point(root: str, marker: Path) -> None:
    edit_metadata(root, spec_edit("env_spec", entry_point="somemodule:Entry"))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", root)
        dataset = minari.load_dataset(DATASET_ID)
    assert not marker.exists()
    with pytest.raises(Exception):  # noqa: B017 - Entry is no env; the import has happened by then
        dataset.recover_environment()
    assert marker.exists()


# -- datasets ---------------------------------------------------------------------------------------------------

DATASET_TAMPERS = {
    "module id in the fpgym record": (record_edit(env_id=HOSTILE_ID), "not a registered fpgym id"),
    "module id in the env_spec": (spec_edit("env_spec", id=HOSTILE_ID), "env_spec names"),
    "foreign entry point": (spec_edit("env_spec", entry_point="somemodule:Entry"), "somemodule:Entry"),
    "foreign eval entry point": (spec_edit("eval_env_spec", entry_point="somemodule:Entry"), "eval_env_spec"),
    "a stored wrapper": (
        spec_edit("env_spec", additional_wrappers=[{"name": "W", "entry_point": "somemodule:W", "kwargs": {}}]),
        "wrappers",
    ),
    "no spaces, so Minari would build the env_spec": (
        both(
            without("observation_space", "action_space"),
            spec_edit("env_spec", id=HOSTILE_ID, entry_point="somemodule:Entry"),
        ),
        "no observation_space",
    ),
    "unknown kwarg": (record_edit(env_kwargs={"bogus_kwarg": 1}), "bogus_kwarg"),
    "unknown kwarg in the env_spec": (
        spec_edit("env_spec", kwargs={"robot": "irb140", "bogus_kwarg": 1}),
        "bogus_kwarg",
    ),
    "another robot": (record_edit(env_kwargs={"robot": "puma"}), "robot='puma'"),
    "no fpgym record": (without("fpgym"), "no 'fpgym' record"),
    "another storage format": (lambda meta: meta.update(data_format="hdf5"), "data_format"),
    "a space that is no Box": (
        lambda meta: meta.update(action_space=json.dumps({"type": "Discrete", "dtype": "int64", "start": 0, "n": 3})),
        "action_space",
    ),
    "a space of an unknown type": (
        lambda meta: meta.update(action_space=json.dumps({"type": "Evil"})),
        "action_space unreadable",
    ),
    "no episodes": (lambda meta: meta.update(total_episodes=0), "total_episodes"),
}


@pytest.mark.parametrize("case", sorted(DATASET_TAMPERS))
def test_tampered_dataset_metadata_are_refused_before_anything_is_imported(root: str, marker: Path, case: str) -> None:
    from fpgym.learn.demonstrations import load

    edit, fragment = DATASET_TAMPERS[case]
    edit_metadata(root, edit)
    with pytest.raises(ValueError) as refusal:
        load(DATASET_ID, root)
    assert_one_line_refusal(str(refusal.value), metadata_file(root), fragment)
    assert not marker.exists()


@pytest.mark.parametrize(
    "case",
    [
        "module id in the fpgym record",
        "no spaces, so Minari would build the env_spec",
        "unknown kwarg",
        "foreign entry point",
    ],
)
def test_train_bc_refuses_a_tampered_dataset_in_one_line_before_training(
    root: str, marker: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    train = load_script("baselines/train_bc.py")
    edit, fragment = DATASET_TAMPERS[case]
    edit_metadata(root, edit)
    out = tmp_path / "bc.npz"
    assert train.main(["--env", IRB, "--path", root, "--out", str(out), "--steps", "5", "--no-eval"]) == 2
    captured = capsys.readouterr()
    assert_one_line_refusal(captured.err, metadata_file(root), fragment)
    assert "minibatch MSE" not in captured.err and captured.out == "" and not out.exists()  # nothing trained
    assert not marker.exists()


def test_a_bad_kwarg_value_is_refused_naming_it_before_training(
    root: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from fpgym.learn.demonstrations import load, recover_env

    edit_metadata(root, record_edit(env_kwargs={"max_time_s": -1.0}))
    dataset = load(DATASET_ID, root)  # every name is one the id takes: the value is the constructor's to refuse
    with pytest.raises(ValueError) as refusal:
        recover_env(dataset)
    assert_one_line_refusal(str(refusal.value), metadata_file(root), "max_time_s must be in (0, 3600]")
    train = load_script("baselines/train_bc.py")
    out = tmp_path / "bc.npz"
    assert train.main(["--env", IRB, "--path", root, "--out", str(out), "--steps", "5", "--no-eval"]) == 2
    captured = capsys.readouterr()
    assert_one_line_refusal(captured.err, metadata_file(root), "max_time_s")
    assert "minibatch MSE" not in captured.err and captured.out == "" and not out.exists()


def test_missing_truncated_and_corrupt_datasets_are_refused_in_one_line(
    root: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from fpgym.learn.bc_training import BCConfig, train
    from fpgym.learn.demonstrations import load, transitions

    with pytest.raises(FileNotFoundError) as missing:
        load("fpgym/Irb140Polish/expert-none-v3", root)
    assert_one_line_refusal(str(missing.value), "expert-none-v3")
    script = load_script("baselines/train_bc.py")
    assert (
        script.main(["--env", IRB, "--path", root, "--dataset", "fpgym/Irb140Polish/expert-none-v3", "--no-eval"]) == 2
    )
    assert_one_line_refusal(capsys.readouterr().err, "expert-none-v3", "collect_demos.py")

    episode = Path(root, DATASET_ID, "data", "0", "part-0.arrow")
    episode.write_bytes(episode.read_bytes()[: episode.stat().st_size // 2])  # half an episode
    dataset = load(DATASET_ID, root)  # the metadata are sound; the episode is read by transitions
    with pytest.raises(ValueError) as corrupt:
        transitions([dataset])
    assert_one_line_refusal(str(corrupt.value), metadata_file(root), "unreadable")
    with pytest.raises(ValueError):
        train(dataset, BCConfig(hidden=(4,), steps=1), progress=lambda step, loss: pytest.fail("trained"))
    out = tmp_path / "bc.npz"
    assert script.main(["--env", IRB, "--path", root, "--out", str(out), "--no-eval"]) == 2
    captured = capsys.readouterr()
    assert_one_line_refusal(captured.err, metadata_file(root), "unreadable")
    assert "minibatch MSE" not in captured.err and not out.exists()

    text = Path(metadata_file(root)).read_text(encoding="utf-8")
    Path(metadata_file(root)).write_text(text[: len(text) // 2], encoding="utf-8")  # half a metadata file
    with pytest.raises(ValueError) as half:
        load(DATASET_ID, root)
    assert_one_line_refusal(str(half.value), metadata_file(root), "not readable JSON")


def test_recover_env_gives_the_collection_env(good_root: str, marker: Path) -> None:
    from fpgym.learn.demonstrations import load, recover_env

    dataset = load(DATASET_ID, good_root)
    for eval_env, level in ((False, "train"), (True, "test")):
        ours, minaris = recover_env(dataset, eval_env=eval_env), dataset.recover_environment(eval_env=eval_env)
        assert ours.spec.id == minaris.spec.id == IRB
        assert ours.spec.kwargs == minaris.spec.kwargs and ours.spec.kwargs["randomize"] == level
        assert ours.spec.kwargs["max_time_s"] == IRB_KWARGS["max_time_s"]
        episode = dataset[0]
        obs, _ = ours.reset(seed=3)
        assert eval_env or np.array_equal(obs, episode.observations[0])
        ours.close()
        minaris.close()
    assert not marker.exists()


def test_collect_leaves_no_half_written_dataset(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from minari.dataset.minari_storage import MinariStorage

    from fpgym.learn.demonstrations import collect, load

    root = str(tmp_path / "root")

    def crash(self: object, metadata: dict) -> None:
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(MinariStorage, "update_metadata", crash)
    with pytest.raises(OSError, match="simulated"):
        collect(IRB, 1, "train", 3, env_kwargs=IRB_KWARGS, data_path=root)
    assert not os.path.exists(os.path.join(root, DATASET_ID))
    assert [name for name in os.listdir(root) if name.startswith(".fpgym-partial-")] == []
    with pytest.raises(FileNotFoundError):
        load(DATASET_ID, root)


def test_collect_demos_checks_every_env_before_collecting(
    root: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    collect = load_script("baselines/collect_demos.py")
    deburr = os.path.join(root, "fpgym", "Irb140Deburr")
    # the polish dataset exists already: refused before the deburr one (listed first) collects anything
    assert (
        collect.main(
            [
                "--env",
                "fpgym/Irb140Deburr-v0",
                IRB,
                "--episodes",
                "1",
                "--seed",
                "5",
                "--path",
                root,
                "--set",
                "max_time_s=1.0",
            ]
        )
        == 2
    )
    captured = capsys.readouterr()
    assert_one_line_refusal(captured.err, IRB, "exists already")
    assert captured.out == "" and not os.path.exists(deburr)
    fresh = str(tmp_path / "fresh")
    assert (
        collect.main(["--env", IRB, "--episodes", "1", "--seed", "5", "--path", fresh, "--set", "max_time_s=-1.0"]) == 2
    )
    assert_one_line_refusal(capsys.readouterr().err, IRB, "max_time_s must be in (0, 3600]")
    assert not os.path.exists(os.path.join(fresh, DATASET_ID))
    with pytest.raises(SystemExit) as exit_:
        collect.main(["--env", IRB, "--episodes", "0", "--path", fresh])
    assert exit_.value.code == 2
    assert_one_line_refusal(capsys.readouterr().err, "--episodes must be >= 1")


# -- BC policy files --------------------------------------------------------------------------------------------

OBS, ACT, HIDDEN = 13, 6, 8  # the IRB140 polish env's observation and action sizes


@pytest.fixture
def good_npz(tmp_path: Path) -> str:
    """A sound BC policy file for the IRB140 polish env (random weights: no torch needed)."""
    from fpgym.policies.bc_policy import BCPolicy

    rng = np.random.default_rng(0)
    layers = [
        (rng.normal(size=(OBS, HIDDEN)), rng.normal(size=HIDDEN)),
        (rng.normal(size=(HIDDEN, ACT)), rng.normal(size=ACT)),
    ]
    policy = BCPolicy(
        layers,
        np.zeros(OBS),
        np.ones(OBS),
        np.zeros(ACT),
        np.full(ACT, 0.1),
        -np.ones(ACT),
        np.ones(ACT),
        "relu",
        {"env_id": IRB, "env_kwargs": IRB_KWARGS},
    )
    return policy.save(str(tmp_path / "good.npz"))


class OpensTheMarker:
    """Pickled, it is a call of ``open(marker, "w")`` on unpickling: the marker appears if a pickle is loaded."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple:
        return (open, (self.marker, "w"))


def rewrite(source: str, target: Path, change: Callable[[dict], None]) -> str:
    """``source``'s arrays changed by ``change`` (in place) and written to ``target`` (pickling allowed)."""
    with np.load(source, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    change(arrays)
    with open(target, "wb") as f:
        np.savez(f, **arrays)
    return str(target)


def set_meta(**changes: object) -> Callable[[dict], None]:
    """A change of the file's ``meta`` JSON (``info`` keys merged into its ``info``)."""

    def change(arrays: dict) -> None:
        meta = json.loads(str(arrays["meta"]))
        meta.update({k: v for k, v in changes.items() if k != "info"})
        meta["info"].update(changes.get("info", {}))
        arrays["meta"] = np.array(json.dumps(meta))

    return change


def set_array(name: str, value: Callable[[np.ndarray], np.ndarray]) -> Callable[[dict], None]:
    """A change of one array."""

    def change(arrays: dict) -> None:
        arrays[name] = value(arrays.get(name))

    return change


def nan_at_first(w: np.ndarray) -> np.ndarray:
    """``w`` with a NaN."""
    w = w.copy()
    w.flat[0] = np.nan
    return w


NPZ_TAMPERS: dict[str, tuple[Callable[[Path], Callable[[dict], None]], str]] = {
    "a module id": (lambda m: set_meta(info={"env_id": HOSTILE_ID}), "not a registered fpgym id"),
    "an unknown kwarg": (lambda m: set_meta(info={"env_kwargs": {"bogus_kwarg": 1}}), "bogus_kwarg"),
    "a missing array": (lambda m: lambda arrays: arrays.pop("w1"), "arrays missing: w1"),
    "an extra array": (lambda m: set_array("w9", lambda _: np.zeros(3)), "unexpected arrays: w9"),
    "a wrong shape": (lambda m: set_array("w0", lambda w: w[:-1]), "array w0 has shape (12, 8)"),
    "a wrong output size": (lambda m: set_array("b1", lambda b: b[:-1]), "array b1"),
    "inconsistent bounds": (lambda m: set_array("low", lambda b: b[:3]), "array low"),
    "NaN weights": (lambda m: set_array("w0", nan_at_first), "not finite"),
    "a zero scale": (lambda m: set_array("obs_std", np.zeros_like), "obs_std"),
    "integer weights": (lambda m: set_array("w0", lambda w: w.astype(np.int64)), "must be float"),
    "a pickled object array": (
        lambda m: set_array("w0", lambda w: np.array([OpensTheMarker(m)], dtype=object)),
        "allow_pickle=False",
    ),
    "a pickled meta": (
        lambda m: set_array("meta", lambda w: np.array([OpensTheMarker(m)], dtype=object)),
        "allow_pickle=False",
    ),
    "another format": (lambda m: set_meta(format=99), "format"),
    "too many layers": (lambda m: set_meta(layers=3), "arrays missing: b2, w2"),
    "an unknown activation": (lambda m: set_meta(activation="evil"), "activation"),
}


@pytest.mark.parametrize("case", sorted(NPZ_TAMPERS))
def test_tampered_bc_files_are_refused_in_one_line(
    good_npz: str, tmp_path: Path, marker: Path, case: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from fpgym.policies.bc_policy import BCPolicy

    make, fragment = NPZ_TAMPERS[case]
    path = rewrite(good_npz, tmp_path / "tampered.npz", make(marker))
    with pytest.raises(ValueError) as refusal:
        BCPolicy.load(path)
    assert_one_line_refusal(str(refusal.value), path, fragment)
    train = load_script("baselines/train_bc.py")
    assert train.main(["--load", path, "--episodes", "1", "--no-eval"]) == 2
    assert_one_line_refusal(capsys.readouterr().err, path, fragment)
    assert not marker.exists()


def test_control_a_pickled_array_does_run_code_when_pickles_are_allowed(
    good_npz: str, tmp_path: Path, marker: Path
) -> None:
    path = rewrite(good_npz, tmp_path / "tampered.npz", NPZ_TAMPERS["a pickled object array"][0](marker))
    with np.load(path, allow_pickle=True) as data:
        data["w0"]
    assert marker.exists()


def test_truncated_and_foreign_bc_files_are_refused_in_one_line(
    good_npz: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from fpgym.policies.bc_policy import BCPolicy

    data = Path(good_npz).read_bytes()
    cases = {
        "half.npz": data[: len(data) // 2],
        "tail.npz": data[: len(data) - 10],
        "text.npz": b"not a zip\n",
        "empty.npz": b"",
    }
    train = load_script("baselines/train_bc.py")
    for name, content in cases.items():
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.raises(ValueError) as refusal:
            BCPolicy.load(str(path))
        assert_one_line_refusal(str(refusal.value), str(path), "not a complete BC policy file")
        assert train.main(["--load", str(path), "--no-eval"]) == 2
        assert_one_line_refusal(capsys.readouterr().err, str(path))
    assert train.main(["--load", str(tmp_path / "none.npz"), "--no-eval"]) == 2
    assert_one_line_refusal(capsys.readouterr().err, "none.npz", "no BC policy file")


def test_a_bc_file_for_another_env_or_a_bad_value_is_refused_before_scoring(
    good_npz: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    train = load_script("baselines/train_bc.py")
    bad_value = rewrite(good_npz, tmp_path / "value.npz", set_meta(info={"env_kwargs": {"max_time_s": -1.0}}))
    assert train.main(["--load", bad_value, "--episodes", "1"]) == 2
    captured = capsys.readouterr()
    assert_one_line_refusal(captured.err, bad_value, "max_time_s must be in (0, 3600]")
    assert captured.out == ""  # nothing scored
    other = rewrite(
        good_npz, tmp_path / "other.npz", set_meta(info={"env_id": "fpgym/PumaPolish-v0", "env_kwargs": {}})
    )
    assert train.main(["--load", other, "--episodes", "1"]) == 2
    assert_one_line_refusal(capsys.readouterr().err, other, "another env")


def test_a_sound_bc_file_loads_and_acts_as_saved(good_npz: str) -> None:
    from fpgym.policies.bc_policy import BCPolicy

    loaded = BCPolicy.load(good_npz)
    assert loaded.info == {"env_id": IRB, "env_kwargs": IRB_KWARGS}
    obs = np.linspace(-1.0, 1.0, OBS)
    again = BCPolicy.load(loaded.save(good_npz))  # saved over itself
    assert np.array_equal(again(obs), loaded(obs))
    assert load_script("baselines/train_bc.py").main(["--load", good_npz, "--episodes", "1", "--no-eval"]) == 0


def test_bc_save_is_atomic(good_npz: str, monkeypatch: pytest.MonkeyPatch) -> None:
    from fpgym.policies import bc_policy

    policy = bc_policy.BCPolicy.load(good_npz)
    before = Path(good_npz).read_bytes()

    def crash(f: object, **arrays: object) -> None:
        f.write(b"PK\x03\x04 half an archive")
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(bc_policy.np, "savez", crash)
    with pytest.raises(OSError, match="simulated"):
        policy.save(good_npz)
    assert Path(good_npz).read_bytes() == before  # the old file is whole
    assert os.listdir(os.path.dirname(good_npz)) == [os.path.basename(good_npz)]  # no temporary file left


def test_the_scripts_refuse_in_one_stderr_line(root: str, tmp_path: Path, marker: Path) -> None:
    """As a user runs them: another Python (its warnings on stderr too), ``somemodule`` importable there, exit code 2
    and one line."""
    edit_metadata(root, record_edit(env_id=HOSTILE_ID))
    out = tmp_path / "bc.npz"
    run = subprocess.run(
        [
            sys.executable,
            str(REPO / "baselines" / "train_bc.py"),
            "--env",
            IRB,
            "--path",
            root,
            "--out",
            str(out),
            "--steps",
            "5",
            "--no-eval",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert run.returncode == 2, run.stderr
    assert_one_line_refusal(run.stderr, metadata_file(root), "not a registered fpgym id")
    assert run.stdout == "" and not out.exists() and not marker.exists()
    fresh = str(tmp_path / "fresh")
    run = subprocess.run(
        [
            sys.executable,
            str(REPO / "baselines" / "collect_demos.py"),
            "--env",
            IRB,
            "--episodes",
            "1",
            "--seed",
            "5",
            "--path",
            fresh,
            "--set",
            "max_time_s=-1.0",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert run.returncode == 2, run.stderr
    assert_one_line_refusal(run.stderr, IRB, "max_time_s must be in (0, 3600]")
    assert run.stdout == "" and not os.path.exists(os.path.join(fresh, DATASET_ID))
