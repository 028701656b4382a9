"""Residual spaces (issue 21): the expert says what a residual policy may correct, in its own terms; the wrapper
asks it. On the IRB140 the default space corrects the thesis controller's force set point, position, orientation
and gains: uniform random residuals at its default authority keep the expert's success, at its largest they do
not; every dimension reaches the controller in its documented unit; the PUMA keeps its additive space; bad
spaces and scales are refused in one line; train.py takes per-robot defaults."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from conftest import ENV_IDS, per_id

import fpgym
from fpgym.residual.space import INSERT_SPACE, PUMA_TASK_SPACE, SURFACE_FEED_SPACE, SURFACE_SPACE, ResidualSpace
from fpgym.wrappers import Residual, Scorecard

IRB_IDS = [env_id for env_id in ENV_IDS if "Irb140" in env_id]
PUMA_IDS = [env_id for env_id in ENV_IDS if "Puma" in env_id]


def _episode(env_id: str, seed: int, scale: float | None, actions: str = "random", **kwargs: object) -> dict:
    """One ``train``-level episode under residuals (``"random"``: uniform in [-1, 1] per policy step; ``"zero"``),
    its scorecard."""
    env = Residual(Scorecard(gym.make(env_id, randomize="train", **kwargs)), scale=scale)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    while True:
        if actions == "random":
            a = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        else:
            a = np.zeros(env.action_space.shape, dtype=np.float32)
        _, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            return info["scorecard"]


@pytest.mark.parametrize("env_id", per_id(IRB_IDS))
def test_the_irb140_expert_offers_its_own_terms_first(env_id: str) -> None:
    env = Residual(gym.make(env_id))
    space = env.residual_space
    assert space.name == "task" and not space.additive and space.default_scale == env.scale == 1.0
    assert space is (INSERT_SPACE if "Insert" in env_id else SURFACE_SPACE)
    assert env.action_space.shape == (space.size,) and len(space.units) == space.size
    joints = Residual(gym.make(env_id), space="action")
    assert joints.residual_space.additive and joints.action_space.shape == (6,) and joints.scale == 3e-4


@pytest.mark.parametrize("env_id", per_id([i.replace("-v1", "-v0") for i in IRB_IDS]))
def test_random_residuals_at_the_default_scale_keep_the_experts_success(env_id: str) -> None:
    """On the ``-v0`` ``train`` level, where the expert succeeds (the default authority was set there; the ``-v1``
    train level holds workpieces where the expert itself fails, by design)."""
    for seed in (0, 1, 2):
        assert _episode(env_id, seed, None, "zero")["success"]  # the expert succeeds there
        assert _episode(env_id, seed, None)["success"], seed  # and so do random corrections at the default scale


@pytest.mark.parametrize("env_id", per_id([i.replace("-v1", "-v0") for i in IRB_IDS]))
def test_random_residuals_at_the_largest_scale_break_it(env_id: str) -> None:
    """The bound above can fail: at the space's largest authority random corrections fail every episode."""
    largest = Residual(gym.make(env_id)).residual_space.max_scale
    assert not any(_episode(env_id, seed, largest)["success"] for seed in (0, 1, 2))


@pytest.mark.parametrize("env_id", per_id(IRB_IDS))
def test_every_dimension_reaches_the_controller(env_id: str) -> None:
    """A constant correction along one dimension changes the joint targets the expert sends."""

    def targets(a: np.ndarray) -> np.ndarray:
        env = Residual(gym.make(env_id, randomize="none"), observation="env")
        obs, _ = env.reset(seed=0)
        out = []
        for _ in range(250):  # through the contact and into the task motion (or the hole)
            obs, _, terminated, truncated, _ = env.step(a)
            out.append(obs[:6])
            if terminated or truncated:
                break
        return np.array(out)

    space = Residual(gym.make(env_id)).residual_space
    zero = targets(np.zeros(space.size, dtype=np.float32))
    for i, name in enumerate(space.dims):
        pushed = targets(np.eye(space.size, dtype=np.float32)[i])
        n = min(len(pushed), len(zero))
        assert np.abs(pushed[:n] - zero[:n]).max() > 1e-7, name


IRB_SURFACE_V0 = [i.replace("-v1", "-v0") for i in IRB_IDS if "Insert" not in i]


@pytest.mark.parametrize("env_id", per_id(IRB_IDS))
def test_the_feed_space_is_offered_on_the_surfaces_only(env_id: str) -> None:
    if "Insert" in env_id:
        with pytest.raises(ValueError, match="offers no residual space 'task-feed'"):
            Residual(gym.make(env_id), space="task-feed")
        return
    env = Residual(gym.make(env_id), space="task-feed")
    assert env.residual_space is SURFACE_FEED_SPACE and env.action_space.shape == (4,) and env.scale == 1.0
    assert SURFACE_FEED_SPACE.dims[:3] == SURFACE_SPACE.dims and SURFACE_FEED_SPACE.units[:3] == SURFACE_SPACE.units


def _space_episode(env: gym.Env, seed: int, a: np.ndarray | None = None) -> dict:
    """One episode of a residual env from reset ``seed``: uniform random residuals per policy step (``a=None``) or
    held at ``a``; its scorecard."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    while True:
        act = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32) if a is None else a
        _, _, terminated, truncated, info = env.step(act)
        if terminated or truncated:
            return info["scorecard"]


def _feed_episode(env_id: str, seed: int, scale: float, **kwargs: Any) -> dict:
    """One episode over the default expert in its ``"task-feed"`` space, random residuals; its scorecard."""
    return _space_episode(Residual(Scorecard(gym.make(env_id, **kwargs)), space="task-feed", scale=scale), seed)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", per_id(IRB_SURFACE_V0))
def test_random_feed_residuals_keep_success_at_the_default_and_break_it_at_the_largest(env_id: str) -> None:
    """The ``"task-feed"`` authorities (``"irb140.feed"``), on the ``-v0`` ``train`` level as the surface space's."""
    assert all(_feed_episode(env_id, s, 1.0, randomize="train")["success"] for s in (0, 1, 2))
    assert not any(_feed_episode(env_id, s, 4.0, randomize="train")["success"] for s in (0, 1, 2))


def test_the_feed_offset_carries_the_tool_past_a_stall() -> None:
    """What the handle is for: on an ``ood-far`` workpiece 17x stiffer with 2.8x the friction (evaluation seed
    20005) ``adaptive-stiffness`` stalls short of the path's end and times out; held at +0.5 mm along the feed
    (a = +1 on ``feed_offset_m``, scale 1) it completes the path. Zero is the base, bit for bit."""
    kwargs = {"randomize": "ood-far"}

    def run(a: list[float]) -> dict:
        env = Residual(Scorecard(gym.make("fpgym/Irb140Polish-v1", **kwargs)), "adaptive-stiffness", space="task-feed")
        env.reset(seed=20005)
        while True:
            _, _, terminated, truncated, info = env.step(np.asarray(a, dtype=np.float32))
            if terminated or truncated:
                return info["scorecard"]

    from fpgym.eval.runner import rollout

    base, _ = rollout("fpgym/Irb140Polish-v1", "adaptive-stiffness", 20005, kwargs)
    zero, pushed = run([0.0, 0.0, 0.0, 0.0]), run([0.0, 0.0, 0.0, 1.0])
    assert not base["success"] and zero["force_err_rms_n"] == base["force_err_rms_n"] and not zero["success"]
    assert pushed["success"] and pushed["steps"] < zero["steps"]


def test_the_force_set_point_correction_is_in_newtons() -> None:
    """Held at a = +1 (scale 1: +0.25 N), the force correction raises the force the probe holds during the task
    motion by 0.25 N (the PI integral removes the steady error), on the nominal Irb140Polish."""

    def mean_force(a0: float) -> float:
        env = Residual(gym.make("fpgym/Irb140Polish-v0", randomize="none"))
        env.reset(seed=0)
        forces = []
        while True:
            _, _, terminated, truncated, info = env.step(np.array([a0, 0.0, 0.0], dtype=np.float32))
            if info["phase"] == "task":
                forces.append(info["force_n"])
            if terminated or truncated:
                return float(np.mean(forces[len(forces) // 2 :]))  # the second half: settled

    assert mean_force(1.0) - mean_force(0.0) == pytest.approx(SURFACE_SPACE.units[0], abs=0.05)


@pytest.mark.parametrize("env_id", per_id(PUMA_IDS))
def test_the_puma_keeps_its_additive_space(env_id: str) -> None:
    """The PUMA expert offers its voltages first: ``clip(expert + scale·a)``, exactly as before; then its own
    terms (``"task"``: the force set point and the plan's depth)."""
    env = Residual(gym.make(env_id, duration_s=0.2, ramp_s=0.05), scale=0.05)
    assert env.residual_space.name == "action" and env.residual_space.additive
    task = Residual(gym.make(env_id, duration_s=0.2), space="task")
    assert task.residual_space is PUMA_TASK_SPACE and task.scale == 1.0 and task.action_space.shape == (2,)
    assert Residual(gym.make(env_id, duration_s=0.2)).scale == 0.03  # train.py's default authority
    expert = fpgym.make_expert(plain := gym.make(env_id, duration_s=0.2, ramp_s=0.05))
    obs_p, _ = plain.reset(seed=1)
    env.reset(seed=1)
    a = np.linspace(-1.0, 1.0, 6).astype(np.float32)
    for _ in range(20):
        obs_p, *_ = plain.step(np.minimum(np.maximum(expert(obs_p) + 0.05 * a, -1.0), 1.0))
        obs_r, *_ = env.step(a)
    assert np.array_equal(obs_r[env.policy_layout["env"]], obs_p)


def _puma_task_episode(seed: int, scale: float, a: np.ndarray | None = None) -> dict:
    """One PumaInsert-v1 ``train`` episode over ``expert-wrist`` in its ``"task"`` space, 100 Hz residuals: uniform
    random per policy step (``a=None``) or held at ``a``; its scorecard."""
    env = Residual(
        Scorecard(gym.make("fpgym/PumaInsert-v1", randomize="train", wrist_sensor=True)),
        expert="expert-wrist",
        space="task",
        scale=scale,
        policy_period=10,
    )
    return _space_episode(env, seed, a)


@pytest.mark.slow
def test_random_puma_task_residuals_keep_success_at_the_default_and_break_it_at_the_largest() -> None:
    """The PUMA's ``"task"`` authorities (``"puma.task"``), measured on the insertion: random corrections at the
    default keep every episode inserted; at the largest the first (a bottom 0.7 mm below the plan) fails."""
    seeds = (30000, 30001, 30002)
    assert all(_puma_task_episode(s, PUMA_TASK_SPACE.default_scale)["success"] for s in seeds)
    assert not _puma_task_episode(seeds[0], PUMA_TASK_SPACE.max_scale)["success"]


@pytest.mark.slow
def test_every_puma_task_dimension_reaches_the_controller() -> None:
    """Held at +1: the set point's +5 N raises the pressed force; the plan 1 mm deeper reaches the bottom sooner
    (the base's error on this episode is the force ramp rising in the air: it falls by more than half)."""
    zero = _puma_task_episode(30000, 1.0, np.zeros(2, dtype=np.float32))
    deeper = _puma_task_episode(30000, 1.0, np.array([0.0, 1.0], dtype=np.float32))
    harder = _puma_task_episode(30000, 1.0, np.array([1.0, 0.0], dtype=np.float32))
    assert deeper["force_err_rms_n"] < 0.5 * zero["force_err_rms_n"], (deeper, zero)
    assert harder["force_err_rms_n"] > zero["force_err_rms_n"]  # (it presses 5 N above the task's set point)


def test_a_plain_callable_offers_only_the_action() -> None:
    env = gym.make("fpgym/Irb140Polish-v0")
    expert = fpgym.make_expert(env)
    wrapped = Residual(env, expert=lambda obs: expert(obs))
    assert wrapped.residual_space.additive and wrapped.scale == 0.1
    with pytest.raises(ValueError, match="offers only 'action'"):
        Residual(env, expert=lambda obs: expert(obs), space="task")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"space": "joints"}, r"offers no residual space 'joints'; it offers \['action', 'task'\]"),
        ({"scale": -0.1}, r"scale must be in \[0, 2\]"),
        ({"scale": 2.5}, r"scale must be in \[0, 2\]"),
        ({"scale": float("nan")}, r"scale must be in"),
    ],
)
def test_bad_spaces_and_scales_are_refused_naming_them(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Residual(gym.make("fpgym/PumaPolish-v0"), **kwargs)
    with pytest.raises(ValueError, match=r"scale must be in \[0, 4\] for the 'task' residual space"):
        Residual(gym.make("fpgym/Irb140Insert-v0"), scale=4.5)


def test_a_space_is_data() -> None:
    space = ResidualSpace("x", ("a_n", "b_m"), (1.0, 2.0), 1.0, 2.0)
    assert space.size == 2 and not space.additive


def test_training_defaults_per_robot_interface() -> None:
    pytest.importorskip("stable_baselines3")
    from fpgym.learn.rl_training import TRAIN_DEFAULTS, TrainConfig
    from fpgym.learn.sweep import sweep_configs

    irb = TrainConfig(env="fpgym/Irb140Insert-v0")
    assert (irb.policy_period, irb.learning_starts, irb.timesteps, irb.train_freq, irb.space, irb.scale) == (
        1,
        1_000,
        20_000,
        1,
        "task",
        0.5,
    )  # half the space's default: fpgym.learn.rl_training.TRAIN_SCALES
    puma = TrainConfig(env="fpgym/PumaPolish-v0")
    assert (puma.policy_period, puma.learning_starts, puma.timesteps, puma.train_freq, puma.space, puma.scale) == (
        10,
        2_000,
        40_000,
        8,
        "action",
        0.03,
    )
    assert TrainConfig(env="fpgym/Irb140Polish-v0", space="action").scale == 3e-4
    assert TrainConfig(env="fpgym/Irb140Polish-v0", policy_period=3).policy_period == 3  # given: kept
    runs = sweep_configs(puma, {"env": ["fpgym/PumaPolish-v0", "fpgym/Irb140Polish-v0"]})
    assert [(c.policy_period, c.scale, c.space) for c in runs] == [(10, 0.03, "action"), (1, 0.5, "task")]
    assert set(TRAIN_DEFAULTS) == {"drives", "link"}
    assert (
        irb.run_spec().space == "task"
        and TrainConfig(env="fpgym/Irb140Polish-v0", residual=False).run_spec().space == "action"
    )


@pytest.mark.parametrize(
    "args, message",
    [
        (["--env", "fpgym/PumaPolish-v0", "--space", "joints"], "offers no residual space 'joints'"),
        (["--env", "fpgym/Irb140Polish-v0", "--scale", "5"], "scale must be in [0, 4]"),
    ],
)
def test_train_py_refuses_bad_spaces_and_scales_in_one_line(args: list[str], message: str, tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    from conftest import run_main

    done = run_main("train.py", *args, "--out", str(tmp_path / "run"), check=False)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "run").exists()


def test_the_reward_force_scale_reaches_the_reward() -> None:
    """``ResidualReward.force_scale_n`` divides the force error of the reward's force term (x = err / scale): at a
    tenth of the task's scale the quadratic term is 100× larger on the same rollout; a bad one is refused."""
    from fpgym.wrappers import ResidualReward

    def force_term(weights: ResidualReward) -> float:
        env = Residual(gym.make("fpgym/Irb140Polish-v0", randomize="none"), weights=weights)
        env.reset(seed=0)
        total = 0.0
        for _ in range(200):  # the approach, the contact and the first of the task motion
            _, _, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
            total += info["residual_reward_force"]
            if terminated or truncated:
                break
        return total

    task = force_term(ResidualReward())  # the task's 0.5 N
    fine = force_term(ResidualReward(force_scale_n=0.05))
    assert fine < task < 0 and fine / task > 10  # (100× where |err| < 0.05 N, less where huber is linear)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="force_scale_n"):
            Residual(gym.make("fpgym/Irb140Polish-v0"), weights=ResidualReward(force_scale_n=bad))
    pytest.importorskip("stable_baselines3")
    from fpgym.eval.run_env import make_run_env
    from fpgym.learn.rl_training import TrainConfig

    cfg = TrainConfig(env="fpgym/Irb140Polish-v0")
    assert cfg.reward_force_scale_n == 0.05 and TrainConfig().reward_force_scale_n is None
    assert make_run_env(cfg.run_spec())._force_scale == 0.05  # the training env's reward uses it


ZOO_FILES = ("fpgym_sac.yml", "fpgym_td3.yml", "fpgym_ppo.yml")


def _zoo_entries(name: str) -> dict[str, Any]:
    yaml = pytest.importorskip("yaml")
    from conftest import REPO

    with (REPO / "hyperparams" / name).open(encoding="utf-8") as f:
        return yaml.safe_load(f)


def zoo_disagreements(name: str, entries: dict[str, Any]) -> list[str]:
    """What a zoo hyperparameter file says otherwise than the defaults table (fpgym.residual.defaults), per id."""
    import ast

    from fpgym.registration import interface_kind
    from fpgym.residual.defaults import AUTHORITY, LEARNER, TRAINING

    out = []
    algo = name.split("_")[1].split(".")[0]
    for env_id in fpgym.registered_ids():
        if env_id not in entries:
            out.append(f"{name}: no entry for {env_id}")
            continue
        e = entries[env_id]
        kind = interface_kind(env_id)
        t = TRAINING[kind]
        residual = next(
            w["fpgym.wrappers.Residual"]
            for w in e["env_wrapper"]
            if isinstance(w, dict) and "fpgym.wrappers.Residual" in w
        )
        space = residual.get("space", "action")
        default = (
            AUTHORITY["puma.action"]
            if kind == "drives"
            else AUTHORITY["irb140.action"]
            if space == "action"
            else AUTHORITY["irb140.insert" if "Insert" in env_id else "irb140.surface"]
        ).default
        want = {
            "n_timesteps": t["timesteps"],
            "policy_period": t["policy_period"],
            "scale": t["scale"].get(space, default),
            "force_scale_n": t["reward_force_scale_n"],
            "net_arch": list(LEARNER["net_arch"]),
            "eval_freq": LEARNER["eval_freq"],
            "gamma": LEARNER["gamma"],
            "learning_rate": LEARNER["learning_rate"],
        }
        got = {
            "n_timesteps": e["n_timesteps"],
            "policy_period": residual.get("policy_period", 1),
            "scale": residual.get("scale"),
            "force_scale_n": residual.get("weights", {}).get("force_scale_n"),
            "net_arch": ast.literal_eval(e["policy_kwargs"].removeprefix("dict(net_arch=").removesuffix(")")),
            "eval_freq": e["callback"][0]["fpgym.learn.rl_training.LearningCurve"]["eval_freq"],
            "gamma": e["gamma"],
            "learning_rate": e["learning_rate"],
        }
        if algo == "ppo":
            want.update(
                n_steps=LEARNER["ppo_n_steps"], n_epochs=LEARNER["ppo_n_epochs"], batch_size=LEARNER["batch_size"]
            )
            got.update(n_steps=e["n_steps"], n_epochs=e["n_epochs"], batch_size=e["batch_size"])
        else:
            want.update(
                learning_starts=t["learning_starts"],
                train_freq=t["train_freq"],
                batch_size=LEARNER["batch_size"],
                buffer_size=LEARNER["buffer_size"],
                gradient_steps=LEARNER["gradient_steps"],
            )
            got.update(
                {k: e[k] for k in ("learning_starts", "train_freq", "batch_size", "buffer_size", "gradient_steps")}
            )
            if algo == "td3":
                want["noise_std"], got["noise_std"] = LEARNER["init_std"], e["noise_std"]
        out += [f"{name}: {env_id} {k} = {got[k]!r}, the table's {want[k]!r}" for k in want if got[k] != want[k]]
    return out


@pytest.mark.parametrize("name", ZOO_FILES)
def test_the_zoo_files_say_what_the_defaults_table_says(name: str) -> None:
    """Every registered id has an entry in each zoo file, with the defaults table's training settings
    (fpgym.residual.defaults: TRAINING, AUTHORITY, LEARNER) — the YAML is the zoo's copy of train.py's defaults."""
    assert zoo_disagreements(name, _zoo_entries(name)) == []


def test_the_zoo_check_fails_on_a_file_that_disagrees() -> None:
    """Both halves: a changed scale, a changed period and a missing id are each named."""
    entries = _zoo_entries("fpgym_sac.yml")
    bad = {k: v for k, v in entries.items() if k != "fpgym/PumaInsert-v0"}
    bad["fpgym/Irb140Polish-v0"] = {
        **entries["fpgym/Irb140Polish-v0"],
        "n_timesteps": 1,
        "env_wrapper": [
            {
                "fpgym.wrappers.Residual": {
                    "space": "task",
                    "scale": 0.9,
                    "policy_period": 1,
                    "weights": {"force_scale_n": 0.05},
                }
            }
        ],
    }
    found = zoo_disagreements("fpgym_sac.yml", bad)
    assert any("no entry for fpgym/PumaInsert-v0" in f for f in found)
    assert any("Irb140Polish-v0 scale = 0.9, the table's 0.5" in f for f in found)
    assert any("Irb140Polish-v0 n_timesteps = 1, the table's 20000" in f for f in found), found
