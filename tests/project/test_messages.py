"""Messages that name what is wrong (issue 24): a missing extra in one line before any work, "did you mean" for
unknown kwargs, ids, policies, levels and expert variants, refusals of a model that name the env kwargs that differ,
scripts that name the files they write and write under results/ by default, zoo exports in the learning table, and
Ray tasks that get the torch-thread setting."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import tomllib
from conftest import REPO, load_script
from faults import hook

import fpgym
from fpgym.eval.job_hook import HOOK_ENV
from fpgym.extras import EXTRAS, MissingExtraError, require

PLOTS_LINE = 'evaluate.py: error: --plots needs the viz extra (matplotlib is not installed): pip install "fpgym[viz]"'
IRB, PUMA = "fpgym/Irb140Polish-v0", "fpgym/PumaPolish-v0"
SHORT = ["--env", IRB, "--policy", "expert", "--set", "max_time_s=0.5"]


@pytest.fixture(scope="module")
def evaluate():
    return load_script("baselines/evaluate.py")


@pytest.fixture(scope="module")
def learning_table():
    return load_script("baselines/learning_table.py")


def _no_episode(*args, **kwargs):
    raise AssertionError("an episode ran before the missing extra was named")


def _last_error(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.splitlines() if line]


# --- a missing extra: one line naming it, before any work -----------------------------------------------------------


def test_require_names_the_extra_and_the_missing_module(monkeypatch) -> None:
    require("viz", "matplotlib", what="--plots")  # installed here: nothing raised
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as if not installed
    with pytest.raises(MissingExtraError) as info:
        require("viz", "matplotlib", what="--plots")
    assert str(info.value) == '--plots needs the viz extra (matplotlib is not installed): pip install "fpgym[viz]"'
    assert isinstance(info.value, ImportError)
    with pytest.raises(ValueError, match=r"unknown extra 'vis' \(did you mean 'viz'\?\)"):
        require("vis")
    with pytest.raises(ValueError, match="the ray extra brings ray, not torch"):
        require("ray", "torch")


def test_every_extra_of_pyproject_is_known() -> None:
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert set(extras) == set(EXTRAS)


@pytest.mark.parametrize(
    "flag, module, extra",
    [
        (["--plots", "PLOTS"], "matplotlib", "viz"),
        (["--rerun", "REC.rrd"], "rerun", "viz"),
        (["--backend", "ray"], "ray", "ray"),
        (["--policy", "MODEL.zip"], "torch", "train"),
    ],
)
def test_evaluate_names_a_missing_extra_before_any_episode(
    evaluate, tmp_path, monkeypatch, capsys, flag, module, extra
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "MODEL.zip").write_bytes(b"")  # a saved policy's path (never read: the extra is checked first)
    monkeypatch.setitem(sys.modules, module, None)
    monkeypatch.setattr(evaluate, "run_jobs", _no_episode)
    monkeypatch.setattr(evaluate, "load_run", _no_episode)
    with pytest.raises(SystemExit) as info:
        evaluate.main([*SHORT[:2], *flag])
    assert info.value.code == 2
    (line,) = _last_error(capsys)
    assert line.startswith("evaluate.py: error: ") and f"needs the {extra} extra ({module} is not installed)" in line
    assert line.endswith(f'pip install "fpgym[{extra}]"')
    assert sorted(p.name for p in tmp_path.iterdir()) == ["MODEL.zip"]  # nothing made, nothing written


def test_evaluate_plots_without_matplotlib_as_a_user_runs_it(tmp_path) -> None:
    """In a fresh interpreter where matplotlib cannot be imported: one line, exit 2, before an episode ran."""
    code = (
        "import runpy, sys; sys.modules['matplotlib'] = None; "
        f"sys.argv = ['evaluate.py', '--plots', {str(tmp_path / 'plots')!r}, '--rows', "
        f"{str(tmp_path / 'rows.jsonl')!r}]; runpy.run_path('baselines/evaluate.py', run_name='__main__')"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=str(REPO))
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.splitlines() == [PLOTS_LINE] and proc.stdout == ""
    assert not any(tmp_path.iterdir())  # no plots folder, no rows file: nothing ran


def test_train_without_the_train_extra_is_one_line(tmp_path) -> None:
    """``train.py`` in a fresh interpreter where stable-baselines3 cannot be imported: one line, exit 2, no run
    folder."""
    code = (
        "import runpy, sys; sys.modules['stable_baselines3'] = None; "
        f"sys.argv = ['train.py', '--out', {str(tmp_path / 'run')!r}]; "
        "runpy.run_path('train.py', run_name='__main__')"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=str(REPO))
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.splitlines() == [
        "train.py: error: train.py needs the train extra (stable_baselines3 is not installed): "
        'pip install "fpgym[train]"'
    ], proc.stderr
    assert not any(tmp_path.iterdir())


def test_the_lazy_import_sites_name_their_extra(monkeypatch) -> None:
    from fpgym.eval import scaleout
    from fpgym.policies.saved_run import MODEL_FILE, RunPolicy
    from fpgym.tools import plots

    for module, call, extra in (
        ("matplotlib", plots._pyplot, "viz"),
        ("ray", scaleout._ray, "ray"),
        ("torch", lambda: RunPolicy({MODEL_FILE: b""}), "train"),
    ):
        with monkeypatch.context() as m:
            m.setitem(sys.modules, module, None)
            with pytest.raises(MissingExtraError, match=rf"needs the {extra} extra \({module} is not installed\)"):
                call()


def test_scripts_name_a_missing_extra_before_their_work(learning_table, tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(learning_table, "run_jobs", _no_episode)
    monkeypatch.setattr(learning_table, "load_run", _no_episode)
    with monkeypatch.context() as m, pytest.raises(SystemExit) as info:
        m.setitem(sys.modules, "torch", None)
        learning_table.main([str(tmp_path)])
    assert info.value.code == 2
    assert _last_error(capsys) == [
        "learning_table.py: error: scoring trained runs needs the train extra (torch is "
        'not installed): pip install "fpgym[train]"'
    ]
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    reproduce = load_script("baselines/reproduce_filaretov2013.py")
    monkeypatch.setattr(reproduce, "run", _no_episode)
    with pytest.raises(SystemExit) as info:
        reproduce.main(["--out", str(tmp_path / "out")])
    assert info.value.code == 2 and not (tmp_path / "out").exists()
    assert "the plots (--no-plots skips them) needs the viz extra" in _last_error(capsys)[-1]
    frames = load_script("baselines/render_frames.py")
    with pytest.raises(SystemExit) as info:
        frames.main(["--out", str(tmp_path / "frames")])
    assert info.value.code == 2 and not (tmp_path / "frames").exists()
    assert _last_error(capsys) == [
        "render_frames.py: error: render_frames.py needs the viz extra (matplotlib is not "
        'installed): pip install "fpgym[viz]"'
    ]


def test_the_speed_suite_names_the_train_extra_before_measuring(monkeypatch, capsys) -> None:
    from fpgym.tools import speed

    monkeypatch.setitem(sys.modules, "torch", None)
    monkeypatch.setattr(speed, "run", _no_episode)
    with pytest.raises(SystemExit) as info:
        speed.main(["--env", IRB])
    assert info.value.code == 2
    assert "--training (give --training with no id to leave it out) needs the train extra" in _last_error(capsys)[-1]
    with pytest.raises(SystemExit) as info:
        speed.main(["--env", IRB, "--training", "--model", "runs/x"])
    assert info.value.code == 2 and "--model needs the train extra" in _last_error(capsys)[-1]


# --- did you mean ----------------------------------------------------------------------------------------------------


def test_unknown_kwargs_say_did_you_mean_without_gymnasiums_kwargs_dump() -> None:
    from fpgym.registration import check_kwargs
    from fpgym.validation import UnknownKwargError

    with pytest.raises(UnknownKwargError) as info:
        gym.make(PUMA, forse_n=30.0)
    text = str(info.value)
    assert "takes no kwarg 'forse_n' (did you mean 'force_n'?)" in text
    assert "was raised from the environment creator" not in text and "'arm': 'paper'" not in text
    with pytest.raises(UnknownKwargError, match=r"takes no kwarg 'wrist_sensr' \(did you mean 'wrist_sensor'\?\)"):
        check_kwargs(PUMA, {"wrist_sensr": True})
    with pytest.raises(UnknownKwargError, match=r"takes no kwarg 'zzzz'; it takes"):  # nothing close: no guess
        check_kwargs(PUMA, {"zzzz": 1})


def test_unknown_names_say_did_you_mean() -> None:
    from fpgym.policies.registry import expert_options, lookup
    from fpgym.randomization import check_level
    from fpgym.registration import check_env_id

    with pytest.raises(ValueError, match=r"unknown env 'fpgym/PumaPolsh-v0' \(did you mean 'fpgym/PumaPolish-v0'\?\)"):
        check_env_id("fpgym/PumaPolsh-v0")
    with pytest.raises(ValueError, match=r"unknown policy 'exprt' \(did you mean 'expert'\?\)"):
        lookup("exprt")
    with pytest.raises(ValueError, match=r"unknown expert 'expert-wirst' \(did you mean 'expert-wrist'\?\)"):
        expert_options("expert-wirst")
    with pytest.raises(ValueError, match=r"got 'tset' \(did you mean 'test'\?\)"):
        check_level("tset")
    with pytest.raises(ValueError, match=r"unknown task 'polsh' \(did you mean 'polish'\?\)"):
        fpgym.make_env("puma", "polsh")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--env", "fpgym/PumaPolsh-v0"], "unknown env 'fpgym/PumaPolsh-v0' (did you mean 'fpgym/PumaPolish-v0'?)"),
        (["--policy", "exprt"], "unknown policy 'exprt' (did you mean 'expert'?)"),
        (["--randomize", "tset"], "argument --randomize: unknown level 'tset' (did you mean 'test'?)"),
        (["--set", "forse_n=3"], "takes no kwarg 'forse_n' (did you mean 'force_n'?)"),
    ],
)
def test_evaluate_says_did_you_mean(evaluate, monkeypatch, capsys, args, message) -> None:
    monkeypatch.setattr(evaluate, "run_jobs", _no_episode)
    with pytest.raises(SystemExit) as info:
        evaluate.main(args)
    assert info.value.code == 2
    assert message in _last_error(capsys)[-1]


def test_every_expert_refuses_unknown_variants_and_options() -> None:
    irb, puma = gym.make(IRB), gym.make(PUMA)
    with pytest.raises(ValueError, match="the IRB140 expert has no variant 'lq'; its variants: ours$"):
        fpgym.make_expert(irb, "lq")
    with pytest.raises(ValueError, match=r"no variant 'our' \(did you mean 'ours'\?\)"):
        fpgym.make_expert(irb, "our")
    with pytest.raises(
        ValueError,
        match=r"the IRB140 expert has no option 'gain_schedul' \(did you mean "
        r"'gain_schedule'\?\)",
    ):
        fpgym.make_expert(irb, gain_schedul=True)
    with pytest.raises(
        ValueError,
        match=r"the PUMA expert has no variant 'lqr' \(did you mean 'lq'\?\); its "
        "variants: ours, lq, paper",
    ):
        fpgym.make_expert(puma, "lqr")
    with pytest.raises(
        ValueError,
        match=r"the PUMA expert has no option 'force_feedbak' \(did you mean "
        r"'force_feedback'\?\)",
    ):
        fpgym.make_expert(puma, force_feedbak="wrist")
    assert fpgym.make_expert(puma, "paper").variant == "paper"  # the known ones still build
    assert fpgym.make_expert(puma, force_ki=10.0).config.force_ki == 10.0
    assert fpgym.make_expert(irb, "ours", gain_schedule=True).gain_schedule


# --- a model refused names the kwargs that differ --------------------------------------------------------------------


def test_differing_kwargs_names_what_differs_from_the_run() -> None:
    from fpgym.policies.saved_run import RunSpec, differing_kwargs

    spec = RunSpec(
        env=PUMA,
        env_kwargs={"randomize": "train", "wrist_sensor": True, "path_center": [0.65, 0.0]},
        algo="sac",
        residual=True,
        scale=0.03,
        policy_period=10,
    )
    assert differing_kwargs(spec, gym.make(PUMA)) == ["wrist_sensor: trained True, here False"]
    assert differing_kwargs(spec, gym.make(PUMA, wrist_sensor=True, randomize="test")) == []  # a level: same spaces
    assert differing_kwargs(spec, gym.make(PUMA, wrist_sensor=True, force_n=50.0)) == [
        "force_n: trained 100.0, here 50.0"
    ]
    assert differing_kwargs(spec, gym.make(IRB)) == []  # another id: not comparable


def test_a_model_refused_names_the_kwarg_that_differs(tiny_run: Path, evaluate, capsys) -> None:
    trained = bool(json.loads((tiny_run / "run.json").read_text())["env_kwargs"].get("wrist_sensor", False))
    with pytest.raises(SystemExit) as info:
        evaluate.main(["--policy", str(tiny_run), "--set", f"wrist_sensor={not trained}"])
    assert info.value.code == 2
    (line,) = _last_error(capsys)
    assert "expects observations of shape" in line and f"wrist_sensor: trained {trained}, here {not trained}" in line


# --- learning_table.py scores zoo exports (no learning curve) ---------------------------------------------------------


@pytest.mark.slow
def test_learning_table_scores_a_run_without_a_learning_curve(tiny_run: Path, learning_table, tmp_path, capsys) -> None:
    zoo, trained = tmp_path / "zoo_sac", tmp_path / "puma_sac_seed0"
    shutil.copytree(tiny_run, zoo)
    shutil.copytree(tiny_run, trained)
    (zoo / "learning_curve.csv").unlink()  # as fpgym.learn.zoo exports a run
    png, rows = tmp_path / "out" / "curves.png", tmp_path / "out" / "rows.json"
    assert (
        learning_table.main(
            [str(zoo), str(trained), "--episodes", "1", "--workers", "1", "--png", str(png), "--json", str(rows)]
        )
        == 0
    )
    out, err = capsys.readouterr()
    assert "| PumaPolish-v0 | zoo_sac | 1 | 1 |" in out and "| PumaPolish-v0 | puma_sac | 1 | 1 |" in out
    assert f"wrote {rows}" in out.splitlines() and f"wrote {png}" in out.splitlines()
    assert png.stat().st_size > 1000 and f"not in {png} (no learning_curve.csv): {zoo}" in err
    assert {r["method"] for r in json.loads(rows.read_text())} >= {"zoo_sac", "puma_sac", "expert"}


def test_learning_table_png_without_any_curve_is_refused_first(
    tiny_run: Path, learning_table, tmp_path, monkeypatch, capsys
) -> None:
    zoo = tmp_path / "zoo_sac"
    shutil.copytree(tiny_run, zoo)
    (zoo / "learning_curve.csv").unlink()
    monkeypatch.setattr(learning_table, "run_jobs", _no_episode)
    with pytest.raises(SystemExit) as info:
        learning_table.main([str(zoo), "--png", str(tmp_path / "c.png")])
    assert info.value.code == 2
    assert "--png: none of the runs has a learning_curve.csv" in _last_error(capsys)[-1]


# --- scripts name what they write, under results/ by default ---------------------------------------------------------


def test_evaluate_writes_only_where_told_and_names_every_file(evaluate, tmp_path, monkeypatch, capsys) -> None:
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)
    assert evaluate.main([*SHORT, "--json", "sub/e.json", "--csv", "sub/e.csv", "--plots", "sub/plots"]) == 0
    lines = capsys.readouterr().out.splitlines()
    written = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    png = "sub/plots/fpgym_Irb140Polish-v0_expert_seed0.png"
    assert written == sorted(["sub/e.json", "sub/e.csv", "sub/e.rows.jsonl", png])
    assert {f"wrote {path}" for path in written} <= set(lines)


def test_evaluate_keeps_its_default_rows_file_under_results(evaluate, tmp_path, monkeypatch, capsys) -> None:
    """A run with a failed episode and no --json/--csv/--rows keeps its rows file: under results/ (ignored by git)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(HOOK_ENV, hook("seed=1:raise"))
    assert evaluate.main([*SHORT, "--episodes", "2"]) == 1
    assert [str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file()] == ["results/evaluate_rows.jsonl"]
    assert "results/evaluate_rows.jsonl" in capsys.readouterr().err
    assert "/results/" in (REPO / ".gitignore").read_text().splitlines()


# --- Ray tasks get the torch-thread setting -----------------------------------------------------------------------


def test_ray_tasks_get_the_torch_threads_of_the_driver(local_ray, monkeypatch) -> None:
    from fpgym.eval.scaleout import ray_map
    from fpgym.policies.saved_run import TORCH_THREADS_ENV, policy_threads

    monkeypatch.setenv(TORCH_THREADS_ENV, "3")  # set after the instance started: its workers did not inherit it
    assert ray_map(policy_threads, [(), ()]) == [3, 3]
