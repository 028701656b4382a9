"""Evaluation that survives faults (issue 27): failures are per episode and name it, finished rows are kept and
written as they arrive, a dead worker is retried, a stuck one cancelled at its timeout, an impossible resource
request refused in one line, and ``--resume`` completes a run with rows identical to a fault-free one — on the local
backend (this process and a pool) and on a local ``ray.init(num_cpus=2)``.

Faults are injected by ``tests/faults.py`` through the job hook (:mod:`fpgym.eval.job_hook`), which the driver
reads and ships with every job (so it reaches Ray workers that started before the test set it)."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
from conftest import load_script
from faults import hook

from fpgym.eval.job_hook import HOOK_ENV
from fpgym.eval.runner import JobFailures, run_jobs

ENV = "fpgym/Irb140Polish-v0"
SHORT = {"max_time_s": 0.5}
ARGS = ["--env", ENV, "--policy", "expert", "--episodes", "3", "--set", "max_time_s=0.5"]
JOBS = [(ENV, "expert", seed, "none") for seed in range(3)]


@pytest.fixture(scope="module")
def evaluate():
    return load_script("baselines/evaluate.py")


@pytest.fixture(scope="module")
def clean(evaluate, tmp_path_factory) -> dict:
    """The fault-free run's JSON (episodes and aggregate), the reference every recovered run must equal."""
    out = tmp_path_factory.mktemp("clean") / "clean.json"
    os.environ.pop(HOOK_ENV, None)
    assert evaluate.main([*ARGS, "--json", str(out)]) == 0
    return json.loads(out.read_text())


def _dump(data) -> str:
    return json.dumps(data, sort_keys=True)


def _errors(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.splitlines() if line.startswith("evaluate.py:")]


def _rows(path: Path) -> list[dict]:
    return [json.loads(line)["row"] for line in path.read_text().splitlines()]


def test_run_jobs_collects_failures_per_job(monkeypatch) -> None:
    monkeypatch.setenv(HOOK_ENV, hook("seed=1:raise"))
    seen = []
    with pytest.raises(JobFailures) as info:
        run_jobs(JOBS, SHORT, progress=False, on_result=lambda k, result: seen.append(k))
    exc = info.value
    assert seen == [0, 2] and exc.results[1] is None
    assert [r[0]["seed"] for r in exc.results if r is not None] == [0, 2]
    (failure,) = exc.failures
    assert (failure.index, failure.kind, failure.job) == (1, "error", JOBS[1])
    assert str(failure) == (
        f"{ENV} · expert · seed 1 · randomize none: RuntimeError: injected fault in the episode of seed 1"
    )
    assert "1 of 3 jobs failed" in str(exc) and "\n" not in str(exc)
    assert isinstance(exc.__cause__, RuntimeError) and failure.exception is exc.__cause__  # its traceback kept
    monkeypatch.delenv(HOOK_ENV)
    assert len(run_jobs(JOBS, SHORT, progress=False)) == 3  # fault-free: the plain list, as before


def test_an_exception_keeps_the_finished_rows(evaluate, clean, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv(HOOK_ENV, hook("seed=1:raise"))
    out = tmp_path / "out.json"
    assert evaluate.main([*ARGS, "--json", str(out)]) == 1
    (line,) = _errors(capsys)
    rows_file = tmp_path / "out.rows.jsonl"
    assert line.startswith("evaluate.py: 1 of 3 episodes failed; the first: fpgym/Irb140Polish-v0 · expert · seed 1")
    assert "RuntimeError: injected fault" in line and str(rows_file) in line and "--resume" in line
    kept = [row for row in clean["episodes"] if row["seed"] != 1]
    assert _dump(_rows(rows_file)) == _dump(kept)
    assert _dump(json.loads(out.read_text())["episodes"]) == _dump(kept)


def test_resume_runs_only_the_rest(evaluate, clean, tmp_path: Path, monkeypatch, capsys) -> None:
    out, rows_file = tmp_path / "out.json", tmp_path / "rows.jsonl"
    monkeypatch.setenv(HOOK_ENV, hook("seed=0:raise;seed=2:raise"))
    assert evaluate.main([*ARGS, "--json", str(out), "--rows", str(rows_file)]) == 1
    assert [r["seed"] for r in _rows(rows_file)] == [1]
    with rows_file.open("a") as f:  # a half-written last line, and a row of other env kwargs
        f.write(
            json.dumps(
                {
                    "key": {
                        "env": ENV,
                        "env_kwargs": {"max_time_s": 0.7},
                        "policy": "expert",
                        "randomize": "none",
                        "seed": 0,
                    },
                    "row": clean["episodes"][0],
                }
            )
            + "\n"
        )
        f.write('{"key": {"env": "fpgym/Irb140Polish-v0", "seed": 2}, "row": {"env": "fpgym/Irb1')
    monkeypatch.setenv(HOOK_ENV, hook("seed=1:raise"))  # seed 1 must not run again
    capsys.readouterr()
    assert evaluate.main([*ARGS, "--json", str(out), "--rows", str(rows_file), "--resume"]) == 0
    assert "resuming: 1 of 3 episodes already in" in capsys.readouterr().err
    assert _dump(json.loads(out.read_text())) == _dump(clean)
    kept = _rows(rows_file)  # the row of other kwargs stays, the half line is gone
    assert sorted(r["seed"] for r in kept) == [0, 0, 1, 2] and len(rows_file.read_text().splitlines()) == 4


def test_exceptions_retried_only_when_asked(evaluate, clean, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv(HOOK_ENV, hook(f"seed=2:raise-once:{tmp_path / 'marker'}"))
    assert evaluate.main([*ARGS, "--json", str(tmp_path / "a.json")]) == 1
    assert "seed 2 · randomize none: RuntimeError: injected fault" in _errors(capsys)[0]
    (tmp_path / "marker").unlink()
    assert evaluate.main([*ARGS, "--json", str(tmp_path / "b.json"), "--retry-exceptions"]) == 0
    assert _dump(json.loads((tmp_path / "b.json").read_text())) == _dump(clean)


@pytest.mark.slow  # a fault run: it waits for its timeouts and restarts
def test_local_pool_timeout_and_dead_worker(evaluate, clean, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv(HOOK_ENV, hook(f"seed=0:kill:{tmp_path / 'marker'};seed=1:hang"))
    out = tmp_path / "out.json"
    start = time.monotonic()
    assert evaluate.main([*ARGS, "--workers", "2", "--timeout", "4", "--json", str(out)]) == 1
    assert time.monotonic() - start < 25
    assert (tmp_path / "marker").exists()  # the worker did die once; its job was rerun
    (line,) = _errors(capsys)
    assert (
        "1 of 3 episodes failed; the first: fpgym/Irb140Polish-v0 · expert · seed 1 · randomize none: timed out "
        "after 4 s" in line
    )
    assert _dump(json.loads(out.read_text())["episodes"]) == _dump([r for r in clean["episodes"] if r["seed"] != 1])


@pytest.mark.slow  # a fault run: it waits for its timeouts and restarts
def test_a_worker_that_keeps_dying_is_named(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.setenv(HOOK_ENV, hook("seed=1:kill"))  # every time
    with pytest.raises(JobFailures) as info:
        run_jobs(JOBS, SHORT, workers=2, progress=False, retries=1)
    (failure,) = info.value.failures  # its neighbours in flight are rerun alone, not blamed
    assert (failure.job, failure.kind) == (JOBS[1], "crashed")
    assert str(failure) == f"{ENV} · expert · seed 1 · randomize none: a worker process died (after 1 retries)"
    assert [r is None for r in info.value.results] == [False, True, False]


# --- Ray -----------------------------------------------------------------------------------------------------------


def test_ray_exception_keeps_rows_and_names_the_job(
    local_ray, evaluate, clean, tmp_path: Path, monkeypatch, capsys
) -> None:
    monkeypatch.setenv(HOOK_ENV, hook("seed=2:raise"))
    out = tmp_path / "out.json"
    assert evaluate.main([*ARGS, "--backend", "ray", "--json", str(out)]) == 1
    (line,) = _errors(capsys)
    assert (
        "1 of 3 episodes failed; the first: fpgym/Irb140Polish-v0 · expert · seed 2 · randomize none: "
        "RuntimeError: injected fault"
        in line
        and "Traceback" not in line
    )
    kept = [row for row in clean["episodes"] if row["seed"] != 2]
    assert _dump(json.loads(out.read_text())["episodes"]) == _dump(kept)
    assert sorted(r["seed"] for r in _rows(tmp_path / "out.rows.jsonl")) == [0, 1]


def test_ray_retries_a_killed_worker(local_ray, evaluate, clean, tmp_path: Path, monkeypatch) -> None:
    marker = tmp_path / "marker"
    monkeypatch.setenv(HOOK_ENV, hook(f"seed=1:kill:{marker}"))
    out = tmp_path / "out.json"
    assert evaluate.main([*ARGS, "--backend", "ray", "--json", str(out)]) == 0
    assert marker.exists()
    assert _dump(json.loads(out.read_text())) == _dump(clean)


def test_ray_worker_dying_without_retries_is_named(local_ray, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv(HOOK_ENV, hook(f"seed=1:kill:{tmp_path / 'marker'}"))
    with pytest.raises(JobFailures) as info:
        run_jobs(JOBS, SHORT, progress=False, backend="ray", retries=0)
    (failure,) = info.value.failures
    assert failure.kind == "crashed" and failure.job == JOBS[1] and "seed 1" in str(failure)
    assert [r is None for r in info.value.results] == [False, True, False]


def test_ray_cancels_a_frozen_task_at_its_timeout(
    local_ray, evaluate, clean, tmp_path: Path, monkeypatch, capsys
) -> None:
    monkeypatch.setenv(HOOK_ENV, hook("seed=0:stop"))  # its worker SIGSTOPs itself
    out = tmp_path / "out.json"
    start = time.monotonic()
    assert evaluate.main([*ARGS, "--backend", "ray", "--timeout", "4", "--json", str(out)]) == 1
    assert time.monotonic() - start < 25
    (line,) = _errors(capsys)
    assert "the first: fpgym/Irb140Polish-v0 · expert · seed 0 · randomize none: timed out after 4 s" in line
    assert _dump(json.loads(out.read_text())["episodes"]) == _dump(clean["episodes"][1:])


def test_ray_impossible_resources_exit_2(local_ray, evaluate, tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as info:
        evaluate.main([*ARGS, "--backend", "ray", "--cpus-per-job", "64", "--json", str(tmp_path / "out.json")])
    assert info.value.code == 2
    (line,) = _errors(capsys)
    assert line.startswith("evaluate.py: error: a task asks for 64 CPUs but the Ray cluster has 2 in all")
    assert not (tmp_path / "out.json").exists() and not (tmp_path / "out.rows.jsonl").exists()


def test_ray_resume_matches_a_fault_free_run(local_ray, evaluate, clean, tmp_path: Path, monkeypatch) -> None:
    out, rows_file = tmp_path / "out.json", tmp_path / "rows.jsonl"
    monkeypatch.setenv(HOOK_ENV, hook("seed=1:raise"))
    assert evaluate.main([*ARGS, "--backend", "ray", "--json", str(out), "--rows", str(rows_file)]) == 1
    monkeypatch.delenv(HOOK_ENV)
    assert evaluate.main([*ARGS, "--backend", "ray", "--json", str(out), "--rows", str(rows_file), "--resume"]) == 0
    assert _dump(json.loads(out.read_text())) == _dump(clean)


@pytest.mark.slow  # a fault run: it waits for its timeouts and restarts
def test_a_timeout_in_this_process_runs_the_jobs_in_a_worker(monkeypatch) -> None:
    monkeypatch.setenv(HOOK_ENV, hook("seed=0:stop"))  # frozen (SIGSTOP): only a worker process can be abandoned
    start = time.monotonic()
    with pytest.raises(JobFailures) as info:
        run_jobs(JOBS[:2], SHORT, progress=False, timeout=3)
    assert time.monotonic() - start < 20
    (failure,) = info.value.failures
    assert (failure.job, failure.kind) == (JOBS[0], "timeout") and "timed out after 3 s" in str(failure)
    assert info.value.results[1][0]["seed"] == 1


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow  # a fault run: the driver is killed
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_local_workers_exit_when_their_driver_is_killed(tmp_path: Path) -> None:
    """``kill -9`` of a driver whose local pool runs two stuck episodes: its workers end within seconds instead of
    waiting on the pool's queue for ever (fpgym.eval.runner._exit_with_parent)."""
    import signal
    import subprocess
    import sys

    code = (
        "import os; from fpgym.eval.runner import run_jobs; "
        f"os.environ[{HOOK_ENV!r}] = {hook('seed=0:hang;seed=1:hang')!r}; "
        f"run_jobs({JOBS[:2]!r}, {SHORT!r}, workers=2, progress=False)"
    )
    driver = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(workers) < 2:
            time.sleep(0.2)
            workers = _children(driver.pid)
        assert len(workers) >= 2, "the pool's workers did not start"
        time.sleep(1.0)  # both stuck in their episodes
        driver.send_signal(signal.SIGKILL)
        driver.wait(10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.2)
        assert not [w for w in workers if _alive(w)], "workers of a killed driver are still running"
    finally:
        if driver.poll() is None:
            driver.kill()
        for w in set(workers) | set(_children(driver.pid)):  # whatever is left (this test's failure): not leaked
            if _alive(w):
                os.kill(w, signal.SIGKILL)


def test_the_job_hook_calls_its_function_and_refuses_a_malformed_one(tmp_path: Path) -> None:
    """fpgym.eval.job_hook knows nothing of faults: it calls FUNCTION(ARGUMENT, seed) of the named file; unset, it
    does nothing; a value not of the form PATH:FUNCTION:ARGUMENT is refused naming the variable."""
    from fpgym.eval.job_hook import call_hook

    probe = tmp_path / "probe.py"
    probe.write_text("def probe(argument, seed):\n    raise ValueError(f'{argument}|{seed}')\n")
    with pytest.raises(ValueError, match=r"^a:b\|3$"):
        call_hook(f"{probe}:probe:a:b", 3)
    call_hook(None, 3)
    with pytest.raises(RuntimeError, match=f"{HOOK_ENV} must be PATH:FUNCTION:ARGUMENT"):
        call_hook("no-colon", 1)
