"""Train a residual policy with stable-baselines3 on an fpgym env; ends with expert-vs-learned scorecards.

    python train.py --env fpgym/PumaPolish-v0 --set wrist_sensor=True --seed 0 --out runs/puma_sac
    python train.py --env fpgym/PumaPolish-v0 --set wrist_sensor=True --no-residual \\
        --out runs/puma_scratch  # from scratch
    python baselines/evaluate.py --policy runs/puma_sac/model.zip --randomize test --episodes 20

The policy acts every --policy-period env steps as a residual over the env's expert (fpgym.wrappers.Residual: its
observation — the expert's signals, task-frame errors, a history — and its reward), trained on the `train` level
behind VecNormalize. The PUMA's wrist sensor (--set wrist_sensor=True) is what lets it see the force error the
sensorless expert cannot (docs/residual.md). The run folder gets policy.pt (the weights), obs_norm.npz and run.json
(how it was trained, with the SHA-256 of each file: evaluate.py scores it exactly so, loading nothing by
unpickling), SB3's model.zip and vecnormalize.pkl, checkpoints/, tb/ (TensorBoard: `tensorboard --logdir runs`),
learning_curve.csv and learning_curve.png (full validation episodes of the deployed policy every --eval-freq steps,
from step 0), scorecards.json and scorecards.md (expert vs learned at the headline level, on the validation seeds
fpgym.eval.protocol.VALIDATION_SEEDS: disjoint from the protocol's reporting seeds, which baselines/evaluate.py and
baselines/learning_table.py use). The run is written in <out>.partial and renamed into place when complete, under
the lock <out>.lock: a second train.py into the same --out is refused; --overwrite replaces the whole folder.

A residual starts at the expert: its untrained deterministic action is exactly zero and its initial exploration
small (fpgym.learn.rl_training.start_at_zero), so a run shorter than --learning-starts scores as the expert;
--no-residual keeps stable-baselines3's initialisation. The learner (--recipe, default gated: docs/learning.md)
warms its critic up on the expert's own transitions with the actor frozen, explores little, normalises its
critics, and deploys a new actor only when it scores no worse than the deployed one on validation episodes.

A sweep runs independent trainings, one per combination of the values given to --env, --algo, --seed,
--scale, --policy-period and --randomize, as Ray tasks (extra ``ray``; --address for a cluster), each in its
own folder under --out, and writes sweep.json / sweep.md there:

    python train.py --sweep --env fpgym/PumaPolish-v0 --set wrist_sensor=True --seed 0 1 --scale 0.02 0.03 \\
        --out runs/sweep

Failures are per run (docs/scaleout.md): a run that raises, whose worker dies past --retries or that overruns
--timeout does not stop the others; every finished run's folder is published, sweep.json / sweep.md are written
from them, and the command ends with one line naming the failed runs, exit status 1. A retried run continues from
its last checkpoint (kept in <out>.partial/checkpoints; a failed run's <out>.partial is kept only if it holds
one), and --resume skips the runs whose folders are complete and valid and continues the rest. A run asking for
more CPUs (--n-envs) than the Ray cluster has: one line, exit 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING, NoReturn

if TYPE_CHECKING:
    from fpgym.learn.rl_training import TrainConfig


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.extras import require_or_exit

    require_or_exit("train.py", "train", "torch", "stable_baselines3", what="train.py")
    from fpgym.eval.scaleout import ResourceError
    from fpgym.learn.rl_training import ALGOS, WORKER_ERRORS, TrainConfig, WorkerDiedError, train
    from fpgym.learn.sweep import SweepFailures, default_timeout, finished_run, run_sweep, sweep_configs, sweep_table
    from fpgym.policies.saved_run import RunFileError, RunLock
    from fpgym.randomization import LEVELS
    from fpgym.residual.defaults import AUTHORITY, LEARNER, RECIPES, TRAINING

    d = TrainConfig()
    from fpgym.resources import robot_spec

    puma, irb = TRAINING["drives"], TRAINING["link"]  # the defaults table's (fpgym.residual.defaults)

    def hz(defaults: dict, robot: str) -> str:  # the policy's rate: its period of the robot's control period
        return f"{1.0 / (defaults['policy_period'] * robot_spec(robot)['kwargs']['control_dt']):.3g} Hz"

    p = argparse.ArgumentParser(description=__doc__, formatter_class=_Formatter)
    p.add_argument("--env", nargs="+", default=[d.env], help="env id (several with --sweep)")
    p.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="more env kwargs (Python literals), e.g. --set wrist_sensor=True",
    )
    p.add_argument("--algo", nargs="+", choices=ALGOS, default=[d.algo], help="SB3 algorithm (several with --sweep)")
    p.add_argument(
        "--timesteps",
        type=int,
        help=f"policy steps (default: the robot's, fpgym.residual.defaults: "
        f"PUMA {puma['timesteps']}, IRB140 {irb['timesteps']})",
    )
    p.add_argument("--n-envs", type=int, default=d.n_envs, help="parallel envs (SubprocVecEnv when > 1)")
    p.add_argument("--seed", type=int, nargs="+", default=[d.seed], help="training seed (several with --sweep)")
    p.add_argument(
        "--residual",
        action=argparse.BooleanOptionalAction,
        default=d.residual,
        help="learn a residual over the expert (--no-residual: the whole action, from scratch)",
    )
    p.add_argument(
        "--expert",
        default=d.expert,
        help="the classical controller the residual is over (e.g. expert-wrist, with --set wrist_sensor=True)",
    )
    p.add_argument(
        "--space",
        help="the expert's residual space (default: its own; PUMA: action, the voltages; "
        "IRB140: task, its force set point, position, orientation and gains; docs/residual.md)",
    )
    p.add_argument(
        "--scale",
        type=float,
        nargs="+",
        default=[None],
        help=f"residual authority in the space's units (default: PUMA {AUTHORITY['puma.action'].default:g}, "
        f"IRB140 task {irb['scale']['task']:g}; from scratch: {AUTHORITY['zero.action'].default:g})",
    )
    p.add_argument(
        "--policy-period",
        type=int,
        nargs="+",
        default=[None],
        help=f"env steps per policy step (default: PUMA {puma['policy_period']}, a {hz(puma, 'puma')} "
        f"policy; IRB140 {irb['policy_period']}, a {hz(irb, 'irb140')} one: every period of its link)",
    )
    p.add_argument(
        "--observation",
        choices=("policy", "env"),
        default=d.observation,
        help="the residual wrapper's observation (policy: env obs + expert signals + errors + history)",
    )
    p.add_argument("--history", type=int, default=d.history, help="policy steps of error history in the observation")
    p.add_argument("--reward", choices=("residual", "env"), default=d.reward, help="the residual reward, or the env's")
    p.add_argument(
        "--reward-force-scale",
        type=float,
        help=f"the residual reward's force scale [N] (default: PUMA the task's, IRB140 "
        f"{irb['reward_force_scale_n']:g} N)",
    )
    p.add_argument(
        "--randomize",
        nargs="+",
        choices=LEVELS,
        default=[d.randomize],
        help="training level (the protocol trains on train; the id must have it: -v0 none/train/test, -v1 "
        "none/train/ood-near/ood-far)",
    )
    p.add_argument("--out", default=d.out, help="run folder (of the sweep's run folders with --sweep)")
    p.add_argument("--overwrite", action="store_true", help="replace a run already in --out")
    p.add_argument(
        "--eval-episodes",
        type=int,
        default=d.eval_episodes,
        help="held-out episodes at the id's headline level (-v0: test, -v1: train) at the end, on the validation "
        "seeds (at most 20; never the "
        "protocol's reporting seeds)",
    )
    p.add_argument(
        "--eval-freq",
        type=int,
        default=d.eval_freq,
        help="policy steps between the learning curve's validation evaluations (and the gate's checks)",
    )
    p.add_argument("--checkpoint-freq", type=int, default=d.checkpoint_freq, help="policy steps between checkpoints")
    p.add_argument(
        "--torch-threads",
        type=int,
        default=d.torch_threads,
        help="torch threads of the learner (more are far slower on a 2-core machine)",
    )
    p.add_argument("--net-arch", type=int, nargs="+", default=list(d.net_arch), help="hidden layer sizes")
    p.add_argument("--batch-size", type=int, default=d.batch_size)
    p.add_argument(
        "--learning-starts",
        type=int,
        help=f"SAC/TD3: policy steps with a zero residual (plus noise) before learning (default: PUMA "
        f"{puma['learning_starts']}, IRB140 {irb['learning_starts']})",
    )
    p.add_argument(
        "--train-freq",
        type=int,
        help=f"SAC/TD3: vector-env steps between updates (default: PUMA {puma['train_freq']}, IRB140 "
        f"{irb['train_freq']})",
    )
    p.add_argument("--gradient-steps", type=int, default=d.gradient_steps, help="SAC/TD3: gradient steps per update")
    p.add_argument(
        "--recipe",
        choices=list(RECIPES),
        help=f"the residual learner's recipe, each adding one component to the one before (docs/learning.md): "
        f"{', '.join(RECIPES)} (default: {LEARNER['recipe']} for a residual of SAC/TD3, else plain)",
    )
    p.add_argument(
        "--critic-warmup",
        type=int,
        help=f"policy steps after --learning-starts in which only the critic learns, the actor frozen (default: "
        f"PUMA {puma['critic_warmup']}, IRB140 {irb['critic_warmup']})",
    )
    p.add_argument("--no-progress-bar", action="store_true")
    p.add_argument("--sweep", action="store_true", help="run every combination of the listed values")
    p.add_argument(
        "--backend",
        choices=("ray", "local"),
        default="ray",
        help="--sweep: Ray tasks or one run after another in this process",
    )
    p.add_argument("--address", help="--sweep on Ray: the cluster (None: $RAY_ADDRESS, else a local instance)")
    p.add_argument("--num-cpus", type=int, help="--sweep on a local Ray instance: its CPUs (None: all)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="skip the runs whose folders are complete and valid (same settings); continue the others "
        "from their checkpoints in <out>.partial",
    )
    p.add_argument(
        "--retries",
        type=int,
        default=3,
        help="--sweep: reruns of a run whose worker process died (Ray's max_retries; --backend local: a "
        "dead vector-env worker); a rerun continues from its last checkpoint",
    )
    p.add_argument(
        "--retry-exceptions", action="store_true", help="--sweep: also rerun a run that raised (up to --retries times)"
    )
    p.add_argument(
        "--timeout",
        type=float,
        metavar="S",
        help="--sweep on Ray: seconds a run may take before it is cancelled (default: 120 + 0.1 x "
        "timesteps + 180 x eval-episodes)",
    )
    a = p.parse_args(argv)
    for name in (
        "timesteps",
        "n_envs",
        "eval_episodes",
        "eval_freq",
        "checkpoint_freq",
        "torch_threads",
        "batch_size",
        "train_freq",
        "gradient_steps",
    ):
        if getattr(a, name) is not None and getattr(a, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(a, name)}")
    from fpgym.eval.protocol import VALIDATION_SEEDS

    if a.eval_episodes > len(VALIDATION_SEEDS):
        p.error(f"--eval-episodes must be <= {len(VALIDATION_SEEDS)} (the validation seeds), got {a.eval_episodes}")
    if a.retries < 0:
        p.error(f"--retries must be >= 0, got {a.retries}")
    if a.timeout is not None and not a.timeout > 0:
        p.error(f"--timeout must be > 0, got {a.timeout}")
    if a.timeout is not None and not (a.sweep and a.backend == "ray"):
        p.error("--timeout needs --sweep on the ray backend (a run in this process cannot be abandoned)")
    if (a.learning_starts is not None and a.learning_starts < 0) or a.history < 0:
        p.error("--learning-starts and --history must be >= 0")
    if any(period is not None and period < 1 for period in a.policy_period) or any(
        scale is not None and not scale >= 0 for scale in a.scale
    ):
        p.error("--policy-period must be >= 1 and --scale >= 0")
    import fpgym
    from fpgym.registration import command_line_kwargs

    for env_id in a.env:
        if env_id not in fpgym.registered_ids():
            p.error(f"unknown env {env_id!r}; choose one of {', '.join(fpgym.registered_ids())}")
    try:
        env_kwargs = command_line_kwargs(a.set, a.env, "--randomize")
    except ValueError as e:
        p.error(str(e))
    import gymnasium as gym

    for env_id in a.env:  # a bad value is refused here, in one line, before any worker starts
        try:
            gym.make(env_id, **env_kwargs).close()
        except (TypeError, ValueError) as exc:
            p.error(f"{env_id}: {exc}")
    grid = {
        "env": a.env,
        "algo": a.algo,
        "seed": a.seed,
        "scale": a.scale,
        "policy_period": a.policy_period,
        "randomize": a.randomize,
    }
    try:
        base = _config(a, env_kwargs)
    except ValueError as exc:
        p.error(str(exc))
    if a.sweep:
        try:
            configs = sweep_configs(base, grid)
        except ValueError as exc:
            p.error(str(exc))
        taken = [c.out for c in configs if os.path.exists(os.path.join(c.out, "run.json"))]
        if taken and not (a.overwrite or a.resume):
            p.error(f"{taken[0]} holds a run already (pass --overwrite to replace it, --resume to keep it)")
        for c in configs:
            _check_free(c.out, RunLock)
        print(f"sweep: {len(configs)} runs on the {a.backend} backend", flush=True)
        timeout = a.timeout
        if timeout is None and a.backend == "ray":
            timeout = [default_timeout(c) for c in configs]
        try:
            summaries = run_sweep(
                configs,
                a.backend,
                a.address,
                a.num_cpus,
                resume=a.resume,
                retries=a.retries,
                retry_exceptions=a.retry_exceptions,
                timeout=timeout,
            )
        except SweepFailures as exc:
            done = [s for s in exc.summaries if s is not None]
            if done:
                print(sweep_table(done))
            print(
                f"train.py: {len(exc.failures)} of {len(configs)} runs failed: "
                + "; ".join(str(f) for f in exc.failures)
                + f"; the {len(done)} finished runs are in {exc.root} (sweep.json, sweep.md); --resume runs only "
                "the rest",
                file=sys.stderr,
            )
            return 1
        except (RunFileError, FileExistsError, WorkerDiedError, ResourceError) as exc:
            _fail(str(exc))
        except WORKER_ERRORS as exc:
            _fail(f"a vector-env worker died ({type(exc).__name__}: {exc})")
        except OSError as exc:
            _fail(f"{a.out}: {type(exc).__name__}: {exc}")
        print(sweep_table(summaries))
        return 0
    several = [f"--{k.replace('_', '-')}" for k, v in grid.items() if len(v) > 1]
    if several:
        p.error(f"several values for {', '.join(several)}: add --sweep to run every combination")
    if a.resume:
        try:
            done = finished_run(base)
        except RunFileError as exc:
            _fail(str(exc))
        if done is not None:
            print(f"{a.out} is complete already (--resume): nothing to train")
            print(done["table"])
            return 0
    elif os.path.exists(os.path.join(a.out, "run.json")) and not a.overwrite:
        p.error(f"{a.out} holds a run already (pass --overwrite to replace it)")
    _check_free(a.out, RunLock)
    try:  # train takes the lock of --out first: refused there if another run took it meanwhile
        summary = train(base, resume=True) if a.resume else train(base)
    except (RunFileError, FileExistsError, WorkerDiedError) as exc:
        _fail(str(exc))
    except WORKER_ERRORS as exc:  # a worker gone before or after learning (SubprocVecEnv's start, its close)
        _fail(f"a vector-env worker died ({type(exc).__name__}: {exc})")
    except OSError as exc:  # --out cannot be written, say
        _fail(f"{a.out}: {type(exc).__name__}: {exc}")
    print(summary["table"])
    _curve_lines(base, summary["curve"])
    print(f"\nmodel: {summary['model']} ({summary['policy_steps_per_s']:.0f} policy steps/s)")
    return 0


def _curve_lines(cfg: TrainConfig, curve: list[dict]) -> None:
    """The learning curve's worst point against its base (step 0) and last point, printed, and its plot beside the
    run (``learning_curve.png``; with the viz extra)."""
    from fpgym.extras import MissingExtraError
    from fpgym.learn.rl_training import CURVE_PLOT
    from fpgym.learn.validation import MAX_DIP_RATIO, MAX_SUCCESS_DROP, curve_holds, worst_dip

    if not curve:
        return
    ratio, drop = worst_dip(curve)
    base, last = curve[0], curve[-1]
    print(
        f"\nlearning curve ({len(curve)} validation evaluations, {cfg.recipe}): base e3 RMS "
        f"{base['force_err_rms_n']:.3g} N, success {base['success']:.2f}; worst point {ratio:.2f}x the base's e3 RMS, "
        f"success {drop:.2f} below it ({'within' if curve_holds(curve) else 'outside'} {MAX_DIP_RATIO:g}x / "
        f"{MAX_SUCCESS_DROP:g}); last "
        f"{last['force_err_rms_n']:.3g} N, success {last['success']:.2f}"
    )
    try:
        from fpgym.tools.plots import validation_curves_figure

        label = f"{cfg.recipe} over {cfg.expert}" if cfg.residual else "from scratch"
        path = validation_curves_figure(
            {label: [curve]}, os.path.join(cfg.out, CURVE_PLOT), title=f"{cfg.env}, seed {cfg.seed}"
        )
        print(f"plot: {path}")
    except (ImportError, MissingExtraError):  # the viz extra missing: the curve is in learning_curve.csv
        pass


def _config(a: argparse.Namespace, env_kwargs: dict) -> TrainConfig:
    """The run's (the sweep's first) settings from the parsed arguments."""
    from fpgym.learn.rl_training import TrainConfig

    return TrainConfig(
        env=a.env[0],
        env_kwargs=env_kwargs,
        algo=a.algo[0],
        timesteps=a.timesteps,
        n_envs=a.n_envs,
        seed=a.seed[0],
        residual=a.residual,
        expert=a.expert,
        space=a.space,
        scale=a.scale[0],
        policy_period=a.policy_period[0],
        observation=a.observation,
        history=a.history,
        reward=a.reward,
        reward_force_scale_n=a.reward_force_scale,
        randomize=a.randomize[0],
        out=a.out,
        overwrite=a.overwrite,
        eval_episodes=a.eval_episodes,
        eval_freq=a.eval_freq,
        checkpoint_freq=a.checkpoint_freq,
        torch_threads=a.torch_threads,
        net_arch=tuple(a.net_arch),
        batch_size=a.batch_size,
        learning_starts=a.learning_starts,
        train_freq=a.train_freq,
        gradient_steps=a.gradient_steps,
        recipe=a.recipe,
        critic_warmup=a.critic_warmup,
        progress_bar=not a.no_progress_bar,
    )


def _fail(message: str) -> NoReturn:
    """One line on stderr, exit status 2 (argparse's for an error)."""
    print(f"train.py: error: {' '.join(str(message).split())}", file=sys.stderr)
    raise SystemExit(2)


def _check_free(out: str, lock_class: type) -> None:
    """Refuses, in one line, an ``--out`` whose lock a live run holds, before anything starts (a stale lock is
    taken over by the run)."""
    lock = lock_class(out)
    pid = lock.holder()
    if pid is not None:
        _fail(f"{out} is in use by another run (pid {pid}; lock {lock.path})")


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """--help shows the defaults and keeps the description's layout."""


if __name__ == "__main__":
    sys.exit(main())
