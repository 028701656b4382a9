"""Shared fixtures: every registered fpgym id, headless rendering."""

from __future__ import annotations

import importlib
import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

import fpgym  # noqa: E402  (registers the ids)

ENV_IDS = fpgym.registration.latest_ids()
"""The ids the per-id checks run on: the newest version of each env (``-v1``). The older versions stay registered and
unchanged; their pins (tests/tools/test_version_pins.py) and a smoke test per id (tests/env/test_versions_kept.py)
hold them, so the suite does not run twice per env."""
OLDER_IDS = [i for i in fpgym.registered_ids() if i not in ENV_IDS]
"""The registered ids that a newer version of the same env exists beside (``-v0``)."""
FAST_IDS = ("fpgym/PumaInsert-v1", "fpgym/Irb140Polish-v1")
"""The ids an expensive per-id check runs on in the fast tier (``-m "not slow"``): the PUMA's shortest episode (4.5 s of
insertion against 6.5 s of polishing) and the IRB140's default env. The full suite runs every id (:func:`per_id`)."""


def per_id(ids: list[str] | tuple[str, ...] | None = None, fast: tuple[str, ...] = FAST_IDS) -> list:
    """``ids`` (default: every registered id) as ``pytest.param``s for a check that runs long per id: those in
    ``fast`` (else the first id of each robot among ``ids``) stay in the fast tier, the others are marked ``slow``.
    The test ids are the env ids, as with a plain list."""
    ids = list(ENV_IDS if ids is None else ids)
    keep = {i for i in ids if i in fast}
    if not keep:
        robots: dict[str, str] = {}
        for env_id in ids:
            robots.setdefault(env_id.split("/")[-1][:4], env_id)  # "Puma" / "Irb1"
        keep = set(robots.values())
    return [pytest.param(i, marks=() if i in keep else pytest.mark.slow) for i in ids]


def by_scheme(v0: Any, v1: Any) -> Any:
    """A kwarg probe's value in the form of the id's level scheme (a table of ``train`` and ``test`` on ``-v0``, of
    ``train``, ``ood-near`` and ``ood-far`` on ``-v1``): a callable ``(env_id, tmp_path) -> value``, as the kwarg
    tests take one."""
    from fpgym.registration import levels_of

    return lambda env_id, tmp_path=None: v1 if "ood-far" in levels_of(env_id) else v0


def short_kwargs(env_id: str) -> dict:
    """Kwargs for a short episode of an env (for the API tests)."""
    if "Irb140" in env_id:
        return dict(max_time_s=4.0)
    return dict(duration_s=0.4, ramp_s=0.1)


REPO = Path(__file__).resolve().parents[1]


def expert_after(env_id: str, steps: int, **kwargs):
    """``(env, expert, obs)``: the id's default expert ``steps`` steps into the seed-0 episode."""
    import gymnasium as gym

    env = gym.make(env_id, **kwargs)
    expert = fpgym.make_expert(env)
    obs, _ = env.reset(seed=0)
    for _ in range(steps):
        obs, *_ = env.step(expert(obs))
    return env, expert, obs


def load_script(relative_path: str) -> ModuleType:
    """A script of the repository (``baselines/evaluate.py``, ``train.py``, ...) imported as a module, so that a
    test can call its ``main(argv)`` in this process."""
    path = REPO / relative_path
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def assert_clone_continues_identically(env, policy, obs, steps: int) -> None:
    """A pickled copy of ``env`` (mid-episode at ``obs``) steps exactly as the original under ``policy``."""
    import pickle

    import numpy as np

    clone = pickle.loads(pickle.dumps(env))
    for _ in range(steps):
        action = policy(obs)
        o1, r1, *_ = env.step(action)
        o2, r2, *_ = clone.step(action)
        assert np.array_equal(o1, o2) and r1 == r2
        obs = o1


def save_tiny_ppo(path: str, max_time_s: float, steps: int = 64, env_id: str = "fpgym/Irb140Polish-v0") -> str:
    """A PPO model briefly trained on a short episode of ``env_id``, saved to ``path`` (needs the ``train``
    extra); returns the path."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    env = gym.make(env_id, max_time_s=max_time_s)
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(steps)
    model.save(path)
    return path


def run_python(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """``python ARGS...`` from the repository root, as a user runs a script (output captured). For the one test
    per script that proves its entry point and the install; the others call :func:`run_main`."""
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=600, check=check, cwd=str(REPO)
    )


_SCRIPTS: dict[str, ModuleType] = {}


def run_main(script: str, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    """``python SCRIPT ARGS...`` (or ``python -m MODULE ARGS...``: ``run_main("-m", MODULE, ...)``) in this process:
    the script's ``main(argv)`` (the module imported once per test process, :func:`load_script`), its exit status
    (``main``'s return value, or a ``SystemExit``'s code, as the
    interpreter would make it) and its output captured — what :func:`run_python` returns, without the seconds a
    fresh interpreter spends importing torch and fpgym.

    Raises:
        subprocess.CalledProcessError: with ``check``, on a non-zero status (as :func:`run_python`).
    """
    import contextlib
    import io

    argv = list(args)
    if script == "-m":  # python -m MODULE ARGS...
        script, *argv = argv
    if script not in _SCRIPTS:
        _SCRIPTS[script] = load_script(script) if script.endswith(".py") else importlib.import_module(script)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = _SCRIPTS[script].main(argv)
        except SystemExit as exc:
            code = exc.code
    if code is None:
        status = 0
    elif isinstance(code, int):
        status = code
    else:  # sys.exit("message"): printed to stderr, status 1
        err.write(f"{code}\n")
        status = 1
    result = subprocess.CompletedProcess([script, *args], status, out.getvalue(), err.getvalue())
    if check and status != 0:
        raise subprocess.CalledProcessError(status, result.args, result.stdout, result.stderr)
    return result


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny residual SAC run of ``train.py`` on the default env (PumaPolish), small authority: it stays near the
    expert. Shared by the tests of training and of run folders; they copy it before changing anything. Trained in
    this process (:func:`run_main`); the README's smoke runs run train.py as a user does."""
    pytest.importorskip("stable_baselines3")
    from filelock import FileLock

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base  # xdist: the session's, every worker's
    out = shared / "tiny_run" / "tiny"
    with FileLock(str(shared / "tiny_run.lock")):  # the first worker trains it, the others wait and read it
        if not (out / "run.json").is_file():
            run_main(
                "train.py",
                "--timesteps",
                "300",
                "--learning-starts",
                "100",
                "--scale",
                "0.0005",
                "--recipe",
                "plain",  # the actor learns from step 100 (the default recipe's critic warm-up would freeze it)
                "--eval-episodes",
                "1",
                "--eval-freq",
                "1000",
                "--checkpoint-freq",
                "1000",
                "--no-progress-bar",
                "--overwrite",
                "--out",
                str(out),
            )
    return out


def part_test_module(name: str) -> ModuleType | None:
    """The test module of a task or a robot, ``tests/<layer>/test_<name>.py`` wherever it is (``None``: it has
    none), imported once under its name, as pytest imports it: where a part added after the first ones brings its
    kwargs' checks (``KWARG_PROBES``, ``KWARG_BUILT``; docs/composition.md, "Adding a task")."""
    module = f"test_{name}"
    if module in sys.modules:
        return sys.modules[module]
    found = sorted(Path(__file__).resolve().parent.glob(f"*/{module}.py"))
    if not found:
        return None
    if str(found[0].parent) not in sys.path:
        sys.path.insert(0, str(found[0].parent))  # as pytest's prepend import mode does for the file's folder
    return importlib.import_module(module)


def part_tables(table: str, names: Any) -> dict[str, Any]:
    """Name → the ``table`` (``"KWARG_PROBES"``, ``"KWARG_BUILT"``) of each part's own test module
    (:func:`part_test_module`) that has one."""
    found = {name: getattr(part_test_module(name), table, None) for name in names}
    return {name: value for name, value in found.items() if value is not None}


RAY_GROUP = "ray"
"""The xdist group of every test that starts a local Ray cluster (those using :func:`local_ray`, and those marked
``@pytest.mark.xdist_group(RAY_GROUP)``): under ``-n`` they share one worker (``--dist loadgroup``, pyproject.toml),
so that one 2-CPU cluster runs at a time, not one per worker."""


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    """The random order's seed, also under ``-q`` (which hides pytest-randomly's header): a failing order can be run
    again with ``-p randomly --randomly-seed=N``."""
    seed = config.getoption("randomly_seed", default=None) if config.pluginmanager.hasplugin("randomly") else None
    if seed is not None and not isinstance(seed, str):
        terminalreporter.write_line(f"random order: --randomly-seed={seed}")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Puts the tests that use :func:`local_ray` into the Ray group, and every test of the Ray group into the slow
    tier (a cluster's start alone takes seconds)."""
    for item in items:
        if "local_ray" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group(RAY_GROUP))
        group = item.get_closest_marker("xdist_group")
        if group is not None and (group.args[:1] or (group.kwargs.get("name"),))[0] == RAY_GROUP:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="module")
def local_ray():
    """A local 2-CPU Ray instance for a test module (shut down after it, unless one was running before)."""
    ray = pytest.importorskip("ray")
    from fpgym.eval import scaleout

    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    started = not ray.is_initialized()
    scaleout.init(num_cpus=2)
    yield ray
    if started:
        ray.shutdown()
