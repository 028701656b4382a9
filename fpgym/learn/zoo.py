"""RL Baselines3 Zoo integration (extra ``zoo``): the residual runs of ``train.py`` through ``rl_zoo3.train``, and
their models scored by the benchmark protocol.

The zoo trains any registered id once ``--gym-packages`` imports the package that registers it, with the
hyperparameters of the env id in a YAML (``-conf``; the zoo's own files have no fpgym entry and fall back to their
``default``: plain SAC, 1e6 steps). The repository's ``hyperparams/fpgym_{sac,td3,ppo}.yml`` hold the residual runs
(``fpgym.wrappers.Residual`` named as the zoo's ``env_wrapper``, with
``fpgym.learn.rl_training.TrainConfig``'s settings)::

    python -m rl_zoo3.train --algo sac --env fpgym/PumaPolish-v0 --gym-packages fpgym.learn.zoo \\
        -conf hyperparams/fpgym_sac.yml --seed 0 --num-threads 1 --eval-freq -1 -f logs
    python -m fpgym.learn.zoo logs/sac/fpgym-PumaPolish-v0_1 --out runs/zoo_sac
    python baselines/evaluate.py --protocol --env fpgym/PumaPolish-v0 --policy expert runs/zoo_sac/model.zip

**The hook.** ``--gym-packages fpgym.learn.zoo`` (instead of ``fpgym``) imports this module inside the zoo's process:
it registers the ids and swaps the zoo's SAC and TD3 for the variants ``train.py`` uses, whose warm-up
(``learning_starts`` policy steps) acts with a zero residual plus Gaussian noise of 0.1 instead of SB3's uniform
actions over [-1, 1] (:func:`fpgym.learn.rl_training.build_model`). It matters: on ``fpgym/PumaPolish-v0`` (``train``
level, wrist sensor, scale 0.03, period 10, one episode, reset seed 1000000) the expert under uniform residuals
has e3 RMS 18.3 N and fails, under the zero-plus-noise warm-up 3.37 N and succeeds (zero residual: 1.11 N) — the
first 2000 transitions in the replay buffer are those. The swap is made only when the zoo is loaded
(``rl_zoo3.utils`` imported); otherwise importing this module changes nothing.

**Export.** A zoo run folder (``<log>/<algo>/<EnvName>_<n>/``: the model ``<EnvName>.zip``, its ``config.yml``,
``args.yml`` and ``vecnormalize.pkl``) does not say how :mod:`fpgym.eval.run_env` should rebuild its env; :func:`export`
writes it as an fpgym run — ``model.zip``, ``run.json`` (env, kwargs, the residual's settings read from the zoo's
``env_wrapper``) and ``obs_norm.npz`` (the VecNormalize statistics) — so ``evaluate.py`` scores it inside its
residual wrapper with its normalisation. A run without the residual wrapper (the zoo's plain run) is exported as a
residual over a zero expert with full authority, one env step per policy step and the env's own observation —
the same env, action for action.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import os
import pickle
import shutil
import sys
from typing import Any

import fpgym
from fpgym.policies.saved_run import MODEL_FILE, RunSpec, save_run

RESIDUAL = ("fpgym.wrappers.Residual", "fpgym.wrappers.residual.Residual")
PASSIVE = ("fpgym.wrappers.Scorecard", "fpgym.wrappers.scorecard.Scorecard", "stable_baselines3.common.monitor.Monitor")
"""Wrappers that do not change what the policy sees or does (the exported run adds the scorecard itself)."""
ALGOS = ("sac", "td3", "ppo", "a2c", "ddpg")
"""The zoo algorithms whose models :class:`fpgym.policies.saved_run.RunPolicy` loads (stable-baselines3's)."""


def install() -> bool:
    """Swaps the zoo's ``sac`` and ``td3`` for the zero-residual warm-up variants of :mod:`fpgym.learn.rl_training`
    (module docstring), once; returns whether the zoo is loaded (nothing to swap otherwise)."""
    zoo = sys.modules.get("rl_zoo3.utils")
    if zoo is None:
        return False
    from fpgym.learn.rl_training import _zero_warmup

    for name in ("sac", "td3"):
        cls = zoo.ALGOS[name]
        if not getattr(cls, "_fpgym_zero_warmup", False):
            variant = _zero_warmup(cls)
            variant._fpgym_zero_warmup = True
            zoo.ALGOS[name] = variant
    return True


def _read_yaml(path: str) -> dict[str, Any]:
    """A YAML file the zoo wrote, read with a safe loader that also takes its
    ``!!python/object/apply:collections.OrderedDict`` (as a dict; nothing else is constructed)."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def ordered(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
        pairs = loader.construct_sequence(node.value[0], deep=True) if node.value else []
        return {key: value for key, value in pairs}

    Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", ordered)
    with open(path, encoding="utf-8") as f:
        return yaml.load(f, Loader=Loader)


def _wrappers(config: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """The zoo's ``env_wrapper`` entry as ``(class path, kwargs)`` pairs, innermost first."""
    entry = config.get("env_wrapper")
    if entry is None:
        return []
    out = []
    for item in entry if isinstance(entry, list) else [entry]:
        if isinstance(item, dict):
            (name, kwargs), = item.items()
            out.append((str(name), dict(kwargs or {})))
        else:
            out.append((str(item), {}))
    return out


def _residual_defaults() -> dict[str, Any]:
    from fpgym.wrappers import Residual

    params = inspect.signature(Residual.__init__).parameters
    return {k: params[k].default for k in ("scale", "policy_period", "observation", "history", "reward", "space")}


def run_spec(run: str) -> tuple[RunSpec, str, str]:
    """How a zoo run's policy acts, as an fpgym run spec (module docstring, "Export").

    Args:
        run: the zoo's run folder (``<log>/<algo>/<EnvName>_<n>``).

    Returns:
        ``(spec, model path, folder of config.yml / vecnormalize.pkl)`` (``spec.obs_shape`` left empty).

    Raises:
        ValueError: not a zoo run folder, an algorithm :mod:`fpgym.policies.saved_run` cannot load, or a wrapper
            :mod:`fpgym.eval.run_env` cannot rebuild.
    """
    run = os.path.abspath(run)
    name = os.path.basename(run.rstrip(os.sep)).rsplit("_", 1)[0]
    params = os.path.join(run, name)
    model = os.path.join(run, f"{name}.zip")
    if not (os.path.isfile(os.path.join(params, "args.yml")) and os.path.isfile(model)):
        raise ValueError(f"{run} is not an rl_zoo3 run folder (no {name}.zip with {name}/args.yml)")
    args = _read_yaml(os.path.join(params, "args.yml"))
    config = _read_yaml(os.path.join(params, "config.yml"))
    algo = str(args["algo"])
    if algo not in ALGOS:
        raise ValueError(f"{run}: fpgym.policies.saved_run loads stable-baselines3's {', '.join(ALGOS)}, not {algo!r}")
    env_id = str(args["env"])
    env_kwargs = dict(config.get("env_kwargs") or args.get("env_kwargs") or {})
    settings = _residual_defaults()
    residual = False
    force_scale = None
    for wrapper, kwargs in _wrappers(config):
        if wrapper in RESIDUAL:
            unknown = set(kwargs) - set(settings) - {"weights"}
            if unknown or "expert" in kwargs:
                raise ValueError(f"{run}: cannot rebuild Residual kwargs {sorted(unknown | ({'expert'} & set(kwargs)))}")
            settings.update({k: v for k, v in kwargs.items() if k != "weights"})
            weights = kwargs.get("weights") or {}
            unknown = set(weights) - {"force_scale_n"} if isinstance(weights, dict) else {"weights"}
            if unknown:  # the reward does not act at evaluation, but what the run was trained with is recorded
                raise ValueError(f"{run}: cannot record Residual weights {sorted(unknown)}")
            force_scale = weights.get("force_scale_n")
            residual = True
        elif wrapper not in PASSIVE:
            raise ValueError(f"{run}: fpgym.eval.run_env cannot rebuild the wrapper {wrapper}")
    if not residual:  # the plain env: a zero expert, full authority, the env's own observation, every step
        settings.update(scale=1.0, policy_period=1, observation="env", reward="env", space="action")
    elif settings["scale"] is None or settings["space"] is None:  # the expert's defaults, as Residual takes them
        import gymnasium as gym

        from fpgym.wrappers import Residual

        with Residual(gym.make(env_id, **env_kwargs), space=settings["space"], scale=settings["scale"]) as env:
            settings.update(scale=env.scale, space=env.residual_space.name)
    extra = {"source": "rl_zoo3", "zoo_run": run, "seed": args.get("seed"), "hyperparams": config,
             "fpgym": fpgym.__version__}
    spec = RunSpec(env=env_id, env_kwargs=env_kwargs, algo=algo, residual=residual, scale=float(settings["scale"]),
                   policy_period=int(settings["policy_period"]), observation=str(settings["observation"]),
                   history=int(settings["history"]), reward=str(settings["reward"]), extra=extra,
                   space=str(settings["space"]), reward_force_scale_n=force_scale)
    return spec, model, params


def export(run: str, out: str, best: bool = False) -> str:
    """Writes a zoo run as an fpgym run folder (``model.zip``, ``run.json``, ``obs_norm.npz``) and returns the
    model's path, which ``baselines/evaluate.py --policy`` and :func:`fpgym.eval.runner.rollout` take.

    Args:
        run: the zoo's run folder.
        out: the fpgym run folder to write (created; its run files are replaced).
        best: export the zoo's ``best_model.zip`` (written when it evaluated during training) instead of the last.
    """
    from fpgym.policies.saved_run import load_run

    spec, model, params = run_spec(run)
    if best:
        model = os.path.join(os.path.dirname(model), "best_model.zip")
        if not os.path.isfile(model):
            raise ValueError(f"{run} has no best_model.zip (the zoo writes it only when it evaluates)")
    os.makedirs(out, exist_ok=True)
    target = os.path.join(out, MODEL_FILE)
    shutil.copyfile(model, target)
    for stale in ("run.json", "obs_norm.npz"):
        if os.path.exists(os.path.join(out, stale)):
            os.remove(os.path.join(out, stale))
    norm = None
    stats = os.path.join(params, "vecnormalize.pkl")
    if os.path.isfile(stats):
        with open(stats, "rb") as f:
            norm = pickle.load(f)  # SB3's VecNormalize (statistics only), as the zoo saved it
        if not norm.norm_obs:
            norm = None
    shape = tuple(load_run(target).model.observation_space.shape)
    spec = dataclasses.replace(spec, obs_shape=shape)
    if norm is not None:
        save_run(out, spec, norm.obs_rms, norm.clip_obs, norm.epsilon)
    else:
        save_run(out, spec)
    return target


def main(argv: list[str] | None = None) -> int:
    """``python -m fpgym.learn.zoo RUN --out DIR [--best]``: :func:`export`, then prints the model's path and spec."""
    parser = argparse.ArgumentParser(description="Export an rl_zoo3 run of an fpgym id as an fpgym run folder "
                                     "(model.zip, run.json, obs_norm.npz) for baselines/evaluate.py")
    parser.add_argument("run", help="the zoo's run folder, e.g. logs/sac/fpgym-PumaPolish-v0_1")
    parser.add_argument("--out", required=True, help="the fpgym run folder to write")
    parser.add_argument("--best", action="store_true", help="the zoo's best_model.zip instead of the last model")
    args = parser.parse_args(argv)
    try:
        path = export(args.run, args.out, args.best)
    except ValueError as exc:
        parser.error(str(exc))
    with open(os.path.join(args.out, "run.json"), encoding="utf-8") as f:
        record = json.load(f)
    print(f"{path}: {record['algo']} on {record['env']} {record['env_kwargs']}, "
          + (f"residual scale {record['scale']}, every {record['policy_period']} env steps"
             if record["residual"] else "the whole action (no residual)"))
    print(f"score it: python baselines/evaluate.py --protocol --env {record['env']} --policy expert {path}")
    return 0


install()

if __name__ == "__main__":
    sys.exit(main())
