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
writes it as an fpgym run — ``policy.pt`` (the zip's ``policy.pth`` tensors), ``run.json`` (env, kwargs, the
residual's settings read from the zoo's ``env_wrapper``, the network, the files' hashes), ``obs_norm.npz`` (the
VecNormalize statistics) and the zip as ``model.zip`` — so ``evaluate.py`` scores it inside its residual wrapper
with its normalisation. Nothing is unpickled: not the zip's ``data`` (its base64 pickles), and ``vecnormalize.pkl``
only through a reader that rebuilds NumPy arrays and records every other object's state
(:func:`read_vecnormalize`), refusing any name it does not know (docs/security.md).

A run without the residual wrapper (the zoo's plain run) is exported as a
residual over a zero expert with full authority, one env step per policy step and the env's own observation —
the same env, action for action.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import json
import os
import pickle
import shutil
import sys
from types import SimpleNamespace
from typing import Any

import numpy as np

import fpgym
from fpgym.policies.saved_run import (
    ACTIVATIONS,
    MODEL_FILE,
    VECNORM_FILE,
    RunFileError,
    RunLock,
    RunSpec,
    begin_run,
    build_policy,
    network_record,
    norm_bytes,
    publish_run,
    read_norm,
    read_weights,
    save_run,
    zip_member,
)

RESIDUAL = (
    "fpgym.wrappers.Residual",
    "fpgym.residual.Residual",
    "fpgym.residual.wrapper.Residual",
    "fpgym.wrappers.residual.Residual",
)
"""The residual wrapper as a zoo config names it (the last: its path before 0.2, in runs exported from then)."""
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
    from fpgym.extras import require

    require("zoo", "yaml", what=f"reading the zoo's {os.path.basename(path)}")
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
            ((name, kwargs),) = item.items()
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
                raise ValueError(
                    f"{run}: cannot rebuild Residual kwargs {sorted(unknown | ({'expert'} & set(kwargs)))}"
                )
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
    extra = {
        "source": "rl_zoo3",
        "zoo_run": run,
        "seed": args.get("seed"),
        "hyperparams": config,
        "fpgym": fpgym.__version__,
    }
    spec = RunSpec(
        env=env_id,
        env_kwargs=env_kwargs,
        algo=algo,
        residual=residual,
        scale=float(settings["scale"]),
        policy_period=int(settings["policy_period"]),
        observation=str(settings["observation"]),
        history=int(settings["history"]),
        reward=str(settings["reward"]),
        extra=extra,
        space=str(settings["space"]),
        reward_force_scale_n=force_scale,
    )
    return spec, model, params


class _Record:
    """A stand-in for a class named in a ``vecnormalize.pkl``: it records the arguments and the state the pickle
    gives it and runs nothing of the class it stands for (never its ``__init__`` or ``__setstate__``)."""

    qualified = ""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.state = args, None

    def __setstate__(self, state: Any) -> None:
        self.state = state


VECNORM_RECORDED = (
    "stable_baselines3.common.vec_env.vec_normalize.VecNormalize",
    "stable_baselines3.common.running_mean_std.RunningMeanStd",
)
"""The classes of a ``vecnormalize.pkl`` read as :class:`_Record` stand-ins (so are ``gymnasium.spaces`` classes and
``numpy.random``'s, which its observation and action spaces carry)."""
VECNORM_RECORDED_MODULES = ("gymnasium.spaces.", "numpy.random.")
VECNORM_NUMPY = {
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
}
"""The only real callables a ``vecnormalize.pkl`` may name: NumPy's array and dtype reconstruction."""


class _VecNormalizeReader(pickle.Unpickler):
    """A restricted unpickler of SB3's ``vecnormalize.pkl``: NumPy arrays are rebuilt, the classes of
    :data:`VECNORM_RECORDED` (and of the spaces) become :class:`_Record` stand-ins, and any other name refuses the
    file (:class:`fpgym.policies.saved_run.RunFileError`): a pickle can name any callable, and calls it."""

    def __init__(self, file: Any, source: str) -> None:
        super().__init__(file)
        self.source = source

    def find_class(self, module: str, name: str) -> Any:
        qualified = f"{module}.{name}"
        if (module, name) in VECNORM_NUMPY:
            return super().find_class(module, name)
        if qualified in VECNORM_RECORDED or module.startswith(VECNORM_RECORDED_MODULES):
            return type(name, (_Record,), {"qualified": qualified})
        raise RunFileError(
            f"{self.source}: refuses to unpickle {qualified}: it reads only VecNormalize's statistics "
            "(a pickle can run code)"
        )

    def persistent_load(self, pid: Any) -> Any:
        raise RunFileError(f"{self.source}: refuses a persistent id in the pickle")


def read_vecnormalize(path: str) -> dict[str, Any] | None:
    """The observation statistics of an SB3 ``vecnormalize.pkl``, read without running code
    (:class:`_VecNormalizeReader`): ``{"mean", "var", "clip", "epsilon"}``, or ``None`` if it does not normalise
    observations.

    Raises:
        RunFileError: a file that is not such a pickle, or names anything else.
    """
    try:
        with open(path, "rb") as f:
            norm = _VecNormalizeReader(f, path).load()
    except RunFileError:
        raise
    except Exception as exc:  # noqa: BLE001 - a broken pickle of any kind: one line
        raise RunFileError(f"{path} is not a VecNormalize pickle ({type(exc).__name__}: {exc})") from None
    state = norm.state if isinstance(norm, _Record) and norm.qualified == VECNORM_RECORDED[0] else None
    if not isinstance(state, dict):
        raise RunFileError(f"{path} is not a pickled VecNormalize")
    if not state.get("norm_obs", False):
        return None
    rms = state.get("obs_rms")
    stats = rms.state if isinstance(rms, _Record) and rms.qualified == VECNORM_RECORDED[1] else None
    if not (isinstance(stats, dict) and all(isinstance(stats.get(k), np.ndarray) for k in ("mean", "var"))):
        raise RunFileError(f"{path}: its obs_rms holds no mean and var arrays")
    try:
        return {
            "mean": stats["mean"],
            "var": stats["var"],
            "clip": float(state["clip_obs"]),
            "epsilon": float(state["epsilon"]),
        }
    except (KeyError, TypeError, ValueError) as exc:
        raise RunFileError(f"{path}: no clip_obs and epsilon numbers ({type(exc).__name__}: {exc})") from None


def _dotted(node: ast.AST) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return f"{_dotted(node.value)}.{node.attr}"
    raise ValueError(f"not a name: {ast.dump(node)}")


def _literal(node: ast.AST) -> Any:
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        return {kw.arg: _literal(kw.value) for kw in node.keywords if kw.arg is not None}
    if isinstance(node, (ast.Name, ast.Attribute)):
        name = _dotted(node).rsplit(".", 1)[-1]
        if name not in ACTIVATIONS:
            raise ValueError(f"{_dotted(node)} is not one of the activations {ACTIVATIONS}")
        return name
    if isinstance(node, ast.List):
        return [_literal(item) for item in node.elts]
    if isinstance(node, ast.Dict):
        return {ast.literal_eval(k): _literal(v) for k, v in zip(node.keys, node.values)}  # type: ignore[arg-type]
    return ast.literal_eval(node)


def policy_kwargs(value: Any) -> dict[str, Any]:
    """The zoo's ``policy_kwargs`` hyperparameter (a Python expression such as ``"dict(net_arch=[128, 128])"``,
    which the zoo itself ``eval``s) read as data: ``dict(...)`` calls, literals and ``torch.nn`` activations by
    name — nothing is evaluated.

    Raises:
        ValueError: anything else.
    """
    if value is None:
        return {}
    if isinstance(value, dict):
        return dict(value)
    try:
        out = _literal(ast.parse(str(value), mode="eval").body)
    except (SyntaxError, ValueError) as exc:
        raise ValueError(f"cannot read the zoo's policy_kwargs {value!r} as data ({exc})") from None
    if not isinstance(out, dict):
        raise ValueError(f"the zoo's policy_kwargs {value!r} is not a dict")
    return out


def export(run: str, out: str, best: bool = False) -> str:
    """Writes a zoo run as an fpgym run folder (``policy.pt``, ``obs_norm.npz``, ``model.zip`` for SB3 users, and
    ``run.json`` with their hashes) and returns its model path, which ``baselines/evaluate.py --policy`` and
    :func:`fpgym.eval.runner.rollout` take. Nothing of the zoo's run is unpickled: the weights are the zip's
    ``policy.pth`` read with ``torch.load(weights_only=True)``, the network is rebuilt from the zoo's hyperparameters
    and the env's spaces, the normalisation is read by :func:`read_vecnormalize`.

    The folder is written in ``<out>.partial`` under ``<out>.lock`` and renamed into place; a run already in
    ``out`` is replaced whole (a folder that holds anything but a run is refused).

    Args:
        run: the zoo's run folder.
        out: the fpgym run folder to write.
        best: export the zoo's ``best_model.zip`` (written when it evaluated during training) instead of the last.

    Raises:
        ValueError: not a zoo run fpgym can rebuild (:class:`fpgym.policies.saved_run.RunFileError`: a file of it).
    """
    from fpgym.eval.run_env import make_run_env

    spec, model, params = run_spec(run)
    if best:
        model = os.path.join(os.path.dirname(model), "best_model.zip")
        if not os.path.isfile(model):
            raise ValueError(f"{run} has no best_model.zip (the zoo writes it only when it evaluates)")
    hyper = spec.extra["hyperparams"]
    kwargs = policy_kwargs(hyper.get("policy_kwargs"))
    use_sde = bool(hyper.get("use_sde", False))
    if use_sde and spec.algo not in ("ppo", "a2c"):
        kwargs["use_sde"] = True  # as SB3's off-policy algorithms hand it to their policy
    env = make_run_env(spec, scorecard=False)
    try:
        network = network_record(spec.algo, kwargs, env.observation_space, env.action_space, use_sde=use_sde)
        shape = tuple(env.observation_space.shape)
    finally:
        env.close()
    weights = read_weights(zip_member(model, "policy.pth"), model, "policy.pth")
    build_policy(network, weights, model)  # the weights fit the network rebuilt: refused here otherwise
    norm = None
    stats = os.path.join(params, VECNORM_FILE)
    if os.path.isfile(stats):
        norm = read_vecnormalize(stats)
        if norm is not None:
            read_norm(norm_bytes(SimpleNamespace(**norm), norm["clip"], norm["epsilon"]), shape, stats)
    spec = dataclasses.replace(spec, obs_shape=shape)
    with RunLock(out):
        staging = begin_run(out, overwrite=True)
        try:
            shutil.copyfile(model, os.path.join(staging, MODEL_FILE))
            if norm is not None:
                save_run(staging, spec, network, weights, SimpleNamespace(**norm), norm["clip"], norm["epsilon"])
            else:
                save_run(staging, spec, network, weights)
            publish_run(staging, out)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    return os.path.join(out, MODEL_FILE)


def main(argv: list[str] | None = None) -> int:
    """``python -m fpgym.learn.zoo RUN --out DIR [--best]``: :func:`export`, then prints the model's path and spec."""
    parser = argparse.ArgumentParser(
        description="Export an rl_zoo3 run of an fpgym id as an fpgym run folder "
        "(model.zip, run.json, obs_norm.npz) for baselines/evaluate.py"
    )
    parser.add_argument("run", help="the zoo's run folder, e.g. logs/sac/fpgym-PumaPolish-v0_1")
    parser.add_argument("--out", required=True, help="the fpgym run folder to write")
    parser.add_argument("--best", action="store_true", help="the zoo's best_model.zip instead of the last model")
    args = parser.parse_args(argv)
    from fpgym.extras import require_or_exit

    require_or_exit("fpgym.learn.zoo", "train", "torch", "stable_baselines3", what="exporting a zoo run")
    require_or_exit("fpgym.learn.zoo", "zoo", "yaml", what="exporting a zoo run")
    try:
        path = export(args.run, args.out, args.best)
    except (ValueError, KeyError, TypeError, OSError) as exc:  # a bad file of the zoo's run: one line
        parser.error(str(exc) if isinstance(exc, ValueError) else f"{args.run}: {type(exc).__name__}: {exc}")
    with open(os.path.join(args.out, "run.json"), encoding="utf-8") as f:
        record = json.load(f)
    print(
        f"{path}: {record['algo']} on {record['env']} {record['env_kwargs']}, "
        + (
            f"residual scale {record['scale']}, every {record['policy_period']} env steps"
            if record["residual"]
            else "the whole action (no residual)"
        )
    )
    print(f"score it: python baselines/evaluate.py --protocol --env {record['env']} --policy expert {path}")
    return 0


install()

if __name__ == "__main__":
    sys.exit(main())
