"""The files a user is handed, and runs that are interrupted (issue 23): a run folder is written whole or not at
all, under a lock; every file ``run.json`` vouches for is checked against its SHA-256 and validated; nothing of a
run (nor of a zoo export) is unpickled; a plain SB3 zip loads only with ``--trust``; the scripts end a bad file in
one line, exit 2."""

from __future__ import annotations

import base64
import io
import json
import os
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import load_script, run_main, run_python

pytest.importorskip("stable_baselines3")

PUMA = "fpgym/PumaPolish-v0"
SHORT = {"duration_s": 0.4, "ramp_s": 0.1}
FILES = ("run.json", "policy.pt", "obs_norm.npz", "model.zip", "vecnormalize.pkl")


_run = run_main  # the scripts' logic, in this process (a test that needs another process says run_python)


@pytest.fixture()
def good_run(tiny_run: Path) -> Path:
    """The session's tiny residual SAC run of train.py on PumaPolish (conftest), never changed in place."""
    return tiny_run


@pytest.fixture()
def run(good_run: Path, tmp_path: Path) -> Path:
    """A copy of the good run, to damage."""
    return Path(shutil.copytree(good_run, tmp_path / "run"))


@pytest.fixture()
def marker(tmp_path: Path) -> Path:
    return tmp_path / "payload-ran"


class Payload:
    """Unpickled, it writes ``self.path``: what a malicious pickle does (here harmlessly)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self) -> tuple:
        return exec, (f"open({self.path!r}, 'w').write('ran')",)


def _vouch(folder: Path, name: str) -> None:
    """Rewrites run.json's hash of ``name`` to the file's, as a tamperer who knows the format would."""
    from fpgym.policies.saved_run import sha256

    record = json.loads((folder / "run.json").read_text())
    record["files"][name] = sha256((folder / name).read_bytes())
    (folder / "run.json").write_text(json.dumps(record))


def _evaluate(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, list[str]]:
    """``baselines/evaluate.py``'s main in this process: (exit status, stderr's lines)."""
    module = load_script("baselines/evaluate.py")
    capsys.readouterr()
    try:
        code = module.main(["--set", "duration_s=0.4", "ramp_s=0.1", *args])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err.strip().splitlines()


def test_a_run_folder_vouches_for_its_files(good_run: Path) -> None:
    from fpgym.policies.saved_run import FORMAT, sha256

    record = json.loads((good_run / "run.json").read_text())
    assert record["format"] == FORMAT and set(record["files"]) == set(FILES) - {"run.json"}
    for name, digest in record["files"].items():
        assert sha256((good_run / name).read_bytes()) == digest
    assert record["network"]["algo"] == "sac" and record["network"]["policy_kwargs"]["net_arch"] == [128, 128]
    assert record["network"]["observation_space"]["shape"] == record["obs_shape"] == [60]
    siblings = {p.name for p in good_run.parent.iterdir()}
    assert siblings == {"tiny"}  # no tiny.partial, no tiny.lock left behind


def test_the_safe_load_acts_bit_for_bit_as_sb3s_own(good_run: Path, tmp_path: Path) -> None:
    """The policy built from run.json and policy.pt acts exactly as SB3's load of model.zip; a run folder of the
    first format (model.zip loaded by SB3's unpickling, trusted) scores the same scorecard."""
    import torch
    from stable_baselines3 import SAC

    from fpgym.eval.runner import rollout
    from fpgym.policies.saved_run import load_run

    torch.set_num_threads(1)
    policy = load_run(str(good_run))
    sb3 = SAC.load(good_run / "model.zip", device="cpu")
    obs = np.random.default_rng(0).normal(size=(64, 60)).astype(np.float32)
    assert np.array_equal(policy.model.predict(obs, deterministic=True)[0], sb3.predict(obs, deterministic=True)[0])
    mean, inv_std, clip = policy._norm
    for row in obs[:8]:
        normalised = np.clip((row - mean) * inv_std, -clip, clip)
        assert np.array_equal(policy(row), sb3.predict(normalised, deterministic=True)[0])
    old = tmp_path / "format1"
    old.mkdir()
    for name in ("model.zip", "obs_norm.npz"):
        shutil.copyfile(good_run / name, old / name)
    record = json.loads((good_run / "run.json").read_text())
    record = {k: v for k, v in record.items() if k not in ("files", "network")} | {"format": 1}
    (old / "run.json").write_text(json.dumps(record))
    new_row, _ = rollout(PUMA, str(good_run / "model.zip"), 3, {"randomize": "test", **SHORT})
    old_row, _ = rollout(PUMA, str(old / "model.zip"), 3, {"randomize": "test", **SHORT}, trust=True)
    new_row.pop("policy"), old_row.pop("policy")
    assert json.dumps(new_row, sort_keys=True, default=str) == json.dumps(old_row, sort_keys=True, default=str)
    from fpgym.policies.saved_run import RunFileError

    with pytest.raises(RunFileError, match=r"format 1, without hashes.*pass --trust only for files you made"):
        load_run(str(old))


@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("damage", ["remove", "cut"])
def test_an_interrupted_or_damaged_run_is_refused_in_one_line(
    run: Path, name: str, damage: str, capsys: pytest.CaptureFixture
) -> None:
    path = run / name
    if damage == "remove":
        path.unlink()
    else:
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    code, err = _evaluate(capsys, "--policy", str(run))
    assert code == 2 and len(err) == 1, err
    line = err[0]
    if name == "run.json" and damage == "remove":  # what is left is a plain SB3 zip: not loaded untrusted
        assert "plain stable-baselines3 zip" in line and "pass --trust only for files you made" in line
    elif name == "run.json":
        assert "run.json is not JSON" in line
    elif damage == "remove":
        assert f"{name} is missing" in line and "not saved whole" in line
    else:
        assert f"{name} does not match its SHA-256 in run.json" in line


def test_the_script_refuses_a_damaged_run_as_a_subprocess(run: Path) -> None:
    (run / "obs_norm.npz").unlink()
    proc = _run("baselines/evaluate.py", "--policy", str(run / "model.zip"), check=False)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == [
        f"evaluate.py: error: {run}: obs_norm.npz is missing (run.json vouches for it): the run was not saved whole"
    ]


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: {**d, "mean": d["mean"][:-1]}, "mean has shape (59,), the policy's observation (60,)"),
        (lambda d: {**d, "var": np.zeros_like(d["var"])}, "var is not finite and > 0"),
        (lambda d: {**d, "var": np.full_like(d["var"], np.inf)}, "var is not finite and > 0"),
        (lambda d: {**d, "clip": np.array(-10.0)}, "clip is -10.0, not finite and > 0"),
        (lambda d: {**d, "epsilon": np.array(0.0)}, "epsilon is 0.0, not finite and > 0"),
        (lambda d: {**d, "mean": np.full_like(d["mean"], np.nan)}, "mean is not finite"),
        (lambda d: {k: v for k, v in d.items() if k != "clip"}, "lacks clip"),
        (lambda d: {**d, "mean": d["mean"].astype(object)}, "not a NumPy .npz of arrays"),
    ],
)
def test_a_tampered_obs_norm_is_refused(run: Path, change, message: str) -> None:
    """Rewritten with a matching hash, so only the validation can catch it."""
    from fpgym.policies.saved_run import RunFileError, load_run

    with np.load(run / "obs_norm.npz") as f:
        data = change({k: f[k] for k in f.files})
    with open(run / "obs_norm.npz", "wb") as f:
        np.savez(f, **data)
    _vouch(run, "obs_norm.npz")
    with pytest.raises(RunFileError, match="obs_norm.npz") as info:
        load_run(str(run))
    assert message in str(info.value) and "\n" not in str(info.value)


def test_bad_records_are_refused_in_one_line(run: Path, capsys: pytest.CaptureFixture) -> None:
    record = json.loads((run / "run.json").read_text())
    for bad, message in (
        (["a list"], "run.json is not a JSON object"),
        ({k: v for k, v in record.items() if k != "env"}, "run.json lacks the field 'env'"),
        ({**record, "files": {**record["files"], "../x": "0" * 64}}, "vouches for '../x'"),
        (
            {**record, "network": {**record["network"], "policy_kwargs": {"net_arch": [64]}}},
            "policy.pt does not fit the network run.json describes",
        ),
        ({**record, "obs_shape": [59]}, "obs_shape (59,) is not its network's (60,)"),
    ):
        (run / "run.json").write_text(json.dumps(bad))
        code, err = _evaluate(capsys, "--policy", str(run))
        assert code == 2 and len(err) == 1 and message in err[0], err


def test_pickled_weights_never_run(run: Path, marker: Path, capsys: pytest.CaptureFixture) -> None:
    """policy.pt replaced by a pickle whose loading would run code (its hash rewritten to match)."""
    import torch

    torch.save({"actor.mu.weight": Payload(marker)}, run / "policy.pt")
    _vouch(run, "policy.pt")
    code, err = _evaluate(capsys, "--policy", str(run))
    assert code == 2 and len(err) == 1 and "policy.pt is not a plain tensor state dict" in err[0], err
    with open(run / "policy.pt", "wb") as f:
        pickle.dump(Payload(marker), f)
    _vouch(run, "policy.pt")
    code, err = _evaluate(capsys, "--policy", str(run))
    assert code == 2 and "policy.pt is not a plain tensor state dict" in err[0], err
    assert not marker.exists()


def _with_payload_data(source: Path, target: Path, marker: Path) -> Path:
    """An SB3 zip whose ``data`` carries a pickle payload in place of its policy class."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            content = zin.read(item)
            if item.filename == "data":
                data = json.loads(content)
                data["policy_class"][":serialized:"] = base64.b64encode(pickle.dumps(Payload(marker))).decode()
                content = json.dumps(data).encode()
            zout.writestr(item, content)
    return target


def test_a_payload_in_model_zip_never_runs(
    run: Path, good_run: Path, tmp_path: Path, marker: Path, capsys: pytest.CaptureFixture
) -> None:
    from fpgym.policies.saved_run import load_run

    _with_payload_data(good_run / "model.zip", run / "model.zip", marker)
    code, err = _evaluate(capsys, "--policy", str(run))  # the run's model.zip changed: refused by its hash
    assert code == 2 and "model.zip does not match its SHA-256" in err[0]
    _vouch(run, "model.zip")  # vouched for: the run loads, and model.zip is never unpickled
    policy = load_run(str(run))
    assert policy.spec is not None and policy(np.zeros(60)).shape == (6,)
    plain = tmp_path / "plain"
    plain.mkdir()
    _with_payload_data(good_run / "model.zip", plain / "model.zip", marker)
    code, err = _evaluate(capsys, "--policy", str(plain / "model.zip"))
    assert code == 2 and len(err) == 1, err
    assert "plain stable-baselines3 zip" in err[0] and "an SB3 zip unpickles code; pass --trust only" in err[0]
    assert not marker.exists()


def test_a_genuine_plain_sb3_zip_loads_with_trust(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from conftest import save_tiny_ppo

    path = save_tiny_ppo(str(tmp_path / "ppo.zip"), max_time_s=0.3, steps=32)
    args = ("--env", "fpgym/Irb140Polish-v0", "--policy", path, "--set", "max_time_s=0.3")
    code, err = _evaluate(capsys, *args)
    assert code == 2 and "pass --trust" in err[-1]
    code, err = _evaluate(capsys, *args, "--trust")
    assert code == 0, err
    (tmp_path / "ppo.zip").write_bytes(b"not a zip")
    code, err = _evaluate(capsys, *args, "--trust")
    assert code == 2 and len(err) == 1 and "is not a stable-baselines3 model" in err[0], err


def test_a_second_run_into_one_out_is_refused(tmp_path: Path) -> None:
    from fpgym.policies.saved_run import RunLock

    out = tmp_path / "busy"
    with RunLock(str(out)) as lock:
        assert (tmp_path / "busy.lock").read_text().strip() == str(os.getpid())
        proc = run_python("train.py", "--timesteps", "10", "--no-progress-bar", "--out", str(out), check=False)
        assert proc.returncode == 2, proc.stderr  # another process: the lock is this one's
        assert f"is in use by another run (pid {os.getpid()}; lock {lock.path})" in proc.stderr.splitlines()[-1]
        assert not out.exists()
    assert not (tmp_path / "busy.lock").exists()


def test_a_lock_of_a_dead_process_is_taken_over(tmp_path: Path) -> None:
    from fpgym.policies.saved_run import RunFileError, RunLock

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    lock = RunLock(str(tmp_path / "out"))
    Path(lock.path).write_text(dead.stdout)
    with lock:
        assert lock.owner() == os.getpid()
        with pytest.raises(RunFileError, match="is in use by another run"):
            RunLock(str(tmp_path / "out")).acquire()


IRB_TINY = (
    "--env",
    "fpgym/Irb140Polish-v0",
    "--set",
    "max_time_s=0.3",
    "--timesteps",
    "40",
    "--learning-starts",
    "20",
    "--eval-episodes",
    "1",
    "--eval-freq",
    "1000",
    "--no-progress-bar",
)


def test_overwrite_replaces_the_whole_folder(tmp_path: Path) -> None:
    out = tmp_path / "run"
    _run("train.py", *IRB_TINY, "--checkpoint-freq", "10", "--out", str(out))
    old = sorted(p.name for p in (out / "checkpoints").iterdir())
    assert old and (out / "tb").is_dir()
    (out / "tb" / "old-events").write_text("old")
    _run("train.py", *IRB_TINY, "--checkpoint-freq", "1000", "--seed", "1", "--overwrite", "--out", str(out))
    assert not (out / "checkpoints").exists() or not list((out / "checkpoints").iterdir())
    assert not (out / "tb" / "old-events").exists()
    assert json.loads((out / "run.json").read_text())["extra"]["seed"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_overwrite_never_replaces_a_folder_that_is_no_run(tmp_path: Path) -> None:
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "keep.txt").write_text("mine")
    proc = _run("train.py", *IRB_TINY, "--overwrite", "--out", str(tmp_path / "mine"), check=False)
    assert proc.returncode == 2 and "is not a run folder" in proc.stderr.splitlines()[-1], proc.stderr
    assert (tmp_path / "mine" / "keep.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]


def test_a_dead_vector_env_worker_is_one_line() -> None:
    """A SubprocVecEnv worker killed during learning: WorkerDiedError, and train.py's exit 2 in one line."""
    import gymnasium as gym
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from fpgym.learn.rl_training import WorkerDiedError, learn

    class Kill(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 10:
                self.training_env.processes[0].kill()
                self.training_env.processes[0].join()
            return True

    venv = SubprocVecEnv([lambda: gym.make("Pendulum-v1")] * 2)
    model = SAC("MlpPolicy", venv, learning_starts=1000, device="cpu")
    died = r"^a vector-env worker died \((BrokenPipeError|EOFError|ConnectionResetError)"
    with pytest.raises(WorkerDiedError, match=died):
        learn(model, 100, Kill())
    for process in venv.processes:
        process.kill()


def test_train_py_reports_a_dead_worker_in_one_line(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    import fpgym.learn.rl_training as rl
    import fpgym.learn.sweep  # noqa: F401  imported first: it binds rl.train by name, and must not bind the stub below

    def dies(cfg: rl.TrainConfig) -> dict:
        raise rl.WorkerDiedError("a vector-env worker died (EOFError: )")

    monkeypatch.setattr(rl, "train", dies)
    with pytest.raises(SystemExit) as info:
        load_script("train.py").main([*IRB_TINY, "--out", str(tmp_path / "x")])
    assert info.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == ["train.py: error: a vector-env worker died (EOFError: )"]


def _zoo_folder(tmp_path: Path, good_run: Path, vecnormalize: bytes) -> Path:
    """A zoo run folder of the good run's model (as rl_zoo3 lays one out), with the given vecnormalize.pkl."""
    run = tmp_path / "logs" / "sac" / "fpgym-PumaPolish-v0_1"
    params = run / "fpgym-PumaPolish-v0"
    params.mkdir(parents=True)
    shutil.copyfile(good_run / "model.zip", run / "fpgym-PumaPolish-v0.zip")
    (params / "args.yml").write_text("algo: sac\nenv: fpgym/PumaPolish-v0\nseed: 0\n")
    (params / "config.yml").write_text(
        "env_kwargs:\n  randomize: train\nenv_wrapper:\n- fpgym.wrappers.Residual:\n    scale: 0.0005\n"
        "    policy_period: 10\npolicy_kwargs: dict(net_arch=[128, 128])\n"
    )
    (params / "vecnormalize.pkl").write_bytes(vecnormalize)
    return run


def test_the_zoo_export_reads_nothing_by_unpickling(good_run: Path, tmp_path: Path, marker: Path) -> None:
    pytest.importorskip("yaml")
    from fpgym.learn.zoo import export, policy_kwargs, read_vecnormalize
    from fpgym.policies.saved_run import RunFileError, load_run

    stats = read_vecnormalize(str(good_run / "vecnormalize.pkl"))
    with np.load(good_run / "obs_norm.npz") as norm:
        assert np.array_equal(stats["mean"], norm["mean"]) and np.array_equal(stats["var"], norm["var"])
        assert stats["clip"] == float(norm["clip"]) and stats["epsilon"] == float(norm["epsilon"])
    genuine = _zoo_folder(tmp_path / "genuine", good_run, (good_run / "vecnormalize.pkl").read_bytes())
    path = export(str(genuine), str(tmp_path / "export"))
    exported, trained = load_run(path), load_run(str(good_run))
    obs = np.random.default_rng(1).normal(size=(16, 60))
    assert all(np.array_equal(exported(o), trained(o)) for o in obs)
    bad = _zoo_folder(tmp_path / "bad", good_run, pickle.dumps(Payload(marker)))
    with pytest.raises(RunFileError, match=r"vecnormalize.pkl: refuses to unpickle builtins.exec"):
        export(str(bad), str(tmp_path / "export2"))
    proc = _run("-m", "fpgym.learn.zoo", str(bad), "--out", str(tmp_path / "export2"), check=False)
    assert proc.returncode == 2 and "refuses to unpickle builtins.exec" in proc.stderr.splitlines()[-1], proc.stderr
    nested = {"obs_rms": Payload(marker), "norm_obs": True}  # a payload inside an allowed object
    buffer = io.BytesIO()
    pickle.dump(nested, buffer)
    (bad / "fpgym-PumaPolish-v0" / "vecnormalize.pkl").write_bytes(buffer.getvalue())
    with pytest.raises(RunFileError, match="refuses to unpickle builtins.exec"):
        read_vecnormalize(str(bad / "fpgym-PumaPolish-v0" / "vecnormalize.pkl"))
    payload_zip = _zoo_folder(tmp_path / "zip", good_run, (good_run / "vecnormalize.pkl").read_bytes())
    _with_payload_data(good_run / "model.zip", payload_zip / "fpgym-PumaPolish-v0.zip", marker)
    export(str(payload_zip), str(tmp_path / "export3"))  # the zip's data is never unpickled
    assert not marker.exists() and not (tmp_path / "export2").exists()
    assert policy_kwargs("dict(net_arch=dict(pi=[64], qf=[64]), activation_fn=nn.Tanh)") == {
        "net_arch": {"pi": [64], "qf": [64]},
        "activation_fn": "Tanh",
    }
    with pytest.raises(ValueError, match="cannot read the zoo's policy_kwargs"):
        policy_kwargs("__import__('os').system('true')")


@pytest.mark.xdist_group("ray")  # it starts a local Ray cluster (tests/conftest.py, RAY_GROUP)
def test_workers_are_shipped_the_checked_bytes_and_load_them_safely(good_run: Path, tmp_path: Path) -> None:
    """A run folder's checked files go to process-pool and Ray workers as bytes, loaded there as here (same
    rows); a plain SB3 zip is refused in the workers too unless trusted."""
    ray = pytest.importorskip("ray")
    from conftest import save_tiny_ppo

    from fpgym.eval import scaleout
    from fpgym.eval.runner import run_jobs
    from fpgym.policies.saved_run import RunFileError

    jobs = [(PUMA, str(good_run), 1, "test"), (PUMA, str(good_run / "model.zip"), 2, "none")]
    local = [row for row, _ in run_jobs(jobs, SHORT, progress=False)]
    pool = [row for row, _ in run_jobs(jobs, SHORT, workers=2, progress=False)]
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    started = not ray.is_initialized()
    scaleout.init(num_cpus=2)
    try:
        remote = [row for row, _ in run_jobs(jobs, SHORT, progress=False, backend="ray")]
        path = save_tiny_ppo(str(tmp_path / "ppo.zip"), max_time_s=0.3, steps=32)
        plain = [("fpgym/Irb140Polish-v0", path, 0)]
        with pytest.raises(Exception, match="pass --trust only for files you made"):
            run_jobs(plain, {"max_time_s": 0.3}, progress=False, backend="ray")
        trusted = run_jobs(plain, {"max_time_s": 0.3}, progress=False, backend="ray", trust=True)
        assert trusted[0][0]["steps"] > 0
    finally:
        if started:
            ray.shutdown()
    assert [r["policy"] for r in remote] == [j[1] for j in jobs]
    for a, b, c in zip(local, pool, remote):  # torch in other processes: equal to rounding
        assert a["steps"] == b["steps"] == c["steps"]
        assert a["return"] == pytest.approx(b["return"], rel=1e-6)
        assert a["return"] == pytest.approx(c["return"], rel=1e-6)
    with pytest.raises(RunFileError, match="pass --trust"):
        run_jobs(plain, {"max_time_s": 0.3}, workers=2, progress=False)


def test_train_takes_the_lock_before_anything(tmp_path: Path) -> None:
    """fpgym.learn.rl_training.train itself refuses an --out in use (another writer's flock), before it trains."""
    from fpgym.learn.rl_training import TrainConfig, train
    from fpgym.policies.saved_run import RunFileError, RunLock

    out = tmp_path / "busy"
    cfg = TrainConfig(
        env="fpgym/Irb140Polish-v0",
        env_kwargs={"max_time_s": 0.3},
        timesteps=10,
        eval_episodes=1,
        progress_bar=False,
        out=str(out),
    )
    with RunLock(str(out)):
        with pytest.raises(RunFileError, match="is in use by another run"):
            train(cfg)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_the_learning_table_refuses_a_damaged_run_in_one_line(run: Path, capsys: pytest.CaptureFixture) -> None:
    module = load_script("baselines/learning_table.py")
    (run / "policy.pt").write_bytes(b"")
    with pytest.raises(SystemExit) as info:
        module.main([str(run), "--episodes", "1"])
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert info.value.code == 2 and "policy.pt does not match its SHA-256 in run.json" in line, line


def test_a_saved_policy_acts_on_one_torch_thread_unless_told(good_run: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Loading a run sets torch's threads to FPGYM_TORCH_THREADS (default 1: torch's default made evaluation 5-6x
    slower on 2 cores); a bad value is refused naming the variable; evaluate.py's --torch-threads sets it."""
    import torch

    from fpgym.policies.saved_run import TORCH_THREADS_ENV, load_run

    before = torch.get_num_threads()
    try:
        monkeypatch.delenv(TORCH_THREADS_ENV, raising=False)
        torch.set_num_threads(2)
        load_run(str(good_run))
        assert torch.get_num_threads() == 1
        monkeypatch.setenv(TORCH_THREADS_ENV, "2")
        load_run(str(good_run))
        assert torch.get_num_threads() == 2
        monkeypatch.setenv(TORCH_THREADS_ENV, "0")
        with pytest.raises(ValueError, match=TORCH_THREADS_ENV):
            load_run(str(good_run))
    finally:
        torch.set_num_threads(before)
    proc = run_python("baselines/evaluate.py", "--policy", str(good_run), "--torch-threads", "0", check=False)
    assert proc.returncode == 2 and "--torch-threads must be >= 1" in proc.stderr.splitlines()[-1]


# --- the run-folder fuzz (issue 41): tampered settings, special files, huge and deep inputs ---------------------------


def _edit(key: str, value: object, vouch: bool = False):
    def change(folder: Path) -> None:
        record = json.loads((folder / "run.json").read_text())
        target = record
        *path, last = key.split(".")
        for part in path:
            target = target[part]
        target[last] = value
        (folder / "run.json").write_text(json.dumps(record))

    return change


def _drop_norm(folder: Path) -> None:
    """obs_norm.npz deleted together with its entry in ``files``: a run scored without its normalisation."""
    (folder / "obs_norm.npz").unlink()
    record = json.loads((folder / "run.json").read_text())
    del record["files"]["obs_norm.npz"]
    (folder / "run.json").write_text(json.dumps(record))


def _replace(name: str, make):
    def change(folder: Path) -> None:
        (folder / name).unlink()
        make(folder / name)

    return change


def _deep(folder: Path) -> None:
    (folder / "run.json").write_text("[" * 100_000 + "]" * 100_000)


def _sparse(path: Path) -> None:
    with open(path, "wb") as f:
        f.truncate(4 << 30)  # 4 GiB of nothing, on no disk


FUZZ = [
    ("policy_period 1e30", _edit("policy_period", 10**30), "policy_period must be a whole number in [1, 1000]"),
    ("policy_period 0", _edit("policy_period", 0), "policy_period must be a whole number in [1, 1000]"),
    ("policy_period float", _edit("policy_period", 10.0), "policy_period must be a whole number"),
    ("scale huge", _edit("scale", 1e300), "scale must be in [0, 4]"),
    ("scale negative", _edit("scale", -1.0), "scale must be in [0, 4]"),
    ("history huge", _edit("history", 10**9), "history must be a whole number in [0, 100]"),
    ("algo", _edit("algo", "dqn"), "algo must be one of"),
    ("observation", _edit("observation", "pixels"), "observation and reward must be of"),
    ("residual not bool", _edit("residual", "yes"), "residual must be true or false"),
    ("obs_shape huge", _edit("obs_shape", [10**9]), "obs_shape must be positive sizes"),
    ("force scale nan", _edit("reward_force_scale_n", -1.0), "reward_force_scale_n must be null or in (0, 1e6]"),
    ("action bound huge", _edit("network.action_space.high", [1e30] * 6), "network action space was changed"),
    ("obs_norm and its entry gone", _drop_norm, "the record and the files disagree"),
    ("obs_norm flag flipped", _edit("obs_norm", False), "the record and the files disagree"),
    (
        "net_arch huge",
        _edit("network.policy_kwargs.net_arch", [1_000_000, 1_000_000]),
        "more than the 5e+07 a run may describe",
    ),
    ("net_arch negative", _edit("network.policy_kwargs.net_arch", [-4]), "net_arch has a layer of -4 units"),
    ("run.json deep", _deep, "run.json is nested too deep or too large to read"),
    (
        "policy.pt -> /dev/zero",
        _replace("policy.pt", lambda p: p.symlink_to("/dev/zero")),
        "policy.pt is not a regular file",
    ),
    ("policy.pt a FIFO", _replace("policy.pt", lambda p: os.mkfifo(p)), "policy.pt is not a regular file"),
    ("policy.pt sparse 4 GiB", _replace("policy.pt", _sparse), "policy.pt is 4294967296 bytes, more than"),
    ("run.json a FIFO", _replace("run.json", lambda p: os.mkfifo(p)), "run.json is not a regular file"),
    (
        "obs_norm.npz -> /dev/zero",
        _replace("obs_norm.npz", lambda p: p.symlink_to("/dev/zero")),
        "obs_norm.npz is not a regular file",
    ),
]


@pytest.mark.parametrize("change, message", [(c, m) for _, c, m in FUZZ], ids=[n for n, _, _ in FUZZ])
def test_a_tampered_or_special_run_folder_is_refused_in_one_line(
    run: Path, change, message: str, capsys: pytest.CaptureFixture
) -> None:
    """No traceback, no hang, no silent score: every change a trainer never writes is refused in one stderr line,
    exit status 2, within seconds."""
    import time

    change(run)
    start = time.monotonic()
    code, err = _evaluate(capsys, "--policy", str(run))
    assert time.monotonic() - start < 30
    assert code == 2 and len(err) == 1 and message in err[0] and "Traceback" not in err[0], err


def test_the_trainer_writes_nothing_the_loader_refuses(tmp_path: Path) -> None:
    """The bounds are the trainer's: a config beyond them is refused before training, in one line."""
    from fpgym.learn.rl_training import TrainConfig

    with pytest.raises(ValueError, match=r"policy_period must be <= 1000 env steps, got 1001"):
        TrainConfig(env="fpgym/Irb140Polish-v0", policy_period=1001)
    with pytest.raises(ValueError, match=r"history must be in \[0, 100\], got 101"):
        TrainConfig(env="fpgym/Irb140Polish-v0", history=101)
