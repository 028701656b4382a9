"""Residual imitation (docs/demonstrations.md, "A residual teacher"): a residual policy acting on the bare env
(:class:`fpgym.residual.observation.ExpertCorrected`) is the residual wrapper's policy, value for value; a BC file
that records a residual acts through it; behaviour cloning and DAgger of a saved residual run
(:func:`fpgym.learn.dagger.run_residual`, ``baselines/dagger.py --teacher-run``) and what they refuse."""

from __future__ import annotations

import json
import os
import shutil
import zipfile

import gymnasium as gym
import numpy as np
import pytest
from conftest import run_main, run_python

import fpgym  # noqa: F401
from fpgym.experts import make_expert
from fpgym.policies.bc_policy import BCPolicy, residual_of
from fpgym.residual.corrector import Corrector
from fpgym.residual.observation import ExpertCorrected
from fpgym.wrappers import Residual, Scorecard

CASES = [
    ("fpgym/PumaPolish-v0", {"wrist_sensor": True, "randomize": "train", "duration_s": 1.0}, 10, None, None, 3),
    ("fpgym/Irb140Polish-v0", {"randomize": "train"}, 1, None, 2.0, 1),
    ("fpgym/Irb140Polish-v0", {"randomize": "train"}, 2, "action", None, 0),
]


def _wobble(n: int):
    """A deterministic residual policy that moves (not zero): a function of the policy observation."""
    return lambda o: np.tanh(np.sin(np.arange(n) + o[:n].sum() * 7.0)).astype(np.float32)


@pytest.mark.parametrize("env_id,kwargs,period,space,scale,history", CASES)
def test_expert_corrected_is_the_residual_wrappers_policy(env_id, kwargs, period, space, scale, history):
    """The same residual policy, in the wrapper and as ExpertCorrected on the bare env (every setting: period,
    space, authority, history): the same policy observations at every policy step and the same scorecard, bit for
    bit."""
    wrapped = Residual(
        Scorecard(gym.make(env_id, **kwargs)), policy_period=period, space=space, scale=scale, history=history
    )
    policy = _wobble(wrapped.action_space.shape[0])
    obs, _ = wrapped.reset(seed=3)
    seen = [obs]
    while True:
        obs, _, terminated, truncated, info = wrapped.step(policy(obs))
        seen.append(obs)
        if terminated or truncated:
            break
    env = Scorecard(gym.make(env_id, **kwargs))
    corrected = ExpertCorrected(env, policy, make_expert(env), scale, space, period, history)
    corrected.check(env)
    obs, _ = env.reset(seed=3)
    built = []
    while True:
        action = corrected(obs)
        if corrected.decided:
            built.append(corrected.last_policy_obs)
        obs, _, terminated, truncated, info2 = env.step(action)
        if terminated or truncated:
            break
    assert len(built) == len(seen) - 1 and np.array_equal(np.array(built), np.array(seen[:-1]))
    assert _same(info["scorecard"], info2["scorecard"])


def _same(a: dict, b: dict) -> bool:
    """Equal scorecards (NaN equal to NaN)."""
    return a.keys() == b.keys() and all(a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]) for k in a)


def test_zero_residual_is_the_expert():
    env_id, kwargs = "fpgym/Irb140Polish-v0", {"randomize": "train"}
    cards = []
    for corrected in (False, True):
        env = Scorecard(gym.make(env_id, **kwargs))
        expert = make_expert(env)
        act = ExpertCorrected(env, lambda o: np.zeros(expert.residual_space().size), expert) if corrected else expert
        obs, _ = env.reset(seed=5)
        while True:
            obs, _, terminated, truncated, info = env.step(act(obs))
            if terminated or truncated:
                break
        cards.append(info["scorecard"])
    assert _same(cards[0], cards[1])


def test_expert_corrected_refuses_bad_residuals_and_settings():
    env = gym.make("fpgym/Irb140Polish-v0")
    expert = make_expert(env)
    with pytest.raises(ValueError, match="policy_period"):
        ExpertCorrected(env, lambda o: 0, expert, policy_period=0)
    with pytest.raises(ValueError, match="scale must be in"):
        ExpertCorrected(env, lambda o: 0, expert, scale=1e9)
    with pytest.raises(ValueError, match="offers no residual space"):
        ExpertCorrected(env, lambda o: 0, expert, space="nope")
    obs, _ = env.reset(seed=0)
    for bad in (np.full(expert.residual_space().size, np.nan), np.zeros(2)):
        with pytest.raises(ValueError, match="residual policy gave"):
            ExpertCorrected(env, lambda o, bad=bad: bad, expert)(obs)
    with pytest.raises(ValueError, match="corrects the expert of the env it was built for"):
        ExpertCorrected(env, lambda o: 0, expert).check(gym.make("fpgym/Irb140Polish-v0"))
    assert Corrector(expert, None, None, 6).scale == expert.residual_space().default_scale


RECORD = {"expert": "expert", "space": "task", "scale": 0.5, "policy_period": 1, "history": 3}


@pytest.mark.parametrize(
    "change,match",
    [
        ({"residual": [1, 2]}, "must be a record"),
        ({"residual": {**RECORD, "extra": 1}}, "must be a record"),
        ({"residual": {**RECORD, "scale": float("nan")}}, "scale must be a finite"),
        ({"residual": {**RECORD, "scale": -1}}, "scale must be a finite"),
        ({"residual": {**RECORD, "policy_period": 0}}, "policy_period must be a whole number"),
        ({"residual": {**RECORD, "history": 101}}, "history must be a whole number"),
        ({"residual": {**RECORD, "expert": 3}}, "by name"),
        ({"history": 2}, "'observation' must be 'policy' with the residual's expert and history"),
        ({"observation": "env"}, "'observation' must be 'policy'"),
    ],
)
def test_residual_record_refused(change, match):
    info = {"observation": "policy", "expert": "expert", "history": 3, "residual": dict(RECORD), **change}
    with pytest.raises(ValueError, match=match):
        residual_of(info)


def _zero_residual_file(path: str, env_id: str = "fpgym/Irb140Polish-v0", size: int = 0) -> str:
    """A BC residual file whose network outputs exactly zero, for ``env_id``'s policy observation."""
    env = gym.make(env_id)
    wrapped = Residual(env)
    n_obs, n_act = wrapped.observation_space.shape[0], wrapped.action_space.shape[0]
    layers = [(np.zeros((n_obs, 8)), np.zeros(8)), (np.zeros((8, n_act)), np.zeros(n_act))]
    info = {
        "env_id": env_id,
        "env_kwargs": {},
        "observation": "policy",
        "expert": "expert",
        "history": 3,
        "residual": {
            "expert": "expert",
            "space": wrapped.residual_space.name,
            "scale": wrapped.scale,
            "policy_period": 1,
            "history": 3,
        },
    }
    policy = BCPolicy(
        layers,
        np.zeros(n_obs),
        np.ones(n_obs),
        np.zeros(n_act),
        np.ones(n_act),
        -np.ones(n_act),
        np.ones(n_act),
        info=info,
    )
    return policy.save(path)


def test_a_residual_bc_file_acts_through_expert_corrected_and_a_tampered_one_is_refused(tmp_path):
    from fpgym.eval.runner import rollout
    from fpgym.policies.registry import make_policy

    path = _zero_residual_file(str(tmp_path / "zero.npz"))
    env = gym.make("fpgym/Irb140Polish-v0")
    assert isinstance(make_policy(path, env, 0), ExpertCorrected)
    row, _ = rollout("fpgym/Irb140Polish-v0", path, 7, {"randomize": "train"})
    expert_row, _ = rollout("fpgym/Irb140Polish-v0", "expert", 7, {"randomize": "train"})
    assert {k: row[k] for k in ("success", "force_err_rms_n", "pos_err_max_m")} == {
        k: expert_row[k] for k in ("success", "force_err_rms_n", "pos_err_max_m")
    }
    with zipfile.ZipFile(path) as z:
        arrays = {name: z.read(name) for name in z.namelist()}
    meta = json.loads(np.load(path, allow_pickle=False)["meta"].item())
    meta["info"]["residual"]["policy_period"] = -4
    bad = str(tmp_path / "bad.npz")
    with zipfile.ZipFile(bad, "w") as z:
        for name, data in arrays.items():
            if name != "meta.npy":
                z.writestr(name, data)
        import io

        buf = io.BytesIO()
        np.save(buf, np.array(json.dumps(meta)))
        z.writestr("meta.npy", buf.getvalue())
    with pytest.raises(ValueError, match=r"bad\.npz: 'residual' policy_period"):
        BCPolicy.load(bad)


def test_residual_dagger_of_a_saved_run(tiny_run, tmp_path):
    """Round 0 clones the run's demonstrations, round 1 labels the student's own policy steps (one teacher query
    each); every round is a residual file over the run's expert that the registry builds as ExpertCorrected."""
    pytest.importorskip("torch")
    from fpgym.learn.bc_training import BCConfig
    from fpgym.learn.dagger import DAggerConfig, run_residual
    from fpgym.policies.registry import make_policy

    out = str(tmp_path / "dagger")
    config = DAggerConfig(rounds=1, episodes=1, seed0=500, bc=BCConfig(steps=20, hidden=(16,)))
    policy = run_residual(str(tiny_run), config, demos=1, out_dir=out)
    log = policy.info["dagger"]
    assert sorted(os.listdir(out)) == ["round0.npz", "round1.npz"]
    run = json.loads((tiny_run / "run.json").read_text())
    assert policy.info["residual"] == {
        "expert": run["expert"],
        "space": run["space"],
        "scale": run["scale"],
        "policy_period": run["policy_period"],
        "history": run["history"],
    }
    steps = [r["steps"][0] for r in log["rounds"]]
    period = run["policy_period"]
    assert log["initial_transitions"] == -(-steps[0] // period)  # one row per policy step
    assert log["expert_queries"] == -(-steps[1] // period) == policy.info["transitions"] - log["initial_transitions"]
    assert [r["seeds"] for r in log["rounds"]] == [[500], [501]]
    loaded = BCPolicy.load(os.path.join(out, "round1.npz"))
    env = gym.make(run["env"], **run["env_kwargs"])
    assert isinstance(make_policy(os.path.join(out, "round1.npz"), env, 0), ExpertCorrected)
    assert loaded.info["teacher"] == os.path.abspath(str(tiny_run))
    with pytest.raises(ValueError, match="evaluation seeds"):
        run_residual(str(tiny_run), DAggerConfig(rounds=1, episodes=1, seed0=19_999), demos=1, out_dir=out)
    with pytest.raises(ValueError, match="demos must be"):
        run_residual(str(tiny_run), config, demos=0, out_dir=out)


def test_dagger_teacher_run_refusals(tiny_run, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(tiny_run, broken)
    (broken / "policy.pt").write_bytes(b"tampered")
    result = run_main(
        "baselines/dagger.py", "--teacher-run", str(broken), "--no-eval", "--out", str(tmp_path / "o"), check=False
    )
    assert result.returncode == 2 and "policy.pt does not match its SHA-256" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    result = run_main(
        "baselines/dagger.py",
        "--teacher-run",
        str(tiny_run),
        "--env",
        "fpgym/Irb140Polish-v0",
        "--no-eval",
        check=False,
    )
    assert (
        result.returncode == 2
        and "was trained on fpgym/PumaPolish-v0, not --env fpgym/Irb140Polish-v0" in result.stderr
    )
    result = run_main(
        "baselines/dagger.py", "--teacher-run", str(tiny_run), "--teacher", "privileged", "--no-eval", check=False
    )
    assert result.returncode == 2 and "leave out --teacher" in result.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_dagger_teacher_run_cli_scores_the_clone_beside_the_teacher(tiny_run, tmp_path):
    """``dagger.py --teacher-run`` end to end, small: the rounds saved, the protocol table with the classical
    controllers without more sensors than the run (the expert and the observer), the teacher run and both
    learners."""
    pytest.importorskip("torch")
    out, report = tmp_path / "rounds", tmp_path / "report.json"
    result = run_python(
        "baselines/dagger.py",
        "--teacher-run",
        str(tiny_run),
        "--demos",
        "1",
        "--rounds",
        "1",
        "--rollouts",
        "1",
        "--steps",
        "20",
        "--hidden",
        "16",
        "--episodes",
        "1",
        "--out",
        str(out),
        "--json",
        str(report),
    )
    assert sorted(os.listdir(out)) == ["round0.npz", "round1.npz"]
    rows = json.loads(report.read_text())["episodes"]
    assert sorted({r["policy"] for r in rows}) == [
        "bc-residual",
        "dagger-residual",
        "expert",
        "observer",
        "teacher (sac residual run)",
    ]
    assert all(r["seed"] == 20000 for r in rows)
    assert "online teacher queries" in result.stdout


def test_a_residual_run_replays_into_a_dataset(tiny_run, tmp_path):
    """``collect(actors=[run])``: the run acts as a residual over its expert (the dataset's actions are
    ExpertCorrected's), the expert labels; an env whose policy observation is not the run's is refused first."""
    pytest.importorskip("minari")
    from fpgym.learn.demonstrations import collect
    from fpgym.policies.registry import load_residual_run

    env_id, kwargs = "fpgym/PumaPolish-v0", {"duration_s": 0.3}
    data = collect(env_id, 1, "train", 700, env_kwargs=kwargs, data_path=str(tmp_path), actors=[str(tiny_run)])
    episode = data[0]
    env = gym.make(env_id, randomize="train", **kwargs)
    run = load_residual_run(str(tiny_run))
    spec = run.spec
    corrected = ExpertCorrected(env, run, make_expert(env), spec.scale, spec.space, spec.policy_period, spec.history)
    obs, _ = env.reset(seed=700)
    for action in episode.actions:
        expected = corrected(obs)
        assert np.array_equal(np.asarray(expected, dtype=action.dtype), action)
        obs, *_ = env.step(expected)
    with pytest.raises(ValueError, match=r"expects policy observations of shape .* collect with its env kwargs"):
        collect(
            env_id,
            1,
            "train",
            800,
            "fpgym/PumaPolish/replay9-train-v0",
            {**kwargs, "wrist_sensor": True},
            str(tmp_path),
            actors=[str(tiny_run)],
        )
    with pytest.raises(ValueError, match="was trained on fpgym/PumaPolish-v0, not fpgym/Irb140Polish-v0"):
        collect("fpgym/Irb140Polish-v0", 1, "train", 800, data_path=str(tmp_path), actors=[str(tiny_run)])


def test_behaviour_cloning_recovers_a_residual_teacher():
    """The fit can fail: cloned from 3 demonstrations of a teacher that is a smooth function of the policy
    observation, the student's residuals on the states it visits itself are within 20 % (RMS) of the teacher's
    there (10 % measured), while a zero residual misses them by all of their size."""
    pytest.importorskip("torch")
    from fpgym.learn.bc_training import BCConfig, fit
    from fpgym.learn.dagger import residual_rollout
    from fpgym.policies.saved_run import RunSpec

    spec = RunSpec("fpgym/Irb140Polish-v0", {"randomize": "train"}, "sac", True, 1.0, 1, space="task")
    part = Residual(gym.make(spec.env)).policy_layout["task_error"]  # the wrist reading − set point: force, moment
    x0, *_ = residual_rollout(spec, lambda o: np.zeros(3, np.float32), None, 900)
    mean, std = x0[:, part].mean(0), x0[:, part].std(0)
    w = np.random.default_rng(0).standard_normal((len(mean), 3)) / np.sqrt(len(mean))

    def teacher(o):
        return (0.8 * np.tanh(np.clip((o[part] - mean) / std, -3, 3) @ w)).astype(np.float32)

    parts = [residual_rollout(spec, teacher, None, seed) for seed in (901, 902, 903)]
    student = fit(
        np.concatenate([p[0] for p in parts]),
        np.concatenate([p[1] for p in parts]),
        -np.ones(3),
        np.ones(3),
        BCConfig(steps=1500, hidden=(64, 64)),
    )
    x, y, _ = residual_rollout(spec, teacher, student, 904)
    got = np.array([student(o) for o in x])
    rms = float(np.sqrt(np.mean(y**2)))
    assert rms > 0.1  # the zero residual's error
    assert float(np.sqrt(np.mean((got - y) ** 2))) < 0.2 * rms


def test_evaluate_scores_a_bc_file_and_refuses_a_broken_one(tmp_path):
    path = _zero_residual_file(str(tmp_path / "zero.npz"))
    result = run_main(
        "baselines/evaluate.py",
        "--env",
        "fpgym/Irb140Polish-v0",
        "--policy",
        path,
        "--episodes",
        "1",
        "--json",
        str(tmp_path / "out.json"),
    )
    assert f"| fpgym/Irb140Polish-v0 | {path} | 1 |" in result.stdout
    broken = tmp_path / "broken.npz"
    broken.write_bytes(open(path, "rb").read()[:500])
    result = run_main("baselines/evaluate.py", "--env", "fpgym/Irb140Polish-v0", "--policy", str(broken), check=False)
    assert result.returncode == 2 and "broken.npz: not a complete BC policy file" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("change", [{"residual": False}, {"observation": "env"}])
def test_a_teacher_that_is_not_a_residual_on_the_policy_observation_is_refused(tiny_run, tmp_path, change):
    from fpgym.policies.registry import load_residual_run

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    record = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(json.dumps({**record, **change}))
    with pytest.raises(ValueError, match="a residual teacher must be a residual run on the policy observation"):
        load_residual_run(str(run))


def test_a_replay_of_a_residual_run_records_its_residual_and_teaches_a_residual_clone(tiny_run, tmp_path):
    """``collect(actors=[run])`` records, per step, the residual in force, the run's own policy observation and
    whether the step is a policy step; ``transitions(label="residual")`` gives exactly the (observation, residual)
    pairs the run decided (what ``residual_rollout`` gives online, bit for bit); BC on them is a residual file over
    the run's expert."""
    pytest.importorskip("minari")
    pytest.importorskip("torch")
    import dataclasses

    from fpgym.learn import bc_training
    from fpgym.learn.dagger import residual_rollout
    from fpgym.learn.demonstrations import collect, residual_record, transitions
    from fpgym.policies.registry import load_residual_run, make_policy

    env_id, kwargs = "fpgym/PumaPolish-v0", {"duration_s": 0.3}
    data = collect(
        env_id, 2, "train", 710, "fpgym/PumaPolish/replay3-train-v0", kwargs, str(tmp_path), actors=[str(tiny_run)]
    )
    run = load_residual_run(str(tiny_run))
    spec = run.spec
    record = residual_record(data)
    assert {k: record[k] for k in ("expert", "space", "scale", "policy_period", "history", "size")} == {
        "expert": spec.expert,
        "space": spec.space,
        "scale": spec.scale,
        "policy_period": spec.policy_period,
        "history": spec.history,
        "size": spec.obs_shape[0],
    }
    x, y = transitions([data], "policy", "residual")
    online = [
        residual_rollout(dataclasses.replace(spec, env_kwargs={**spec.env_kwargs, **kwargs}), run, None, seed)
        for seed in (710, 711)
    ]
    assert np.array_equal(x, np.concatenate([o[0] for o in online]))
    assert np.array_equal(y, np.concatenate([o[1] for o in online]))
    assert len(x) == sum(-(-len(e.actions) // spec.policy_period) for e in data.iterate_episodes())
    from fpgym.learn.demonstrations import episode_metadata, recover_env

    replay_env = recover_env(data)
    for meta, episode in zip(episode_metadata(data), data.iterate_episodes()):  # replay stays bit-exact
        obs, _ = replay_env.reset(seed=meta["seed"])
        assert np.array_equal(obs, episode.observations[0])
        for k, action in enumerate(episode.actions):
            obs, *_ = replay_env.step(action)
            assert np.array_equal(obs, episode.observations[k + 1])
    config = bc_training.BCConfig(hidden=(16,), steps=20, observation="policy", label="residual")
    policy = bc_training.train([data], config)
    assert policy.info["residual"] == {k: record[k] for k in ("expert", "space", "scale", "policy_period", "history")}
    path = policy.save(str(tmp_path / "clone.npz"))
    env = gym.make(env_id, randomize="train", **kwargs)
    assert isinstance(make_policy(path, env, 0), ExpertCorrected)


def test_residual_labels_only_from_a_replay_of_residual_runs(tiny_run, tmp_path):
    """A replay whose actors are not all residual runs of one setting records no residual labels, and behaviour
    cloning of residuals from it (or from a tampered record) is refused in one line; the CLI says so too."""
    pytest.importorskip("minari")
    import copy
    import types

    from fpgym.learn.bc_training import BCConfig
    from fpgym.learn.demonstrations import collect, residual_record, transitions

    env_id, kwargs = "fpgym/PumaPolish-v0", {"duration_s": 0.2}
    mixed = collect(
        env_id,
        2,
        "train",
        720,
        "fpgym/PumaPolish/replay4-train-v0",
        kwargs,
        str(tmp_path),
        actors=[str(tiny_run), "expert"],
    )
    assert residual_record(mixed) is None and "residual" not in mixed[0].infos
    with pytest.raises(ValueError, match="holds no residual labels"):
        transitions([mixed], "policy", "residual")
    result = run_main(
        "baselines/train_bc.py",
        "--env",
        env_id,
        "--path",
        str(tmp_path),
        "--dataset",
        "fpgym/PumaPolish/replay4-train-v0",
        "--label",
        "residual",
        "--no-eval",
        "--out",
        str(tmp_path / "x.npz"),
        check=False,
    )
    assert result.returncode == 2 and "holds no residual labels" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.npz").exists()
    with pytest.raises(ValueError, match="label='residual'"):
        BCConfig(label="residual", observation="env")
    good = collect(
        env_id, 1, "train", 730, "fpgym/PumaPolish/replay5-train-v0", kwargs, str(tmp_path), actors=[str(tiny_run)]
    )
    for key, value in (("size", 0), ("keys", ["residual"]), ("scale", -1.0), ("history", 1000)):
        metadata = copy.deepcopy(good.storage.metadata)
        metadata["fpgym"]["residual"][key] = value
        stub = types.SimpleNamespace(storage=types.SimpleNamespace(metadata=metadata, data_path=good.storage.data_path))
        with pytest.raises(ValueError, match="record's residual"):
            residual_record(stub)
    from fpgym.learn.dagger import DAggerConfig, run

    with pytest.raises(ValueError, match="dagger.py --teacher-run"):
        run([good], DAggerConfig(bc=BCConfig(label="residual", observation="policy")), out_dir=str(tmp_path / "d"))
