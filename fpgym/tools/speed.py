"""The speed benchmark suite (a script, never a timed test): ``python -m fpgym.tools.speed [--env ID ... | all]``.

For every id, in one run, each id in a fresh child process (so that its peak memory is its own):

* **raw** — a Python loop of ``mj_step(m, d)`` (one physics step per call) on the env's own scene from its
  reset state, the controls held;
* **zero** — ``env.step`` with a zero action (``gym.make``'s wrappers included);
* **expert** — ``env.step`` with the expert in the loop, whole seeded episodes (its cost per call timed
  apart);
* **physics alone on the expert's trajectory** — the expert episode's physics replayed from its recorded
  states without env or controller: the ceiling of any real-time factor with a controller in the loop;
* **residual** — :class:`fpgym.wrappers.Residual` (scale 0.01, a policy step per env step) with a zero
  residual: the expert plus the wrapper (its policy observation and reward);

each loop over the same number of physics steps (one expert episode's, at least ``--physics-steps``),
interleaved, timed in process CPU time, best of ``--repeats`` (on a shared machine noise only ever slows a
run down). Reported: physics steps/s, env steps/s, the ratio of physics steps/s inside ``env.step`` to the raw
loop's, the real-time factor (simulated s per CPU s, one core), the peak resident memory of the child process
(and of its imports alone), and — in this process — ``evaluate.py``'s episode throughput (expert episodes per
wall-clock second) with 1 and 2 local workers (best of 2 interleaved runs each).

A second table splits each id's control step with the expert in the loop into physics (the replay), the rest of
``env.step`` (the env), the expert, and what :class:`~fpgym.wrappers.Residual` adds [µs].

Then, for the ``--training`` ids, residual SAC's training throughput with ``train.py``'s defaults (policy steps
per second of ``model.learn``) beside its env's own (the same wrappers, a zero residual). With ``--peer-python
PATH`` (an interpreter with robosuite 1.5, which needs MuJoCo 3), a side-by-side row: ``PumaPolish-v0`` with its
expert against robosuite's Wipe (:mod:`fpgym.tools.peer_robosuite`), each in fresh processes, rounds interleaved.

With ``--model RUN`` (a saved run's folder or ``model.zip``; needs the train extra), a saved policy's evaluation
episode against the expert's on the run's env and kwargs, in this process as ``evaluate.py`` runs them (one torch
thread, the run's wrappers), warmed up, interleaved, best of ``--repeats`` wall-clock times each.

Targets (the project's own speed targets): zero-action ratio ≥ 0.8; expert-in-the-loop ≥ 10× real time; 2 workers
≥ 1.6× one worker where the machine has two physical cores; PumaPolish with its expert ≥ 1.5× robosuite Wipe's
real-time factor; a saved model's episode within 1.5× the expert's.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
from typing import Any

TARGET_RATIO, TARGET_RTF, TARGET_SPEEDUP, TARGET_PEER = 0.8, 10.0, 1.6, 1.5
TARGET_MODEL = 1.5
"""A saved model's evaluation episode at most this many times the expert's (:func:`model_vs_expert`)."""


def _rss_mb() -> float:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")  # pragma: no cover - not Linux


def measure(
    env_id: str, physics_steps: int = 20_000, repeats: int = 5, env_kwargs: dict[str, Any] | None = None, seed: int = 0
) -> dict[str, Any]:
    """The single-process figures of one id (see the module docstring)."""
    import gymnasium as gym
    import mujoco
    import numpy as np

    import fpgym
    from fpgym.wrappers import Residual

    rss_imports = _rss_mb()
    kwargs = dict(env_kwargs or {})
    env = gym.make(env_id, **kwargs)
    base = env.unwrapped
    model, data = base.model, base.data
    substeps = base.plant.substeps
    dt = float(model.opt.timestep)
    expert = fpgym.make_expert(env)
    residual = Residual(gym.make(env_id, **kwargs))  # in the expert's default residual space, at its authority
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    residual_zero = np.zeros(residual.action_space.shape, dtype=np.float32)

    spec = mujoco.mjtState.mjSTATE_INTEGRATION | mujoco.mjtState.mjSTATE_WARMSTART  # the solver starts as it did
    size = mujoco.mj_stateSize(model, spec)

    def expert_episode() -> np.ndarray:
        """One expert episode; returns the physics state (controls and applied forces included) at the start
        of every control period."""
        obs, _ = env.reset(seed=seed)
        states = []
        while True:
            state = np.empty(size)
            mujoco.mj_getState(model, data, state, spec)
            states.append(state)
            obs, _, terminated, truncated, _ = env.step(expert(obs))
            if terminated or truncated:
                return np.array(states)

    states = expert_episode()
    n_env = max(len(states), -(-physics_steps // substeps))  # whole episodes, at least physics_steps
    n_phys = n_env * substeps

    def replay() -> float:
        """Physics alone along the expert's trajectory: from each period's state (controls and the IRB140 servos'
        setpoints and rates included), its physics steps — the real-time factor no controller in the loop can
        beat."""
        t0 = time.process_time()
        for state in states:
            mujoco.mj_setState(model, data, state, spec)
            mujoco.mj_step(model, data, substeps)
        return len(states) * substeps / (time.process_time() - t0)

    def raw() -> float:
        env.reset(seed=seed)
        t0 = time.process_time()
        for _ in range(n_phys):
            mujoco.mj_step(model, data)
        return n_phys / (time.process_time() - t0)

    def loop(e: Any, policy: Any) -> tuple[float, float]:
        obs, _ = e.reset(seed=seed)
        spent = 0
        t0 = time.process_time()
        for _ in range(n_env):
            if policy is None:
                action = zero
            else:
                c0 = time.perf_counter_ns()
                action = policy(obs)
                spent += time.perf_counter_ns() - c0
            obs, _, terminated, truncated, _ = e.step(action)
            if terminated or truncated:
                obs, _ = e.reset(seed=seed)
        return n_env / (time.process_time() - t0), spent * 1e-3 / n_env

    runs: dict[str, list[float]] = {"raw": [], "zero": [], "expert": [], "residual": [], "expert_us": [], "replay": []}
    for _ in range(repeats):
        runs["raw"].append(raw())
        runs["replay"].append(replay())
        runs["zero"].append(loop(env, None)[0])
        rate, cost = loop(env, expert)
        runs["expert"].append(rate)
        runs["expert_us"].append(-cost)
        runs["residual"].append(loop(residual, lambda obs: residual_zero)[0])
    raw_rate, zero_rate, expert_rate, residual_rate = (max(runs[k]) for k in ("raw", "zero", "expert", "residual"))
    env.close()
    residual.close()
    expert_us = -max(runs["expert_us"])
    physics_us = 1e6 * substeps / max(runs["replay"])  # per control step, along the expert's trajectory
    return {
        "env": env_id,
        "env_kwargs": kwargs,
        "timestep_s": dt,
        "substeps": substeps,
        "control_dt_s": dt * substeps,
        "env_steps": n_env,
        "episode_steps": len(states),
        "raw_physics_steps_per_s": raw_rate,
        "zero_env_steps_per_s": zero_rate,
        "expert_env_steps_per_s": expert_rate,
        "residual_env_steps_per_s": residual_rate,
        "ratio_zero_vs_raw": zero_rate * substeps / raw_rate,
        "ratio_expert_vs_raw": expert_rate * substeps / raw_rate,
        "ratio_residual_vs_expert": residual_rate / expert_rate,
        "rtf_raw": raw_rate * dt,
        "rtf_physics_on_expert_trajectory": max(runs["replay"]) * dt,
        "rtf_zero": zero_rate * substeps * dt,
        "rtf_expert": expert_rate * substeps * dt,
        "rtf_residual": residual_rate * substeps * dt,
        "expert_us_per_step": expert_us,
        "split_us": {  # per control step: the expert loop = physics + env + expert; Residual adds the wrapper
            "physics": physics_us,
            "env": 1e6 / expert_rate - expert_us - physics_us,
            "expert": expert_us,
            "wrapper": 1e6 / residual_rate - 1e6 / expert_rate,
        },
        "rss_imports_mb": rss_imports,
        "rss_peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def worker_throughput(
    env_id: str, episodes: int = 6, env_kwargs: dict[str, Any] | None = None, repeats: int = 2
) -> dict[str, float]:
    """``evaluate.py``'s expert episodes per wall-clock second with 1 and 2 local workers (the process pool's
    start-up included), the same seeds; the runs interleaved, best of ``repeats`` each."""
    from fpgym.eval.runner import run_jobs

    jobs = [(env_id, "expert", seed) for seed in range(episodes)]
    best = {1: 0.0, 2: 0.0}
    for _ in range(repeats):
        for workers in (1, 2):
            t0 = time.perf_counter()
            run_jobs(jobs, env_kwargs, workers=workers, progress=False)
            best[workers] = max(best[workers], episodes / (time.perf_counter() - t0))
    return {"episodes_per_s_1": best[1], "episodes_per_s_2": best[2], "speedup_2_vs_1": best[2] / best[1]}


def training_throughput(env_id: str, steps: int = 3000, warmup: int = 600) -> dict[str, float]:
    """Residual SAC training with ``train.py``'s defaults (one torch thread, one env in the learner's process,
    one update per 8 transitions): policy steps per wall-clock second of ``model.learn`` after a warm-up that
    fills the buffer, beside the run's env alone (zero residual, same wrappers) — in this process (needs the
    ``train`` extra)."""
    import tempfile

    import numpy as np

    from fpgym.extras import require

    require("train", "torch", "stable_baselines3", what="the training throughput measurement")
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from fpgym.learn.rl_training import TrainConfig, _env_fn, build_model

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory(prefix="fpgym-bench-") as out:
        cfg = TrainConfig(env=env_id, out=out, learning_starts=min(warmup, steps))
        venv = VecNormalize(DummyVecEnv([_env_fn(cfg, 0)]), norm_reward=False)
        venv.reset()
        zero = np.zeros((1, *venv.action_space.shape), dtype=np.float32)
        t0 = time.perf_counter()
        for _ in range(steps):
            venv.step(zero)
        env_rate = steps / (time.perf_counter() - t0)
        model = build_model(cfg, venv)
        model.learn(warmup)
        t0 = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        rate = steps / (time.perf_counter() - t0)
        venv.close()
    return {
        "env": env_id,
        "train_policy_steps_per_s": rate,
        "env_policy_steps_per_s": env_rate,
        "policy_period": cfg.policy_period,
    }


def expert_rtf(env_id: str, episodes: int = 1, seed: int = 0) -> float:
    """The real-time factor (simulated s per process CPU s) of ``episodes`` whole seeded episodes with the
    expert in the loop, after one untimed episode (env built and reset outside the timing)."""
    import gymnasium as gym

    import fpgym

    env = gym.make(env_id)
    expert = fpgym.make_expert(env)
    simulated = cpu = 0.0
    for k in range(-1, episodes):
        obs, _ = env.reset(seed=seed + max(k, 0))
        steps = 0
        t0 = time.process_time()
        while True:
            obs, _, terminated, truncated, _ = env.step(expert(obs))
            steps += 1
            if terminated or truncated:
                break
        if k >= 0:
            cpu += time.process_time() - t0
            simulated += steps * env.unwrapped.control_dt
    env.close()
    return simulated / cpu


def model_vs_expert(run: str, repeats: int = 3, seed: int = 1) -> dict[str, Any]:
    """One evaluation episode of the saved run ``run`` against one of the expert on the run's env and kwargs
    (:func:`fpgym.eval.runner.rollout`, as ``evaluate.py`` runs them), after a warm-up of each (imports, numba,
    torch); interleaved, best of ``repeats`` wall-clock times each."""
    from fpgym.eval.runner import rollout
    from fpgym.policies.saved_run import load_run

    spec = load_run(run).spec
    kwargs = {k: v for k, v in spec.env_kwargs.items() if k != "randomize"}
    rollout(spec.env, "expert", seed, kwargs)
    rollout(spec.env, run, seed, kwargs)
    best = {"expert": math.inf, "model": math.inf}
    for _ in range(repeats):
        for name, policy in (("expert", "expert"), ("model", run)):
            t0 = time.perf_counter()
            rollout(spec.env, policy, seed, kwargs)
            best[name] = min(best[name], time.perf_counter() - t0)
    return {
        "env": spec.env,
        "run": run,
        "expert_episode_s": best["expert"],
        "model_episode_s": best["model"],
        "ratio": best["model"] / best["expert"],
    }


def side_by_side(peer_python: str, env_id: str = "fpgym/PumaPolish-v0", rounds: int = 3) -> dict[str, Any]:
    """fpgym's ``env_id`` with its expert against robosuite's Wipe (:mod:`fpgym.tools.peer_robosuite`, run by the
    interpreter ``peer_python``), each in its own fresh process, the rounds interleaved, best of each."""
    peer_script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "peer_robosuite.py")
    code = "import sys; from fpgym.tools.speed import expert_rtf; print(expert_rtf(sys.argv[1]))"
    ours, peer = [], []
    info: dict[str, Any] = {}
    for _ in range(rounds):
        proc = subprocess.run([sys.executable, "-c", code, env_id], capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"side-by-side run of {env_id} failed:\n{proc.stderr}")
        ours.append(float(proc.stdout.strip().splitlines()[-1]))
        proc = subprocess.run([peer_python, peer_script, "--repeats", "1"], capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"the peer ({peer_python} {peer_script}) failed:\n{proc.stderr[-2000:]}")
        info = json.loads(proc.stdout.strip().splitlines()[-1])
        peer.append(float(info["rtf"]))
    return {
        "env": env_id,
        "rtf": max(ours),
        "peer": info,
        "peer_rtf": max(peer),
        "ratio": max(ours) / max(peer),
        "rounds": rounds,
    }


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    import mujoco
    import numpy as np

    model, cores = platform.processor() or platform.machine(), set()
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            physical = core = None
            for line in f:
                key, _, value = line.partition(":")
                key, value = key.strip(), value.strip()
                if key == "model name":
                    model = value
                elif key == "physical id":
                    physical = value
                elif key == "core id":
                    core = value
                elif not key and core is not None:
                    cores.add((physical, core))
                    physical = core = None
            if core is not None:
                cores.add((physical, core))
    except OSError:  # pragma: no cover - not Linux
        pass
    return {
        "cpu": model,
        "logical_cpus": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "physical_cores": len(cores) or None,
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "date": datetime.date.today().isoformat(),
    }


def _child(env_id: str, physics_steps: int, repeats: int, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    code = (
        "import json, sys; from fpgym.tools.speed import measure; "
        "print(json.dumps(measure(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), json.loads(sys.argv[4]))))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, env_id, str(physics_steps), str(repeats), json.dumps(env_kwargs)],
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark of {env_id} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _training_child(env_id: str, steps: int) -> dict[str, Any]:
    code = (
        "import json, sys; from fpgym.tools.speed import training_throughput; "
        "print(json.dumps(training_throughput(sys.argv[1], int(sys.argv[2]), min(600, int(sys.argv[2])))))"
    )
    proc = subprocess.run([sys.executable, "-c", code, env_id, str(steps)], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"training benchmark of {env_id} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def markdown(results: list[dict[str, Any]], info: dict[str, Any]) -> str:
    """The README's table of :func:`run`'s results, with the machine and a line per target."""
    head = (
        "| id | physics dt / control dt | raw `mj_step` [steps/s] | zero action [env steps/s] | ratio zero/raw "
        "| expert [env steps/s] | expert RTF | physics alone on the expert's path, RTF | expert [µs/step] "
        "| Residual [env steps/s] | Residual/expert | peak RSS (imports) [MB] "
        "| evaluate.py 1 → 2 workers [episodes/s] |"
    )
    lines = [head, "|" + "---|" * 13]
    for r in results:
        w = r.get("workers", {})
        workers = (
            f"{w['episodes_per_s_1']:.2f} → {w['episodes_per_s_2']:.2f} ({w['speedup_2_vs_1']:.2f}×; "
            f"{w.get('episodes', '?')} ep.)"
            if w
            else "–"
        )
        setting = "".join(f", {k}={v}" for k, v in r["env_kwargs"].items())
        lines.append(
            f"| {r['env'].removeprefix('fpgym/')}{setting} "
            f"| {r['timestep_s'] * 1e3:g} ms / {r['control_dt_s'] * 1e3:g} ms "
            f"| {r['raw_physics_steps_per_s']:,.0f} | {r['zero_env_steps_per_s']:,.0f} | {r['ratio_zero_vs_raw']:.2f} "
            f"| {r['expert_env_steps_per_s']:,.0f} | {r['rtf_expert']:.1f}× "
            f"| {r['rtf_physics_on_expert_trajectory']:.1f}× "
            f"| {r['expert_us_per_step']:.0f} "
            f"| {r['residual_env_steps_per_s']:,.0f} | {r['ratio_residual_vs_expert']:.2f} "
            f"| {r['rss_peak_mb']:.0f} ({r['rss_imports_mb']:.0f}) | {workers} |"
        )
    lines += [
        "",
        "Per control step, with the expert in the loop [µs] (physics: replayed alone along the expert's "
        "trajectory; env: the rest of `env.step`; Residual: what its wrapper adds):",
        "",
        "| id | physics | env | expert | Residual wrapper | total (expert loop) | expert RTF |",
        "|" + "---|" * 7,
    ]
    for r in results:
        sp = r["split_us"]
        setting = "".join(f", {k}={v}" for k, v in r["env_kwargs"].items())
        total = sp["physics"] + sp["env"] + sp["expert"]
        lines.append(
            f"| {r['env'].removeprefix('fpgym/')}{setting} | {sp['physics']:.1f} | {sp['env']:.1f} "
            f"| {sp['expert']:.1f} | {sp['wrapper']:.1f} | {total:.1f} | {r['rtf_expert']:.1f}× |"
        )
    cores = info.get("physical_cores")
    lines += [
        "",
        f"Machine: {info['cpu']}, {info['physical_cores']} physical cores / {info['usable_cpus']} usable CPUs, "
        f"Python {info['python']}, MuJoCo {info['mujoco']}, NumPy {info['numpy']}, {info['date']}.",
        "",
    ]
    checks = [
        ("zero-action ratio", f"≥ {TARGET_RATIO}", "ratio_zero_vs_raw", TARGET_RATIO, "{:.2f}"),
        ("expert-in-the-loop real-time factor", f"≥ {TARGET_RTF:g}×", "rtf_expert", TARGET_RTF, "{:.1f}×"),
        ("2 workers vs 1", f"≥ {TARGET_SPEEDUP}×", "speedup_2_vs_1", TARGET_SPEEDUP, "{:.2f}×"),
    ]
    for label, target, key, bound, fmt in checks:
        for title, group in (
            ("defaults", [r for r in results if not r["env_kwargs"]]),
            ("other settings", [r for r in results if r["env_kwargs"]]),
        ):
            rows = [r for r in group if key in r or key in r.get("workers", {})]
            if not rows:
                continue
            value = {id(r): r.get(key, r.get("workers", {}).get(key)) for r in rows}
            missed = [
                f"{r['env'].removeprefix('fpgym/')}{''.join(f', {k}={v}' for k, v in r['env_kwargs'].items())} "
                f"{fmt.format(value[id(r)])}"
                for r in rows
                if value[id(r)] < bound
            ]
            line = f"- {label} {target}, {title}: {len(rows) - len(missed)}/{len(rows)} met"
            line += f" (missed: {'; '.join(missed)})" if missed else ""
            if key == "speedup_2_vs_1" and (cores or 0) < 2:
                line += f" — the machine has {cores} physical core(s)"
            lines.append(line)
    return "\n".join(lines)


def run(
    env_ids: list[str],
    physics_steps: int,
    repeats: int,
    episodes: int,
    extra: dict[str, Any] | None = None,
    extra_for: str = "",
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Measures every id (each in a child process), then its worker throughput; one result per id with its
    defaults, and one more with the ``extra`` kwargs for the ids ``extra_for`` names (``"drives"``: the PUMA ids,
    ``"link"``: the IRB140 ids, or one id; empty: every id)."""
    from fpgym.policies.registry import interface_kind

    results = []
    for env_id in env_ids:
        wanted = extra and (not extra_for or extra_for in (env_id, interface_kind(env_id)))
        for kwargs in [{}] + ([extra] if wanted else []):
            if progress:
                print(f"measuring {env_id} {kwargs or ''}", file=sys.stderr, flush=True)
            result = _child(env_id, physics_steps, repeats, kwargs)
            if episodes > 0:  # at least ≈ 5 s of one worker's episodes: a pool's start-up must not dominate
                episode_s = result["episode_steps"] / result["expert_env_steps_per_s"]
                n = max(episodes, 2 * math.ceil(2.5 / episode_s))
                result["workers"] = worker_throughput(env_id, n, kwargs, max(1, min(repeats, 2)))
                result["workers"]["episodes"] = n
            results.append(result)
    return results


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", nargs="+", default=["all"], help="ids, or 'all' (default)")
    parser.add_argument(
        "--physics-steps", type=int, default=20_000, help="physics steps per loop at least (whole expert episodes)"
    )
    parser.add_argument("--repeats", type=int, default=5, help="interleaved runs of each loop (best reported)")
    parser.add_argument(
        "--episodes",
        type=int,
        default=6,
        help="episodes per worker-throughput run, at least (more for short episodes; 0: skip)",
    )
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="an extra row per id with these env kwargs (e.g. timestep=0.0002), besides the defaults",
    )
    parser.add_argument(
        "--set-for",
        default="",
        help="only these ids get the --set row: drives (the PUMA's), link (the IRB140's) or one id",
    )
    parser.add_argument(
        "--training",
        nargs="*",
        default=["fpgym/PumaPolish-v0"],
        metavar="ID",
        help="ids whose residual-SAC training throughput to measure (none: skip; needs the train extra)",
    )
    parser.add_argument("--training-steps", type=int, default=3000, help="policy steps of each training measurement")
    parser.add_argument(
        "--peer-python",
        metavar="PATH",
        help="an interpreter with robosuite 1.5 (MuJoCo 3): adds the side-by-side row of "
        "PumaPolish-v0 with its expert against robosuite's Wipe (fpgym/tools/peer_robosuite.py)",
    )
    parser.add_argument("--peer-rounds", type=int, default=3, help="interleaved side-by-side rounds (best of each)")
    parser.add_argument(
        "--model",
        nargs="*",
        default=[],
        metavar="RUN",
        help="saved runs whose evaluation episode to time against the expert's (needs train)",
    )
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--markdown", help="write the table here")
    args = parser.parse_args(argv)
    import fpgym
    from fpgym.validation import parse_kwargs

    env_ids = fpgym.registered_ids() if args.env == ["all"] else args.env
    try:
        extra = parse_kwargs(args.set)
    except ValueError as e:
        parser.error(str(e))
    if args.set_for not in ("", "drives", "link", *env_ids):
        parser.error(f"--set-for must be drives, link or one of the measured ids, not {args.set_for!r}")
    if args.training or args.model:  # measured in child processes: the extra is named here, before anything is measured
        from fpgym.extras import require_or_exit

        require_or_exit(
            parser.prog,
            "train",
            "torch",
            "stable_baselines3",
            what="--training (give --training with no id to leave it out)" if args.training else "--model",
        )
    results = run(env_ids, args.physics_steps, args.repeats, args.episodes, extra, args.set_for)
    info = machine()
    table = markdown(results, info)
    training = [_training_child(env_id, args.training_steps) for env_id in args.training]
    if training:
        table += (
            "\n\n| id | residual SAC training [policy steps/s] | its env alone, zero residual [policy steps/s] "
            "| env steps per policy step |\n|---|---|---|---|\n"
        )
        table += "\n".join(
            f"| {t['env'].removeprefix('fpgym/')} | {t['train_policy_steps_per_s']:.0f} "
            f"| {t['env_policy_steps_per_s']:.0f} | {t['policy_period']} |"
            for t in training
        )
    models = [model_vs_expert(run, max(1, args.repeats)) for run in args.model]
    if models:
        table += (
            "\n\n| saved model | env | its episode [s] | the expert's [s] | ratio (target ≤ "
            f"{TARGET_MODEL}×) |\n|---|---|---|---|---|\n"
        )
        table += "\n".join(
            f"| {m['run']} | {m['env'].removeprefix('fpgym/')} | {m['model_episode_s']:.2f} "
            f"| {m['expert_episode_s']:.2f} | {m['ratio']:.2f} "
            f"({'met' if m['ratio'] <= TARGET_MODEL else 'missed'}) |"
            for m in models
        )
    peer = side_by_side(args.peer_python, rounds=args.peer_rounds) if args.peer_python else None
    if peer is not None:
        p = peer["peer"]
        table += (
            "\n\n| side by side (fresh processes, interleaved, best of "
            f"{peer['rounds']}) | real-time factor (simulated s per CPU s) |\n|---|---|\n"
            f"| {peer['env'].removeprefix('fpgym/')}, expert in the loop (MuJoCo {info['mujoco']}) "
            f"| {peer['rtf']:.1f}× |\n"
            f"| {p['env']}, robosuite {p['robosuite']}, MuJoCo {p['mujoco']}, {p['timestep_s'] * 1e3:g} ms "
            f"physics, {p['control_hz']:g} Hz | {peer['peer_rtf']:.1f}× |\n\n"
            f"- {peer['env'].removeprefix('fpgym/')} vs robosuite Wipe ≥ {TARGET_PEER}×: {peer['ratio']:.2f}× "
            f"({'met' if peer['ratio'] >= TARGET_PEER else 'missed'})"
        )
    print(table)
    from fpgym.tools.outputs import prepare, wrote

    if args.json:
        with open(prepare(args.json), "w", encoding="utf-8") as f:
            json.dump(
                {"machine": info, "results": results, "training": training, "models": models, "side_by_side": peer},
                f,
                indent=2,
            )
        wrote(args.json)
    if args.markdown:
        with open(prepare(args.markdown), "w", encoding="utf-8") as f:
            f.write(table + "\n")
        wrote(args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
