"""RL Baselines3 Zoo smoke runs: the residual run from the shipped hyperparameters, the plain run with the zoo's
defaults, and their export to fpgym run folders that the evaluation scores (fpgym.learn.zoo)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import REPO

import fpgym
from fpgym.eval.protocol import EVAL_SEEDS

rl_zoo3 = pytest.importorskip("rl_zoo3")

IRB, PUMA = "fpgym/Irb140Polish-v0", "fpgym/PumaPolish-v0"
NAME = "fpgym-Irb140Polish-v0"  # the zoo's folder name for the id ("/" → "-")
CONF = REPO / "hyperparams" / "fpgym_sac.yml"


def zoo_train(folder: Path, *args: str, env_id: str = IRB) -> Path:
    """Runs ``python -m rl_zoo3.train`` (SAC, no evaluation, seed 0, one thread; the IRB140 polish id unless told)
    in a subprocess with its log folder in ``folder``; returns the run folder."""
    cmd = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        "--algo",
        "sac",
        "--env",
        env_id,
        "--eval-freq",
        "-1",
        "-f",
        str(folder / "logs"),
        "--seed",
        "0",
        "--num-threads",
        "1",
        "--device",
        "cpu",
        *args,
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    done = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    name = env_id.replace("/", "-")  # the zoo's folder name for the id
    run = folder / "logs" / "sac" / f"{name}_1"
    assert (run / f"{name}.zip").is_file(), done.stdout[-3000:]
    return run


def test_the_hook_swaps_the_zoos_sac_and_td3_for_the_zero_warmup_variants() -> None:
    import rl_zoo3.utils
    from stable_baselines3 import SAC, TD3

    import fpgym.learn.zoo

    assert fpgym.learn.zoo.install() and fpgym.learn.zoo.install()  # idempotent
    for name, base in (("sac", SAC), ("td3", TD3)):
        cls = rl_zoo3.utils.ALGOS[name]
        assert cls._fpgym_zero_warmup and issubclass(cls, base) and cls.__mro__[1] is base


@pytest.mark.slow
def test_residual_run_from_the_shipped_hyperparameters(tmp_path: Path) -> None:
    import yaml
    from stable_baselines3 import SAC

    from fpgym.eval.runner import rollout
    from fpgym.learn.zoo import export, run_spec
    from fpgym.policies.saved_run import load_run
    from fpgym.wrappers import Residual

    shipped = yaml.safe_load(CONF.read_text())
    assert set(shipped) == set(fpgym.registered_ids())  # an entry for every id
    run = zoo_train(
        tmp_path, "--gym-packages", "fpgym.learn.zoo", "-conf", str(CONF), "-n", "300", "-params", "learning_starts:100"
    )  # 300 policy steps, 200 of them learning
    assert (run / NAME / "vecnormalize.pkl").is_file()  # observations normalised
    model = SAC.load(run / f"{NAME}.zip", device="cpu")
    assert model.num_timesteps >= 300
    residual = Residual(gym.make(IRB))
    assert model.observation_space.shape == residual.observation_space.shape != gym.make(IRB).observation_space.shape
    spec, _, _ = run_spec(str(run))
    assert (spec.env, spec.residual, spec.scale, spec.policy_period, spec.algo, spec.space) == (
        IRB,
        True,
        0.5,
        1,
        "sac",
        "task",
    )  # train.py's IRB140 defaults: the expert's own terms
    assert spec.reward_force_scale_n == 0.05
    assert spec.env_kwargs == {"randomize": "train"}
    path = export(str(run), str(tmp_path / "export"))
    policy = load_run(path)
    assert policy.spec is not None and policy.spec.obs_shape == model.observation_space.shape
    assert policy._norm is not None  # the zoo's VecNormalize statistics came along
    obs = np.zeros(model.observation_space.shape)
    assert np.array_equal(
        policy(obs), model.predict(np.clip((obs - policy._norm[0]) * policy._norm[1], -10, 10), deterministic=True)[0]
    )
    row, _ = rollout(IRB, path, EVAL_SEEDS[0], {"randomize": "test", "max_time_s": 1.0})
    assert row["policy"] == path and 0 < row["steps"] <= 34 and "success" in row


@pytest.mark.slow
@pytest.mark.parametrize("env_id, short", [(IRB, {"max_time_s": 0.5}), (PUMA, {"duration_s": 0.2, "ramp_s": 0.05})])
def test_plain_run_with_the_zoos_defaults(tmp_path: Path, env_id: str, short: dict[str, float]) -> None:
    """``python -m rl_zoo3.train --algo sac --env ID --gym-packages fpgym``, as the zoo's README runs any env."""
    from fpgym.eval.runner import rollout
    from fpgym.learn.zoo import export, run_spec

    run = zoo_train(tmp_path, "--gym-packages", "fpgym", "-n", "64", env_id=env_id)  # the zoo's own sac.yml
    spec, _, _ = run_spec(str(run))
    assert (spec.env, spec.residual, spec.scale, spec.policy_period, spec.observation) == (env_id, False, 1.0, 1, "env")
    path = export(str(run), str(tmp_path / "export"))
    assert not (tmp_path / "export" / "obs_norm.npz").exists()  # the zoo's default does not normalise
    row, _ = rollout(env_id, path, EVAL_SEEDS[0], short)
    assert row["policy"] == path and row["steps"] > 0 and "success" in row


def test_export_refuses_what_is_not_a_zoo_run(tmp_path: Path) -> None:
    from fpgym.learn.zoo import run_spec

    with pytest.raises(ValueError, match="not an rl_zoo3 run folder"):
        run_spec(str(tmp_path))
