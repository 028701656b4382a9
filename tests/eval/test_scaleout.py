"""The Ray backend (extra ``ray``): the same episode rows in the same order as the local backend, saved models
shipped to the workers, and training sweeps as Ray tasks — on a local ``ray.init(num_cpus=2)``."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from conftest import load_script  # noqa: E402

from fpgym.eval.runner import run_jobs  # noqa: E402

PUMA_SHORT = {"duration_s": 0.4, "ramp_s": 0.1}


def _same(a: dict, b: dict) -> bool:
    if a.keys() != b.keys():
        return False
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, float) and math.isnan(x):
            if not (isinstance(y, float) and math.isnan(y)):
                return False
        elif x != y:
            return False
    return True


def test_ray_rows_equal_the_local_rows_in_order(local_ray) -> None:
    jobs = [
        ("fpgym/PumaPolish-v0", "expert", 3, "none"),
        ("fpgym/PumaDeburr-v0", "expert", 4, "test"),
        ("fpgym/PumaPolish-v0", "random", 5, "train"),  # the seed reaches the policy's RNG too
        ("fpgym/PumaPolish-v0", "pd", 6, "test"),
        ("fpgym/PumaInsert-v0", "zero", 7, "none"),
    ]
    local = [row for row, _ in run_jobs(jobs, PUMA_SHORT, workers=1, progress=False)]
    pool = [row for row, _ in run_jobs(jobs, PUMA_SHORT, workers=2, progress=False)]
    remote = [row for row, _ in run_jobs(jobs, PUMA_SHORT, progress=False, backend="ray")]
    assert [(r["env"], r["policy"], r["seed"], r["randomize"]) for r in remote] == [j for j in jobs]
    assert all(_same(a, b) for a, b in zip(local, remote)), (local, remote)
    assert all(_same(a, b) for a, b in zip(pool, remote)), (pool, remote)
    assert local[1]["randomize"] == "test" and local[0]["randomize"] == "none"
    assert not _same(local[0], {**local[0], "return": local[0]["return"] + 1.0})  # the comparison can fail


def test_ray_traces_come_back(local_ray) -> None:
    jobs = [("fpgym/PumaPolish-v0", "expert", 0)]
    ((row, traces),) = run_jobs(jobs, PUMA_SHORT, trace=True, progress=False, backend="ray")
    ((row_l, traces_l),) = run_jobs(jobs, PUMA_SHORT, trace=True, progress=False)
    assert traces.keys() == traces_l.keys() and len(traces["force_n"]) == row["steps"]
    assert all((traces[k] == traces_l[k]).all() for k in traces)


def test_a_saved_model_is_shipped_to_the_workers(local_ray, tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    import glob
    import tempfile

    from conftest import save_tiny_ppo

    path = save_tiny_ppo(str(tmp_path / "ppo.zip"), max_time_s=0.6, steps=32)
    jobs = [("fpgym/Irb140Polish-v0", path, 0), ("fpgym/Irb140Polish-v0", path, 1)]
    kwargs = {"max_time_s": 0.6}
    local = [row for row, _ in run_jobs(jobs, kwargs, progress=False, trust=True)]  # a plain SB3 zip
    temp_files = set(glob.glob(f"{tempfile.gettempdir()}/fpgym-*.zip*"))
    remote = [row for row, _ in run_jobs(jobs, kwargs, progress=False, backend="ray", trust=True)]
    assert set(glob.glob(f"{tempfile.gettempdir()}/fpgym-*.zip*")) == temp_files  # loaded from the bytes: no files
    assert [r["policy"] for r in remote] == [path, path]
    for a, b in zip(local, remote):  # torch may use other thread counts in the workers: equal to rounding
        assert a["steps"] == b["steps"] and a["return"] == pytest.approx(b["return"], rel=1e-6)


def test_evaluate_cli_on_ray(local_ray, tmp_path: Path, capsys) -> None:
    module = load_script("baselines/evaluate.py")
    args = [
        "--env",
        "fpgym/PumaPolish-v0",
        "--policy",
        "expert",
        "zero",
        "--episodes",
        "2",
        "--randomize",
        "none",
        "test",
        "--set",
        "duration_s=0.4",
        "ramp_s=0.1",
    ]
    assert module.main([*args, "--json", str(tmp_path / "local.json")]) == 0
    assert module.main([*args, "--backend", "ray", "--json", str(tmp_path / "ray.json")]) == 0
    local = json.loads((tmp_path / "local.json").read_text())
    remote = json.loads((tmp_path / "ray.json").read_text())
    assert [(r["policy"], r["randomize"], r["seed"]) for r in remote["episodes"]] == [
        (p, level, s) for p in ("expert", "zero") for level in ("none", "test") for s in (0, 1)
    ]
    assert json.dumps(local, sort_keys=True) == json.dumps(remote, sort_keys=True)
    tables = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| env |")]
    assert len(tables) == 2 and all(line.startswith("| env | policy | randomize | episodes |") for line in tables)


def test_train_sweep_on_ray(local_ray, tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    module = load_script("train.py")
    out = tmp_path / "sweep"
    assert (
        module.main(
            [
                "--sweep",
                "--env",
                "fpgym/Irb140Polish-v0",
                "--seed",
                "0",
                "1",
                "--timesteps",
                "200",
                "--n-envs",
                "1",
                "--eval-episodes",
                "1",
                "--eval-freq",
                "100000",
                "--checkpoint-freq",
                "100000",
                "--out",
                str(out),
                "--no-progress-bar",
            ]
        )
        == 0
    )
    sweep = json.loads((out / "sweep.json").read_text())
    names = [os.path.basename(run["config"]["out"]) for run in sweep["runs"]]
    assert names == ["Irb140Polish-v0_sac_seed0", "Irb140Polish-v0_sac_seed1"]
    for name, run in zip(names, sweep["runs"]):
        folder = out / name
        assert run["model"] == str(folder / "model.zip") and (folder / "model.zip").is_file()
        card = json.loads((folder / "scorecards.json").read_text())
        assert card["config"]["seed"] == int(name[-1]) and card["model"] == str(folder / "model.zip")
        assert {row["policy"] for row in card["episodes"]} == {"expert", "learned"}
    assert (out / "sweep.md").read_text().count("Irb140Polish-v0_sac_seed") == 2


def test_sweep_needs_distinct_folders_and_known_settings(tmp_path: Path) -> None:
    from fpgym.learn.rl_training import TrainConfig
    from fpgym.learn.sweep import ray_sweep, sweep_configs

    base = TrainConfig(out=str(tmp_path))
    configs = sweep_configs(base, {"seed": [0, 1], "scale": [0.01, 0.02]})
    assert len({c.out for c in configs}) == 4
    assert os.path.basename(configs[1].out) == "PumaPolish-v0_sac_seed0_scale0.02"
    with pytest.raises(ValueError, match="varies only"):
        sweep_configs(base, {"timesteps": [1, 2]})
    with pytest.raises(ValueError, match="own output folder"):
        ray_sweep([base, base])


@pytest.mark.slow
def test_train_sweep_local_backend(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    from fpgym.learn.rl_training import TrainConfig
    from fpgym.learn.sweep import run_sweep, sweep_configs

    base = TrainConfig(
        env="fpgym/Irb140Polish-v0",
        timesteps=100,
        n_envs=1,
        eval_episodes=1,
        eval_freq=100_000,
        checkpoint_freq=100_000,
        out=str(tmp_path),
        progress_bar=False,
    )
    configs = sweep_configs(base, {"scale": [0.01, 0.03]})
    summaries = run_sweep(configs, backend="local")
    assert [s["config"]["scale"] for s in summaries] == [0.01, 0.03]
    assert all(Path(c.out, "model.zip").is_file() for c in configs)
    assert (tmp_path / "sweep.md").read_text().count("scale0.0") == 2
