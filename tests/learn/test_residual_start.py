"""A residual starts at the expert: the untrained policy's deterministic action is exactly zero, its exploration
small, and a run shorter than ``learning_starts`` scores as the expert on every residual-capable id (issue 20);
the training envs' seeds and the end-of-run scorecards' stay off the protocol's reporting seeds."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import per_id

import fpgym
from fpgym.eval.protocol import EVAL_SEEDS, VALIDATION_SEEDS

pytest.importorskip("stable_baselines3")

RESIDUAL_IDS = (
    "fpgym/PumaPolish-v1",
    "fpgym/PumaDeburr-v1",
    "fpgym/PumaInsert-v1",
    "fpgym/PumaCurved-v1",
    "fpgym/Irb140Polish-v1",
    "fpgym/Irb140Deburr-v1",
    "fpgym/Irb140Insert-v1",
    "fpgym/Irb140Curved-v1",
)
SEED = 12_345  # neither an evaluation nor a validation seed


def _model(env_id: str, algo: str, out: Path, residual: bool = True):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from fpgym.learn.rl_training import TrainConfig, _env_fn, build_model

    cfg = TrainConfig(env=env_id, algo=algo, residual=residual, out=str(out))  # its TensorBoard logs go there
    venv = VecNormalize(DummyVecEnv([_env_fn(cfg, 0)]))
    return build_model(cfg, venv), venv


def test_every_residual_capable_id_is_listed() -> None:
    assert set(RESIDUAL_IDS) == set(fpgym.registration.latest_ids())  # the newest version of each (-v0: the same)


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_the_untrained_residual_is_exactly_zero(algo: str, tmp_path: Path) -> None:
    import torch

    from fpgym.learn.rl_training import RESIDUAL_INIT_STD
    from fpgym.residual.defaults import LEARNER, RECIPES

    model, venv = _model("fpgym/PumaPolish-v0", algo, tmp_path)
    obs = np.random.default_rng(0).standard_normal((64, *venv.observation_space.shape)).astype(np.float32)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (64, 6) and not action.any()
    with torch.no_grad():
        if algo == "sac":  # the initial exploration: the default recipe's 0.05 of the authority, not SB3's ≈ 0.65
            sampled = model.actor(torch.as_tensor(obs).repeat(200, 1), deterministic=False).numpy()
            assert model.warmup_noise == RECIPES[LEARNER["recipe"]]["explore_std"] == 0.05
            assert sampled.std() == pytest.approx(model.warmup_noise, rel=0.05)
        elif algo == "td3":
            assert not model.actor_target(torch.as_tensor(obs)).numpy().any()
        else:
            assert np.allclose(model.policy.log_std.exp().numpy(), RESIDUAL_INIT_STD)
    scratch, venv = _model("fpgym/PumaPolish-v0", algo, tmp_path, residual=False)  # from scratch: SB3's initialisation
    obs = np.random.default_rng(0).standard_normal((64, *venv.observation_space.shape)).astype(np.float32)
    assert scratch.predict(obs, deterministic=True)[0].any()


def test_training_envs_are_reset_with_their_own_seeds(tmp_path: Path) -> None:
    """SB3 reseeds a vector env with ``seed + rank`` at the first reset of ``learn()``; build_model sets the
    training seeds again, far from the evaluation and validation seeds."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from fpgym.learn.rl_training import TrainConfig, _env_fn, build_model, train_env_seed

    cfg = TrainConfig(env="fpgym/Irb140Polish-v0", seed=3, out=str(tmp_path), learning_starts=100)
    venv = VecNormalize(DummyVecEnv([_env_fn(cfg, 0), _env_fn(cfg, 1)]))
    build_model(cfg, venv).learn(2)
    assert [env.unwrapped.np_random_seed for env in venv.venv.envs] == [train_env_seed(3, 0), train_env_seed(3, 1)]
    training = {train_env_seed(seed, rank) for seed in range(1_000) for rank in range(64)}
    assert not training & (set(EVAL_SEEDS) | set(VALIDATION_SEEDS))


@pytest.mark.parametrize("env_id", per_id(RESIDUAL_IDS, fast=("fpgym/Irb140Polish-v1",)))  # a training run per id
def test_a_run_shorter_than_learning_starts_scores_as_the_expert(env_id: str, tmp_path: Path) -> None:
    """Trained for fewer policy steps than ``learning_starts`` (train.py's defaults otherwise), the model's e3 RMS
    on the nominal env is the expert's (within 5 %; in fact bit-identical, and so is its mean force error); the
    same model with its mean layer's bias set to −2 by hand is not — the comparison can fail.

    What the bias must move: a constant residual changes the force the expert applies (the PUMA's voltages, the
    IRB140's force set point and pose), so the mean force error moves by more than 5 % of the expert's e3 RMS
    (measured: by 1.1× to 80× of it, on every id, on MuJoCo 4.1 and 4.2). The e3 RMS itself need not move by
    5 %: on Irb140Insert it is set by how long the peg creeps along the walls, and the bias moved it by −20 % on
    MuJoCo 4.1 but by +1.7 % on 4.2 (docs/versioning.md, "Engine versions")."""
    import torch

    from fpgym.eval.runner import rollout
    from fpgym.learn.rl_training import TrainConfig, train
    from fpgym.policies.saved_run import RUN_FILE, WEIGHTS_FILE, sha256

    out = tmp_path / "run"
    summary = train(
        TrainConfig(
            env=env_id,
            timesteps=40,
            learning_starts=2_000,
            eval_episodes=1,
            eval_freq=1_000,
            checkpoint_freq=1_000,
            progress_bar=False,
            out=str(out),
        )
    )
    assert [r["seed"] for r in summary["episodes"]] == [VALIDATION_SEEDS[0]] * 2
    assert json.loads((out / "scorecards.json").read_text())["episodes"][0]["seed"] == VALIDATION_SEEDS[0]
    with open(out / "learning_curve.csv", encoding="utf-8") as f:
        first = next(csv.DictReader(f))  # step 0: the untrained residual's episodes, i.e. the expert's
    level = fpgym.registration.headline_level(env_id)
    expert_first, _ = rollout(env_id, "expert", VALIDATION_SEEDS[0], {"randomize": level})
    assert float(first["timesteps"]) == 0.0
    assert float(first["force_err_rms_n"]) == pytest.approx(expert_first["force_err_rms_n"], rel=1e-5)
    nominal = {"randomize": "none"}
    expert, _ = rollout(env_id, "expert", SEED, nominal)
    learned, _ = rollout(env_id, str(out / "model.zip"), SEED, nominal)
    e3, e3_expert = learned["force_err_rms_n"], expert["force_err_rms_n"]
    assert abs(e3 - e3_expert) <= 0.05 * e3_expert, (e3, e3_expert)
    assert e3 == e3_expert and learned["steps"] == expert["steps"]
    assert learned["force_mean_err_n"] == expert["force_mean_err_n"]
    weights = torch.load(out / WEIGHTS_FILE, weights_only=True)
    weights["actor.mu.bias"].fill_(-2.0)  # a mean layer that is not zero: the residual acts (a ≈ −0.96)
    torch.save(weights, out / WEIGHTS_FILE)
    record = json.loads((out / RUN_FILE).read_text())
    record["files"][WEIGHTS_FILE] = sha256((out / WEIGHTS_FILE).read_bytes())  # vouched for by hand
    (out / RUN_FILE).write_text(json.dumps(record))
    biased, _ = rollout(env_id, str(out / "model.zip"), SEED, nominal)
    shift = biased["force_mean_err_n"] - expert["force_mean_err_n"]
    assert abs(shift) > 0.05 * e3_expert, (biased["force_mean_err_n"], expert["force_mean_err_n"], e3_expert)
