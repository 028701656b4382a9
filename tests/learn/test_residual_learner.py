"""The residual learner (issue 40): its recipes, the critic's warm-up, the small exploration, the LayerNorm critic,
the acceptance gate and the curve criterion — each component tested to do what it says and to fail what it must."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch  # noqa: E402

from fpgym.learn import rl_training  # noqa: E402
from fpgym.learn.rl_training import TrainConfig, build_model, train  # noqa: E402
from fpgym.learn.validation import ValidationCurve, curve_holds, no_worse, worst_dip  # noqa: E402
from fpgym.residual.defaults import LEARNER, RECIPES  # noqa: E402

ENV = "fpgym/Irb140Polish-v0"
SHORT = {"max_time_s": 0.3}  # 10 link periods per episode


def _cfg(tmp_path: Path, **kw: Any) -> TrainConfig:
    base = dict(
        env=ENV,
        env_kwargs=dict(SHORT),
        timesteps=60,
        learning_starts=20,
        eval_episodes=1,
        eval_freq=1000,
        checkpoint_freq=1000,
        progress_bar=False,
        out=str(tmp_path / "run"),
    )
    return TrainConfig(**{**base, **kw})


def test_each_recipe_adds_one_component() -> None:
    names = list(RECIPES)
    assert names == ["plain", "warmup", "explore", "norm", "gated"] and LEARNER["recipe"] == "gated"
    assert not any(RECIPES["plain"].values())
    for before, after in zip(names, names[1:]):
        changed = [k for k in RECIPES[after] if RECIPES[after][k] != RECIPES[before][k]]
        assert len(changed) == 1, (before, after, changed)


def test_the_recipe_defaults_per_algorithm_and_is_refused_where_it_cannot_act(tmp_path: Path) -> None:
    assert _cfg(tmp_path).recipe == "gated" and "recipe" in _cfg(tmp_path).defaulted
    assert _cfg(tmp_path, algo="ppo").recipe == "plain"
    with pytest.raises(ValueError, match="recipe 'gated' is a residual learner's of SAC or TD3"):
        _cfg(tmp_path, algo="ppo", recipe="gated")
    with pytest.raises(ValueError, match="recipe"):
        _cfg(tmp_path, recipe="bold")
    with pytest.raises(ValueError, match="eval_episodes must be <= 10"):
        _cfg(tmp_path, eval_episodes=11)


@pytest.mark.parametrize("recipe", ["plain", "warmup"])
def test_the_critic_warmup_freezes_the_actor(tmp_path: Path, recipe: str) -> None:
    """With the warm-up (longer than the run) the actor's output layer is still the zero start's after 60 steps
    of updates from step 20; without it the actor has moved. The critic learns either way."""
    cfg = _cfg(tmp_path, recipe=recipe, critic_warmup=1000)
    assert cfg.actor_starts == (1020 if recipe == "warmup" else 20)
    train(cfg)
    weights = torch.load(tmp_path / "run" / "policy.pt", weights_only=True)
    moved = float(weights["actor.mu.weight"].abs().max())
    assert (moved == 0.0) if recipe == "warmup" else (moved > 0.0), moved


def test_small_exploration_sets_the_start_std_and_the_entropy_target(tmp_path: Path) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    for recipe, std in (("plain", LEARNER["init_std"]), ("explore", RECIPES["explore"]["explore_std"])):
        cfg = _cfg(tmp_path, recipe=recipe)
        venv = VecNormalize(DummyVecEnv([lambda: rl_training.make_env(cfg)]))
        model = build_model(cfg, venv)
        n = venv.action_space.shape[0]
        assert float(model.actor.log_std.bias[0].detach()) == pytest.approx(math.log(std))
        want = -float(n) if recipe == "plain" else n * 0.5 * math.log(2 * math.pi * math.e * std**2)
        assert float(model.target_entropy) == pytest.approx(want)
        assert model.warmup_noise == pytest.approx(std)
        venv.close()


def test_the_layernorm_critic_is_saved_and_loaded_by_name(tmp_path: Path) -> None:
    """A ``norm`` run's critics normalise every hidden layer; its run folder names the policy class, evaluate.py's
    loader rebuilds it strictly, and a run file naming another class is refused in one line."""
    from fpgym.policies.saved_run import RunFileError, load_run

    cfg = _cfg(tmp_path, recipe="norm", timesteps=30)
    train(cfg)
    run = tmp_path / "run"
    record = json.loads((run / "run.json").read_text())
    assert record["network"]["policy"] == "LayerNormCriticPolicy"
    policy = load_run(str(run / "model.zip"))
    norms = [m for m in policy.model.critic.modules() if isinstance(m, torch.nn.LayerNorm)]
    assert len(norms) == 2 * len(cfg.net_arch)  # two Q networks
    record["network"]["policy"] = "os.system"
    with pytest.raises(RunFileError, match="network cannot be built"):
        from fpgym.policies.saved_run import build_policy

        build_policy(record["network"], torch.load(run / "policy.pt", weights_only=True))


class _Actor(torch.nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(3))


class _Model:
    def __init__(self) -> None:
        from stable_baselines3.common.logger import Logger

        self.actor = _Actor()
        self.num_timesteps = 0
        self.logger = Logger(None, [])

    def get_vec_normalize_env(self) -> None:
        return None


def _gate(scores: list[dict[str, float]]) -> tuple[ValidationCurve, _Model]:
    """A gated curve over a stub model whose gate scores are ``scores`` in turn (curve points: 1 N)."""
    curve = ValidationCurve(None, 10, (1,), "train", gate_seeds=(2,), actor_starts=5)  # type: ignore[arg-type]
    model = _Model()
    curve.model, curve.num_timesteps = model, 0  # type: ignore[assignment]
    queue = list(scores)

    def score(seeds: Any, level: str) -> dict[str, float]:
        if seeds == (2,):
            return queue.pop(0)
        return {"episodes": 1.0, "force_err_rms_n": 1.0, "force_err_max_n": 1.0, "pos_err_max_m": 0.0, "success": 1.0}

    curve._score = score  # type: ignore[method-assign]
    return curve, model


def _s(e3: float, success: float = 1.0) -> dict[str, float]:  # (its e3 max = its e3 RMS)
    return {"episodes": 1.0, "force_err_rms_n": e3, "force_err_max_n": e3, "pos_err_max_m": 0.0, "success": success}


def test_the_gate_reverts_a_worse_candidate_and_deploys_a_better_one() -> None:
    curve, model = _gate([_s(1.0), _s(2.0), _s(0.5), _s(0.4, 0.8), _s(math.inf)])
    curve._on_training_start()  # step 0: the zero actor deployed; no gate episodes before the actor learns
    assert curve.deployed_score is None and curve.rows[0]["accepted"] != curve.rows[0]["accepted"]  # nan
    for step, w, kept in ((10, 1.0, 0.0), (20, 2.0, 2.0), (30, 3.0, 2.0), (40, 4.0, 2.0)):
        with torch.no_grad():
            model.actor.w.fill_(w)  # what training made of the actor
        curve.num_timesteps = step
        curve._check()
        assert float(model.actor.w[0].detach()) == kept, step  # worse, better, less success, diverged
    assert [r["accepted"] for r in curve.rows[1:]] == [0.0, 1.0, 0.0, 0.0]
    assert curve.deployed_score == _s(0.5)
    with torch.no_grad():
        model.actor.w.fill_(9.0)
    curve.deploy()
    assert float(model.actor.w[0].detach()) == 2.0


def test_without_the_gate_the_candidate_is_deployed() -> None:
    curve = ValidationCurve(None, 10, (1,), "train", actor_starts=0)  # type: ignore[arg-type]
    assert not curve.gated and no_worse(_s(1.0), _s(1.0)) and not no_worse(_s(1.01), _s(1.0))
    assert not no_worse(_s(0.5, 0.9), _s(1.0, 1.0))
    assert not no_worse({**_s(0.5), "force_err_max_n": 1.5}, _s(1.0))  # a lower RMS with a higher peak


def test_the_curve_criterion_fails_a_dip_and_passes_a_held_curve() -> None:
    """issue 40's "done when": no point worse than the base (step 0) by more than 1.2x in e3 RMS or 0.1 in
    success. A plain run's measured dip (docs/learning.md) fails it, a flat or improving curve passes."""
    base = {"timesteps": 0.0, "force_err_rms_n": 2.0, "success": 1.0}
    held = [
        base,
        {**base, "timesteps": 5.0, "force_err_rms_n": 2.3},
        {**base, "timesteps": 9.0, "force_err_rms_n": 1.5},
    ]
    dip = [base, {**base, "timesteps": 5.0, "force_err_rms_n": 9.0, "success": 0.6}, held[2]]
    assert curve_holds(held) and worst_dip(held) == pytest.approx((1.15, 0.0))
    assert not curve_holds(dip) and worst_dip(dip) == pytest.approx((4.5, 0.4))
    assert not curve_holds([base, {**base, "timesteps": 5.0, "success": 0.8}])
    assert not curve_holds([base, {**base, "timesteps": 5.0, "force_err_rms_n": math.inf}])


@pytest.mark.slow
def test_a_gated_run_writes_its_curve_and_plot_beside_it(tmp_path: Path) -> None:
    """A default-recipe run whose actor learns (no critic warm-up): its curve starts at the base, every point is
    a validation evaluation with the gate's decision, the curve is in the run folder, and the saved actor is the
    deployed one. (train.py draws it beside the run: tests/learn/test_train.py.)"""
    cfg = _cfg(tmp_path, env_kwargs={}, timesteps=60, critic_warmup=0, eval_freq=25, checkpoint_freq=30)
    summary = train(cfg)
    run = tmp_path / "run"
    rows = summary["curve"]
    assert [r["timesteps"] for r in rows] == [0.0, 25.0, 50.0, 60.0]
    assert all(r["accepted"] in (0.0, 1.0) for r in rows[1:]) and np.isnan(rows[0]["accepted"])
    assert (run / "learning_curve.csv").read_text().splitlines()[0].startswith("timesteps,env_steps,episodes")
    assert (run / "training_curve.csv").is_file()
    final = [r for r in summary["episodes"] if r["policy"] == "learned"][0]
    assert final["force_err_rms_n"] == pytest.approx(rows[-1]["force_err_rms_n"], rel=1e-6)  # the saved policy
    base = [r for r in summary["episodes"] if r["policy"] == "expert"][0]
    assert base["force_err_rms_n"] == pytest.approx(rows[0]["force_err_rms_n"], rel=1e-9)  # step 0: the base


@pytest.mark.slow
def test_a_gated_run_resumes_with_its_deployed_actor(tmp_path: Path) -> None:
    """A gated run that fails after a checkpoint keeps, in it, the actor the gate deployed (the model there is the
    candidate) and its curve; resumed, it continues both: the same curve points up to the checkpoint, the deployed
    actor restored, and the rest of the curve after it."""
    from faults import hook

    from fpgym.learn.rl_training import DEPLOYED_FILE

    cfg = _cfg(tmp_path, env_kwargs={}, timesteps=60, critic_warmup=0, eval_freq=25, checkpoint_freq=30)
    with pytest.raises(RuntimeError, match="injected fault"):
        train(cfg, hook=hook("seed=0:raise"))  # after the first checkpoint (step 30)
    state = tmp_path / "run.partial" / "checkpoints" / "state_30"
    assert (state / DEPLOYED_FILE).is_file()
    kept = json.loads((state / "state.json").read_text())["validation"]
    assert [r["timesteps"] for r in kept["rows"]] == [0.0, 25.0] and kept["deployed_score"] is not None
    summary = train(cfg, resume=True)
    assert summary["start_step"] == 30
    rows = summary["curve"]
    assert [r["timesteps"] for r in rows] == [0.0, 25.0, 50.0, 60.0]
    for got, want in zip(rows[:2], kept["rows"]):
        np.testing.assert_equal(got, want)  # the kept points (nan equal to nan)
    final = [r for r in summary["episodes"] if r["policy"] == "learned"][0]
    assert final["force_err_rms_n"] == pytest.approx(rows[-1]["force_err_rms_n"], rel=1e-6)
