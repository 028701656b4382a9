"""Expert demonstrations as Minari datasets (extra ``offline``; the logic behind ``baselines/collect_demos.py``).

:func:`collect` runs an env's expert (:func:`fpgym.make_expert`) for seeded episodes at one randomisation level and
writes them as a `Minari <https://minari.farama.org>`_ dataset: per episode the observations (the reset's and one
per step), the actions the env received, the rewards, terminations and truncations, the reset seed, and the
episode's scorecard (:class:`fpgym.wrappers.Scorecard`) **in the episode's own metadata** (Minari's per-episode
metadata takes any JSON-serialisable dict in the ``arrow`` format used here): ``episode_metadata(dataset)[i]
["scorecard"]``. Each step's Minari ``infos`` hold the expert's own action (``expert_action``) and, by default, the
policy observation the residual wrapper builds (``policy_observation``: :mod:`fpgym.residual.observation`), so that
a learner may see what the expert acts on; :func:`policy_observation_record` says how to rebuild it online. Besides the
expert's episodes (``expert-*``), :func:`collect` writes the expert's with action noise (``noisy-*``) and other
policies' labelled by the expert (``replay-*``). The dataset's metadata adds an ``fpgym`` record (env id, kwargs, level,
seeds, policy, noise, actors, the policy observation's layout, versions) and the protocol's evaluation env (the same
kwargs at the id's headline level, :func:`fpgym.registration.headline_level`) as Minari's ``eval_env_spec``; the
record's versions are :func:`fpgym.policies.versions.version_record`'s (the id's version, fpgym's, and every kwarg the
env was built with, ``env_kwargs_resolved``). :func:`recover_env` rebuilds the collection env and ``recover_env(dataset,
eval_env=True)`` the reporting one, through fpgym's own constructor.

A dataset is data a user may be handed, so nothing in it runs code and nothing half-written is trusted
(docs/demonstrations.md). Minari's ``recover_environment()`` calls whatever entry point the dataset's ``env_spec``
names (and ``minari.load_dataset`` does so already when the spaces are missing from the metadata), and gymnasium
imports the module part of an id ``module:Name-v0``. So :func:`load` reads the dataset's ``metadata.json`` itself
before Minari opens it and refuses, in one line naming the file, a dataset that is not there, metadata that are not
fpgym's (its env id not a registered fpgym id, kwargs the id does not take, an ``env_spec`` with another entry
point or wrappers, spaces that are not Boxes, another storage format); :func:`recover_env` builds the env as
``gym.make(<checked fpgym id>, **<checked kwargs>)``, never from a stored entry point, and turns any failure of the
constructor (a bad value) into one line; :func:`transitions` refuses episodes of the wrong shape or not finite.
:func:`collect` writes the dataset under a hidden folder of the root and renames it into place once complete, with
its fpgym record: a crash leaves no half-written dataset under the id.

Dataset ids follow Minari's grammar ``(namespace/)name-vN``; the default is ``fpgym/<EnvName>/expert-<level>-v0``
(namespace ``fpgym/<EnvName>``, e.g. ``fpgym/PumaPolish/expert-train-v0``). Datasets live under Minari's root,
``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``; ``data_path`` chooses another root for one call (the variable is
set while the dataset is written or read, and restored after).

Two choices and why: episodes are written with ``minari.create_dataset_from_buffers`` rather than
``minari.DataCollector`` (whose per-step buffer needs jax, ``minari[create]``, for a tree map of one array); and the
storage format is ``arrow`` (pyarrow), not Minari's default ``hdf5``, whose per-episode metadata are HDF5
attributes (flat values only) and whose h5py the other extras do not install. Demonstrations are training data, so
the protocol's evaluation seeds (:data:`fpgym.eval.protocol.EVAL_SEEDS`) are refused as collection seeds.

``import fpgym`` does not import this module; this module imports minari only inside its functions.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.metadata
import json
import math
import os
import shutil
import tempfile
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.eval.protocol import EVAL_SEEDS
from fpgym.policies.bc_policy import checked_file_env, make_file_env, one_line
from fpgym.policies.versions import version_record
from fpgym.randomization import LEVELS
from fpgym.registration import headline_level, levels_of

DATA_FORMAT = "arrow"
POLICY = "expert"
QUALITIES = ("expert", "noisy", "replay")
"""The kinds of dataset per id (D4RL's and Minari's mixed-quality sets): the expert's episodes, the expert's with
Gaussian noise added to its actions, and episodes of other policies (a learner in training) labelled by the
expert."""
METADATA_FILE = "metadata.json"
HISTORY = 3
"""The policy observation's default history (steps), the residual wrapper's."""
POLICY_OBS_KEY, EXPERT_ACTION_KEY = "policy_observation", "expert_action"
"""The per-step ``infos`` keys of a dataset beside its observations and actions."""
RESIDUAL_KEY, RESIDUAL_OBS_KEY, POLICY_STEP_KEY = "residual", "residual_observation", "policy_step"
"""The per-step ``infos`` keys of a replay of residual runs (:func:`collect`): the residual in force at the step,
the run's own policy observation of the policy step it was decided at, and whether the step is a policy step."""


def default_dataset_id(env_id: str, level: str, policy: str = POLICY, teacher: str = POLICY, version: int = 0) -> str:
    """The default dataset id of an env's demonstrations, e.g. ``fpgym/PumaPolish/expert-train-v0``; another teacher
    than the expert names it: ``expert-wrist-train-v0``, ``noisy-expert-wrist-train-v0``.

    Args:
        env_id: a registered fpgym id (``fpgym/PumaPolish-v0``).
        level: the randomisation level of the episodes.
        policy: the dataset's quality (:data:`QUALITIES`).
        teacher: the classical controller that acts or labels.
        version: the dataset version.
    """
    name = env_id.split("/")[-1].rsplit("-v", 1)[0]
    kind = teacher if policy == POLICY else (policy if teacher == POLICY else f"{policy}-{teacher}")
    return f"fpgym/{name}/{kind}-{level}-v{int(version)}"


def _teacher_kwargs(teacher: str, env_id: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` with the sensor the teacher needs on the id; refuses a teacher that is not a classical controller
    for the id, or kwargs that deny it its sensor (one line)."""
    from fpgym.policies.registry import EXPERTS, policy_env_kwargs, supports, why_not

    if not isinstance(teacher, str) or teacher not in EXPERTS:
        raise ValueError(f"unknown teacher {one_line(repr(teacher))[:60]}; choose one of {sorted(EXPERTS)}")
    if not supports(teacher, env_id):
        raise ValueError(f"teacher {teacher!r} does not apply to {env_id}: {why_not(teacher)}")
    needed = policy_env_kwargs(teacher, env_id)
    clash = {k: kwargs[k] for k, v in needed.items() if k in kwargs and kwargs[k] != v}
    if clash:
        raise ValueError(f"teacher {teacher!r} needs the env kwargs {needed}, got {clash}")
    return {**kwargs, **needed}


@contextlib.contextmanager
def datasets_path(data_path: str | os.PathLike[str] | None) -> Iterator[str]:
    """Sets Minari's dataset root (``MINARI_DATASETS_PATH``) to ``data_path`` for the ``with`` block (``None``: leaves
    it as it is) and yields the root in force."""
    if data_path is None:
        yield os.environ.get("MINARI_DATASETS_PATH", os.path.join(os.path.expanduser("~"), ".minari", "datasets"))
        return
    old = os.environ.get("MINARI_DATASETS_PATH")
    root = os.path.abspath(os.fspath(data_path))
    os.environ["MINARI_DATASETS_PATH"] = root
    try:
        yield root
    finally:
        if old is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _json_value(value: Any) -> float | bool | int | str:
    """A scorecard value as plain JSON (bools stay bools, numbers become floats; NaN stays NaN)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    return str(value)


def _requirements() -> list[str]:
    """The installed versions that reproduce the episodes bit for bit (Minari checks them on recovery)."""
    out = []
    for name in ("mujoco", "gymnasium", "numpy", "pin"):
        try:
            out.append(f"{name}=={importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover - installed with fpgym
            continue
    return out


def check_collection(
    env_id: str,
    episodes: int,
    level: str,
    seed0: int,
    dataset_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    data_path: str | os.PathLike[str] | None = None,
    build: bool = True,
    quality: str = POLICY,
    noise: float = 0.0,
    history: int = HISTORY,
    teacher: str = POLICY,
) -> tuple[str, dict[str, Any], list[int]]:
    """Every check of :func:`collect` (same arguments), run before any episode: ``collect_demos.py`` runs it for
    every env before it collects the first.

    Args:
        build: also build the env once (and close it), so that a bad kwarg value is refused here.
        quality: one of :data:`QUALITIES` (the default id's prefix); ``"noisy"`` needs ``noise > 0``, the others 0.
        noise: the noise's standard deviation, in units of the expert's additive residual authority.
        history: the policy observation's history (steps).
        teacher: the classical controller that acts and labels (a name of
            :data:`fpgym.policies.registry.EXPERTS` that applies to the id, e.g. ``"expert-wrist"``); the sensor it
            needs (:func:`fpgym.policies.registry.policy_env_kwargs`) is added to the kwargs.

    Returns:
        ``(dataset_id, env_kwargs with randomize=level and the teacher's sensor, seeds)``.

    Raises:
        ValueError: a bad level, episode count, id, kwarg or kwarg value, a seed among the protocol's evaluation
            seeds, a malformed dataset id, or a dataset of that id already there; a teacher that is not a classical
            controller for the id, or kwargs that deny it its sensor; one line.
    """
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage import get_dataset_path

    import fpgym
    from fpgym.registration import check_kwargs

    if env_id not in fpgym.registered_ids():
        raise ValueError(f"unknown env {env_id!r}; choose one of {', '.join(fpgym.registered_ids())}")
    if level not in levels_of(env_id, env_kwargs):
        raise ValueError(
            f"unknown randomisation level {level!r} for {env_id}; choose one of {levels_of(env_id, env_kwargs)}"
        )
    if int(episodes) < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    kwargs = dict(env_kwargs or {})
    if kwargs.get("randomize", level) != level:
        raise ValueError(f"env_kwargs randomize={kwargs['randomize']!r} contradicts level={level!r}")
    kwargs["randomize"] = level
    kwargs = _teacher_kwargs(teacher, env_id, kwargs)
    check_kwargs(env_id, kwargs)
    seeds = [int(seed0) + i for i in range(int(episodes))]
    clash = sorted(set(seeds) & set(EVAL_SEEDS))
    if clash:
        raise ValueError(
            f"seeds {clash[0]}..{clash[-1]} are the protocol's evaluation seeds (fpgym.eval.protocol."
            "EVAL_SEEDS): demonstrations are training data, choose another seed0"
        )
    if quality not in QUALITIES:
        raise ValueError(f"unknown dataset quality {quality!r}; choose one of {QUALITIES}")
    if isinstance(noise, bool) or not (isinstance(noise, (int, float)) and math.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise must be a finite number >= 0, got {noise!r}")
    if (quality == "noisy") != (noise > 0):
        raise ValueError(f"a {quality!r} dataset takes noise {'> 0' if quality == 'noisy' else '0'}, got {noise}")
    from fpgym.residual.observation import MAX_HISTORY

    if isinstance(history, bool) or not isinstance(history, int) or not 0 <= history <= MAX_HISTORY:
        raise ValueError(f"history must be a whole number in 0..{MAX_HISTORY}, got {history!r}")
    dataset_id = dataset_id or default_dataset_id(env_id, level, quality, teacher)
    parse_dataset_id(dataset_id)  # a malformed id fails here, before any episode runs
    with datasets_path(data_path):
        if os.path.exists(get_dataset_path(dataset_id)):
            raise ValueError(f"a Minari dataset {dataset_id} exists already under {get_dataset_path()}")
    if build:
        try:
            gym.make(env_id, **kwargs).close()
        except Exception as exc:  # a constructor's refusal of a value, in one line  # noqa: BLE001
            raise ValueError(f"{env_id} refuses the kwargs {kwargs}: {one_line(exc)}") from None
    return dataset_id, kwargs, seeds


def _residual_run(source: str, env_id: str) -> Any:
    """A saved residual run as a replay actor: checked (:func:`fpgym.policies.registry.load_residual_run`), of
    ``env_id``."""
    from fpgym.policies.registry import load_residual_run

    run = load_residual_run(source)
    if run.spec.env != env_id:
        raise ValueError(f"actor {source} was trained on {run.spec.env}, not {env_id}")
    return run


def _corrected(run: Any, source: str, env: gym.Env) -> Any:
    """The run acting on ``env``'s own action: a residual over its expert
    (:class:`fpgym.residual.observation.ExpertCorrected`), refused in one line if the env's policy observation is
    not the run's (e.g. a sensor it was trained with left out)."""
    from fpgym.policies.bc_policy import residual_settings
    from fpgym.policies.registry import expert_corrected

    spec = run.spec
    corrected = expert_corrected(env, run, residual_settings(spec))
    if (corrected.observation.size,) != tuple(spec.obs_shape):
        trained = {k: v for k, v in spec.env_kwargs.items() if k != "randomize"}
        raise ValueError(
            f"actor {source} expects policy observations of shape {tuple(spec.obs_shape)}, but this env "
            f"gives ({corrected.observation.size},): collect with its env kwargs {trained}"
        )
    return corrected


def _residual_settings(runs: dict[str, Any], actors: list[str]) -> dict[str, Any] | None:
    """The residual settings every actor shares (:data:`fpgym.policies.bc_policy.RESIDUAL_KEYS`, and the size of
    the run's policy observation), if every actor is a residual run and they share them; else ``None``."""
    from fpgym.policies.bc_policy import residual_settings

    settings = [
        None
        if name not in runs
        else {**residual_settings(runs[name].spec), "size": int(np.prod(runs[name].spec.obs_shape))}
        for name in actors
    ]
    if not settings or any(s is None or s != settings[0] for s in settings):
        return None
    return settings[0]


def collect(
    env_id: str,
    episodes: int,
    level: str,
    seed0: int,
    dataset_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    data_path: str | os.PathLike[str] | None = None,
    *,
    policy_observation: bool = True,
    history: int = HISTORY,
    noise: float = 0.0,
    actors: Sequence[str] | None = None,
    teacher: str = POLICY,
) -> Any:
    """Runs the env's expert (or other actors, with the expert as the teacher) for ``episodes`` seeded episodes and
    writes them as a Minari dataset.

    Episode ``i`` is reset with seed ``seed0 + i`` at randomisation level ``level``; the action recorded is the one
    the env received (as the action space's dtype): the expert's; with ``noise``, the expert's plus Gaussian noise
    of standard deviation ``noise`` × the expert's additive residual authority (``residual_space("action")
    .default_scale``, of its normalised action: :data:`fpgym.residual.defaults.AUTHORITY`), drawn
    from a generator seeded with the episode's seed, clipped to the action space; with ``actors``, the action of
    ``actors[i % len(actors)]`` (a policy name or a BC ``.npz``, :func:`fpgym.policies.registry.make_policy`; or a
    saved residual run, acting as a residual over its expert: :class:`fpgym.residual.observation.ExpertCorrected`).
    Each step's ``infos`` hold the expert's own action on the step's observation (``expert_action``; the final
    observation, on which nothing acts, gets zeros) and, with ``policy_observation``, the policy observation
    (:class:`fpgym.residual.observation.PolicyObservation` of the expert, ``history`` steps): what the residual
    wrapper ``fpgym.wrappers.Residual(env, observation="policy", history=history)`` gives online. When every actor
    is a residual run with the same settings, they also hold what the run decided (:data:`RESIDUAL_KEY`,
    :data:`RESIDUAL_OBS_KEY`, :data:`POLICY_STEP_KEY`; the record's ``residual``: :func:`residual_record`). Each
    episode's
    metadata holds its ``seed``, ``total_steps``, ``scorecard`` (the flat dict of :class:`fpgym.wrappers.Scorecard`),
    ``return`` and ``terminated`` (module docstring). The dataset is written, with its metadata, under a hidden
    folder of the root (``.fpgym-partial-*``, which Minari does not list) and renamed to its id once complete.

    Args:
        env_id: a registered fpgym id.
        episodes: how many episodes (>= 1).
        level: one of the id's levels (:func:`fpgym.registration.levels_of`; the protocol trains on ``"train"``).
        seed0: the first episode's reset seed.
        dataset_id: Minari id (default :func:`default_dataset_id` of the quality: ``expert``, ``noisy`` with
            ``noise``, ``replay`` with ``actors``).
        env_kwargs: more env kwargs (their ``randomize``, if any, must equal ``level``).
        data_path: Minari's dataset root for this call (default: ``$MINARI_DATASETS_PATH``, else ``~/.minari``).
        policy_observation: record the policy observation (default on).
        history: its history (steps).
        noise: the action noise (above; 0: none).
        actors: the policies that act instead of the expert (``None``: the expert).
        teacher: the classical controller that plays the expert's part above — acts, labels and rides along in the
            policy observation (a name of :data:`fpgym.policies.registry.EXPERTS` that applies to the id, e.g.
            ``"expert-wrist"``, whose sensor is added to the kwargs; recorded as the ``fpgym`` record's ``teacher``
            and its policy observation's ``expert``).

    Returns:
        The written ``minari.MinariDataset``.

    Raises:
        ValueError: as :func:`check_collection`; an actor that is not a name, a BC ``.npz`` or a residual run for
            the env and its kwargs.
    """
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.namespace import create_namespace, list_local_namespaces
    from minari.storage import get_dataset_path

    from fpgym.experts import make_expert
    from fpgym.policies.registry import expert_options, lookup, make_policy
    from fpgym.residual.observation import PolicyObservation
    from fpgym.residual.space import ACTION
    from fpgym.wrappers import Scorecard

    actors = list(actors or [])
    quality = "replay" if actors else ("noisy" if noise > 0 else POLICY)
    dataset_id, kwargs, seeds = check_collection(
        env_id,
        episodes,
        level,
        seed0,
        dataset_id,
        env_kwargs,
        data_path,
        build=False,
        quality=quality,
        noise=noise,
        history=history,
        teacher=teacher,
    )
    runs = {actor: _residual_run(actor, env_id) for actor in actors if lookup(actor).pack is not None}
    residual = _residual_settings(runs, actors)  # residual labels: when every actor is a run of the same settings
    try:
        raw = gym.make(env_id, **kwargs)
    except Exception as exc:  # a constructor's refusal of a value, in one line  # noqa: BLE001
        raise ValueError(f"{env_id} refuses the kwargs {kwargs}: {one_line(exc)}") from None
    versions = version_record(env_id, kwargs)  # env_id, env_version, fpgym_version, env_kwargs_resolved
    env = Scorecard(raw)
    expert = make_expert(raw, **expert_options(teacher))
    observer = PolicyObservation(raw, expert, history) if policy_observation else None
    space = env.action_space
    dtype, low, high = space.dtype, space.low, space.high
    noise_std = float(noise) * expert.residual_space(ACTION).default_scale if noise > 0 else 0.0
    buffers, metadata = [], []
    for i, seed in enumerate(seeds):
        name = actors[i % len(actors)] if actors else None
        actor = (
            None
            if name is None
            else (_corrected(runs[name], name, env) if name in runs else make_policy(name, env, seed))
        )
        check = getattr(actor, "check", None)
        if check is not None:
            check(env)
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        observations, actions, rewards, terminations, truncations = [obs], [], [], [], []
        labels: list[np.ndarray] = []
        policy_obs = [observer(obs, reset=True)] if observer is not None else []
        residuals: list[np.ndarray] = []
        run_obs: list[np.ndarray] = []
        decided: list[bool] = []
        while True:
            label = np.asarray(expert(obs), dtype=dtype)
            if actor is not None:
                action = np.asarray(actor(obs), dtype=dtype)
                if residual is not None:  # what the run decided on what it saw (ExpertCorrected)
                    residuals.append(actor.residual.copy())
                    run_obs.append(np.asarray(actor.last_policy_obs, dtype=np.float64).copy())
                    decided.append(bool(actor.decided))
            elif noise_std:
                action = np.clip(label + noise_std * rng.standard_normal(label.shape), low, high).astype(dtype)
            else:
                action = label
            obs, reward, terminated, truncated, info = env.step(action)
            observations.append(obs)
            actions.append(action)
            labels.append(label)
            if observer is not None:
                policy_obs.append(observer(obs, reset=False))
            rewards.append(float(reward))
            terminations.append(bool(terminated))
            truncations.append(bool(truncated))
            if terminated or truncated:
                break
        labels.append(np.zeros_like(labels[-1]))
        infos = {EXPERT_ACTION_KEY: np.array(labels)}
        if observer is not None:
            infos[POLICY_OBS_KEY] = np.array(policy_obs)
        if residual is not None:  # zeros on the final observation, on which nothing acts
            infos[RESIDUAL_KEY] = np.array([*residuals, np.zeros_like(residuals[-1])])
            infos[RESIDUAL_OBS_KEY] = np.array([*run_obs, np.zeros_like(run_obs[-1])])
            infos[POLICY_STEP_KEY] = np.array([*decided, False])[:, None]  # (T + 1, 1): Minari's arrow stores rows
        buffers.append(
            EpisodeBuffer(
                seed=seed,
                observations=np.array(observations),
                actions=np.array(actions),
                rewards=rewards,
                terminations=terminations,
                truncations=truncations,
                infos=infos,
            )
        )
        card = {k: _json_value(v) for k, v in info["scorecard"].items()}
        metadata.append({"scorecard": card, "return": float(np.sum(rewards)), "terminated": bool(terminated)})
    spec = raw.spec
    env.close()
    assert spec is not None
    eval_spec = dataclasses.replace(spec, kwargs={**spec.kwargs, "randomize": headline_level(spec.id, spec.kwargs)})
    import fpgym

    name = "the expert" if teacher == POLICY else teacher
    who = {
        "expert": name,
        "noisy": f"{name} with Gaussian action noise of std {noise_std:g}",
        "replay": f"{', '.join(actors)} (labelled by {name})",
    }[quality]
    record: dict[str, Any] = {
        "env_id": env_id,
        "env_kwargs": kwargs,
        "level": level,
        "seeds": seeds,
        "policy": quality,
        "teacher": teacher,
        "noise": float(noise),
        "noise_std": noise_std,
        "actors": actors,
        "infos": {EXPERT_ACTION_KEY: f"{name}'s action on the step's observation (zeros on the final one)"},
        **versions,
        "minari_version": minari.__version__,
    }
    if observer is not None:
        record["policy_observation"] = {
            "key": POLICY_OBS_KEY,
            "size": observer.size,
            "layout": observer.names(),
            "history": history,
            "expert": teacher,
            "signals": list(getattr(expert, "SIGNALS", ())),
            "rebuild": (
                f"fpgym.wrappers.Residual(gym.make({env_id!r}, **env_kwargs), observation='policy', "
                f"history={history}) with zero residuals, or fpgym.residual.observation.PolicyObservation"
                f"(env, fpgym.make_expert(env, **fpgym.policies.registry.expert_options({teacher!r})), "
                f"{history}) "
                "called before the expert on each observation"
            ),
        }
    if residual is not None:
        record["residual"] = {
            **residual,
            "keys": [RESIDUAL_KEY, RESIDUAL_OBS_KEY, POLICY_STEP_KEY],
            "about": (
                f"{RESIDUAL_KEY}: the residual in force at the step; {RESIDUAL_OBS_KEY}: the run's policy "
                f"observation it was decided on; {POLICY_STEP_KEY}: whether the step decided it. Behaviour "
                "cloning of the runs: train_bc.py --label residual (the policy steps' rows), acting through "
                "fpgym.residual.observation.ExpertCorrected with these settings"
            ),
        }
    with datasets_path(data_path) as root:
        os.makedirs(root, exist_ok=True)
        staging = tempfile.mkdtemp(prefix=".fpgym-partial-", dir=root)
        try:
            with datasets_path(staging), warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="`author_email` is set to None")  # fpgym has no address
                written = minari.create_dataset_from_buffers(
                    dataset_id,
                    buffers,
                    env=spec,
                    eval_env=eval_spec,
                    algorithm_name=f"fpgym {quality}: {who} ({env_id})",
                    author="fpgym",
                    code_permalink=f"fpgym {fpgym.__version__}: fpgym.learn.demonstrations.collect",
                    description=(
                        f"{len(seeds)} episodes of {who} on {env_id} at randomisation level {level!r}, "
                        f"reset seeds {seeds[0]}..{seeds[-1]}; episode metadata: scorecard, return, "
                        f"terminated; step infos: {', '.join(infos)}"
                    ),
                    data_format=DATA_FORMAT,
                    requirements=_requirements(),
                )
                written.storage.update_episode_metadata(metadata, range(len(seeds)))
                written.storage.update_metadata({"fpgym": record})
            namespace = parse_dataset_id(dataset_id)[0]
            if namespace is not None and namespace not in list_local_namespaces():
                create_namespace(namespace)
            target = get_dataset_path(dataset_id)
            if os.path.exists(target):
                raise ValueError(f"a Minari dataset {dataset_id} appeared under {root} while this one was written")
            os.makedirs(os.path.dirname(target), exist_ok=True)
            os.replace(os.path.join(staging, dataset_id), target)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        return minari.MinariDataset(os.path.join(target, "data"))


def _source(dataset: Any) -> str:
    """The metadata file of a loaded dataset, for the messages."""
    return os.path.join(str(dataset.storage.data_path), METADATA_FILE)


def _checked_record(record: Any, source: str) -> dict[str, Any]:
    """A dataset's ``fpgym`` record with its env id registered, its kwargs known and its level one of :data:`LEVELS`
    (nothing is built)."""
    if not isinstance(record, dict):
        raise ValueError(f"{source}: no 'fpgym' record: not a dataset fpgym.learn.demonstrations.collect wrote")
    env_id, kwargs = checked_file_env(record.get("env_id"), record.get("env_kwargs"), source)
    level = record.get("level")
    if level not in levels_of(env_id, kwargs) or kwargs.get("randomize", level) != level:
        raise ValueError(
            f"{source}: the 'fpgym' record's level {one_line(repr(level))[:50]} is not one of "
            f"{levels_of(env_id, kwargs)} or contradicts its kwargs' randomize"
        )
    return {**record, "env_id": env_id, "env_kwargs": kwargs}


def _check_env_spec(text: Any, key: str, env_id: str, source: str) -> None:
    """Refuses a stored ``env_spec``/``eval_env_spec`` that Minari's ``recover_environment()`` would build as
    something else than ``env_id`` by fpgym's own entry point: another id or entry point, wrappers (each an entry
    point gymnasium imports), a vector entry point, or kwargs the id does not take."""
    if text is None:
        return
    try:
        spec = json.loads(text) if isinstance(text, str) else None
    except ValueError:
        spec = None
    if not isinstance(spec, dict):
        raise ValueError(f"{source}: {key} is not a JSON object")
    own = gym.spec(env_id)
    if spec.get("id") != env_id or spec.get("entry_point") != own.entry_point:
        raise ValueError(
            f"{source}: {key} names {one_line(repr(spec.get('id')))[:100]} at entry point "
            f"{one_line(repr(spec.get('entry_point')))[:100]}, not {env_id} at {own.entry_point!r}; "
            "recovering it would build (and import) whatever that names"
        )
    if spec.get("additional_wrappers") or spec.get("vector_entry_point") not in (None, own.vector_entry_point):
        raise ValueError(f"{source}: {key} adds wrappers or a vector entry point, which fpgym never writes")
    checked_file_env(env_id, spec.get("kwargs"), f"{source} ({key})")


def check_metadata(metadata: Any, source: str) -> dict[str, Any]:
    """Checks a dataset's raw ``metadata.json`` (parsed) before Minari opens it (module docstring) and returns its
    checked ``fpgym`` record.

    Raises:
        ValueError: in one line naming ``source`` and what is wrong.
    """
    from minari.serialization import deserialize_space

    if not isinstance(metadata, dict):
        raise ValueError(f"{source}: not a JSON object")
    record = _checked_record(metadata.get("fpgym"), source)
    if metadata.get("data_format") != DATA_FORMAT:
        raise ValueError(
            f"{source}: data_format {one_line(repr(metadata.get('data_format')))[:50]}, fpgym writes {DATA_FORMAT!r}"
        )
    for key in ("observation_space", "action_space"):
        text = metadata.get(key)
        if not isinstance(text, str):  # without it, minari.load_dataset would build the env_spec to find the space
            raise ValueError(f"{source}: no {key}")
        try:
            space = deserialize_space(text)
        except Exception as exc:  # noqa: BLE001 - whatever Minari's parser raises on a tampered space
            raise ValueError(f"{source}: {key} unreadable ({type(exc).__name__}: {one_line(exc)})") from None
        if not isinstance(space, gym.spaces.Box) or space.dtype.kind != "f":
            raise ValueError(f"{source}: {key} is {one_line(space)[:100]}, not a float Box")
    for key in ("env_spec", "eval_env_spec"):
        _check_env_spec(metadata.get(key), key, record["env_id"], source)
    episodes = metadata.get("total_episodes")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"{source}: total_episodes {one_line(repr(episodes))[:50]} is not a whole number >= 1")
    return record


def load(dataset_id: str, data_path: str | os.PathLike[str] | None = None) -> Any:
    """The dataset ``dataset_id`` under the root ``data_path`` (default: Minari's), its metadata checked first
    (:func:`check_metadata`), then opened as ``minari.MinariDataset``.

    Raises:
        FileNotFoundError: no dataset of that id there.
        ValueError: a malformed id, or metadata or storage that are not fpgym's or are corrupt; one line naming the
            file.
    """
    import minari
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage import get_dataset_path

    parse_dataset_id(dataset_id)
    with datasets_path(data_path):
        folder = os.path.join(str(get_dataset_path(dataset_id)), "data")
        source = os.path.join(folder, METADATA_FILE)
        if not os.path.isfile(source):
            raise FileNotFoundError(f"{source}: no Minari dataset {dataset_id} there")
        try:
            with open(source, encoding="utf-8") as f:
                metadata = json.load(f)
        except (OSError, ValueError) as exc:  # a half-written or tampered file
            raise ValueError(f"{source}: not readable JSON ({type(exc).__name__}: {one_line(exc)})") from None
        check_metadata(metadata, source)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                dataset = minari.MinariDataset(folder)
        except Exception as exc:  # noqa: BLE001 - whatever Minari raises on a corrupt dataset, in one line
            raise ValueError(
                f"{source}: Minari cannot open the dataset ({type(exc).__name__}: {one_line(exc)})"
            ) from None
    if dataset.id != dataset_id:
        raise ValueError(f"{source}: holds dataset {one_line(repr(dataset.id))[:100]}, not {dataset_id}")
    return dataset


def episode_metadata(dataset: Any) -> list[dict[str, Any]]:
    """Every episode's metadata (``id``, ``seed``, ``total_steps``, ``scorecard``, ``return``, ``terminated``), in the
    dataset's episode order."""
    return list(dataset.storage.get_episode_metadata(dataset.episode_indices))


def fpgym_metadata(dataset: Any) -> dict[str, Any]:
    """The dataset's ``fpgym`` record (env id, kwargs, level, seeds, policy, versions), its env id a registered
    fpgym id and its kwargs ones the id takes (nothing is built).

    Raises:
        ValueError: no record, or a record that fails those checks; one line naming the file.
    """
    return _checked_record(dataset.storage.metadata.get("fpgym"), _source(dataset))


def recover_env(dataset: Any, eval_env: bool = False) -> gym.Env:
    """The env the dataset was collected in, built by fpgym's own constructor: ``gym.make(env_id, **env_kwargs)`` of
    its checked ``fpgym`` record, never from an entry point the file stores (what ``dataset.recover_environment()``
    does). The spaces must be the dataset's.

    Args:
        dataset: a dataset :func:`collect` wrote (best opened with :func:`load`).
        eval_env: the protocol's reporting env instead (the same kwargs at the id's headline level,
            :func:`fpgym.registration.headline_level`),
            what ``recover_environment(eval_env=True)`` gives.

    Raises:
        ValueError: an unregistered env id, an unknown kwarg, a value the constructor refuses, or spaces other than
            the dataset's; one line naming the file.
    """
    source = _source(dataset)
    record = fpgym_metadata(dataset)
    kwargs = {**record["env_kwargs"]}
    if eval_env:
        kwargs["randomize"] = headline_level(record["env_id"], kwargs)
    env = make_file_env(record["env_id"], kwargs, source)
    want = (tuple(dataset.observation_space.shape), tuple(dataset.action_space.shape))
    have = (tuple(env.observation_space.shape), tuple(env.action_space.shape))
    if have != want:
        env.close()
        raise ValueError(
            f"{source}: {record['env_id']} with the file's kwargs has observations {have[0]} and actions "
            f"{have[1]}, the dataset {want[0]} and {want[1]}"
        )
    return env


def summary(dataset: Any) -> dict[str, Any]:
    """Id, episodes, steps, where it is on disk, the mean scorecard success and e3 RMS of its episodes, and the
    spread of their e3 RMS (``force_err_rms_n_range``: min, median, max over the finite ones)."""
    cards = [m["scorecard"] for m in episode_metadata(dataset)]

    def finite(key: str) -> list[float]:
        return [float(c[key]) for c in cards if math.isfinite(float(c[key]))]

    def mean(key: str) -> float:
        values = finite(key)
        return float(np.mean(values)) if values else math.nan

    e3 = finite("force_err_rms_n")
    spread = tuple(float(v) for v in np.quantile(e3, (0.0, 0.5, 1.0))) if e3 else (math.nan,) * 3
    return {
        "id": dataset.id,
        "episodes": int(dataset.total_episodes),
        "steps": int(dataset.total_steps),
        "path": os.path.dirname(str(dataset.storage.data_path)),
        "success": mean("success"),
        "force_err_rms_n": mean("force_err_rms_n"),
        "force_err_rms_n_range": spread,
    }


def policy_observation_record(dataset: Any) -> dict[str, Any] | None:
    """The dataset's record of its policy observation (``key``, ``size``, ``layout``, ``history``, ``expert``,
    ``signals``, ``rebuild``), checked; ``None`` if it holds none.

    Raises:
        ValueError: a record that is not one (a size, history or layout that do not fit together); one line naming
            the file.
    """
    from fpgym.policies.registry import EXPERTS
    from fpgym.residual.observation import MAX_HISTORY, PARTS

    record = fpgym_metadata(dataset).get("policy_observation")
    if record is None:
        return None
    source = _source(dataset)
    ok = isinstance(record, dict) and record.get("key") == POLICY_OBS_KEY and record.get("expert") in EXPERTS
    size, history, layout = (record.get(k) for k in ("size", "history", "layout")) if ok else (None, None, None)
    ok = ok and isinstance(size, int) and isinstance(history, int) and 0 <= history <= MAX_HISTORY
    ok = ok and isinstance(layout, dict) and list(layout) == list(PARTS)
    if ok:
        bounds = [layout[p] for p in PARTS]
        ok = (
            all(isinstance(b, list) and len(b) == 2 and all(isinstance(v, int) for v in b) for b in bounds)
            and bounds[0][0] == 0
            and bounds[-1][1] == size
            and all(b[0] <= b[1] for b in bounds)
            and all(bounds[i][1] == bounds[i + 1][0] for i in range(len(bounds) - 1))
        )
    if not ok:
        raise ValueError(
            f"{source}: the 'fpgym' record's policy_observation is not a record fpgym writes "
            f"(key {POLICY_OBS_KEY!r}, an expert of {sorted(EXPERTS)}, a size, a history in "
            f"0..{MAX_HISTORY} and "
            f"the contiguous layout {PARTS})"
        )
    return record


def residual_record(dataset: Any) -> dict[str, Any] | None:
    """The dataset's record of the residual its runs acted with (a replay of residual runs, :func:`collect`):
    the settings of :data:`fpgym.policies.bc_policy.RESIDUAL_KEYS`, the ``size`` of the runs' policy observation,
    the infos ``keys`` and ``about``, checked; ``None`` if it holds none.

    Raises:
        ValueError: a record that is not one; one line naming the file.
    """
    from fpgym.policies.bc_policy import RESIDUAL_KEYS, residual_of

    record = fpgym_metadata(dataset).get("residual")
    if record is None:
        return None
    source = _source(dataset)
    keys = [RESIDUAL_KEY, RESIDUAL_OBS_KEY, POLICY_STEP_KEY]
    ok = (
        isinstance(record, dict)
        and record.get("keys") == keys
        and isinstance(record.get("size"), int)
        and not isinstance(record.get("size"), bool)
        and record["size"] >= 1
    )
    try:
        if ok:
            settings = {k: record.get(k) for k in RESIDUAL_KEYS}
            residual_of(
                {
                    "observation": "policy",
                    "expert": settings["expert"],
                    "history": settings["history"],
                    "residual": settings,
                }
            )
    except ValueError as exc:
        raise ValueError(f"{source}: the 'fpgym' record's residual: {one_line(exc)}") from None
    if not ok:
        raise ValueError(
            f"{source}: the 'fpgym' record's residual is not a record fpgym writes (the infos keys "
            f"{keys} and the size of the runs' policy observation)"
        )
    return record


def transitions(
    datasets: Sequence[Any], observation: str = "env", label: str = "action"
) -> tuple[np.ndarray, np.ndarray]:
    """``(observations, actions)`` of every step of the datasets: the observation each action was taken on (the
    episode's last observation, which has no action, is left out).

    Args:
        datasets: Minari datasets of the same spaces.
        observation: ``"env"`` (the env's observations) or ``"policy"`` (the recorded policy observation,
            ``infos["policy_observation"]``).
        label: ``"action"`` (what the env received), ``"expert"`` (the expert's own action on the observation,
            ``infos["expert_action"]``: what a noisy or a learner's episode would have been taught) or
            ``"residual"`` (a replay of residual runs, :func:`residual_record`: at each policy step, the residual
            the run decided, ``infos["residual"]``, on its own policy observation, ``infos["residual_observation"]``,
            which is then the observation whatever ``observation`` says; one row per policy step).

    Raises:
        ValueError: no episodes; an episode unreadable, not float, not finite, or of a shape other than its
            dataset's spaces (``T + 1`` observations, ``T >= 1`` actions); a key the dataset does not hold; one line
            naming the file.
    """
    if observation not in ("env", "policy") or label not in ("action", "expert", "residual"):
        raise ValueError(
            f"observation must be 'env' or 'policy' and label 'action', 'expert' or 'residual', got "
            f"{observation!r}, {label!r}"
        )
    if label == "residual":
        return _residual_transitions(datasets)
    obs, act = [], []
    sizes: set[int] = set()
    for dataset in datasets:
        source = _source(dataset)
        obs_shape, act_shape = tuple(dataset.observation_space.shape), tuple(dataset.action_space.shape)
        if observation == "policy":
            record = policy_observation_record(dataset)
            if record is None:
                raise ValueError(f"{source}: the dataset holds no policy observation (collected without it)")
            obs_shape = (record["size"],)
            sizes.add(record["size"])
        try:
            episodes = [
                (e.id, np.asarray(e.observations), np.asarray(e.actions), e.infos) for e in dataset.iterate_episodes()
            ]
        except Exception as exc:  # noqa: BLE001 - whatever the storage raises on a corrupt episode, in one line
            raise ValueError(f"{source}: episode data unreadable ({type(exc).__name__}: {one_line(exc)})") from None
        try:
            for episode_id, o, a, infos in episodes:
                steps = len(a)
                if observation == "policy" or label == "expert":
                    if not isinstance(infos, dict):
                        raise ValueError(f"episode {episode_id} has no step infos")
                    wanted = ((POLICY_OBS_KEY, observation == "policy"), (EXPERT_ACTION_KEY, label == "expert"))
                    for key, want in wanted:
                        if want and key not in infos:
                            raise ValueError(f"episode {episode_id} holds no infos[{key!r}]")
                if observation == "policy":
                    o = np.asarray(infos[POLICY_OBS_KEY])
                if label == "expert":
                    a = np.asarray(infos[EXPERT_ACTION_KEY])[:-1]
                if steps < 1 or o.shape != (steps + 1, *obs_shape) or a.shape != (steps, *act_shape):
                    raise ValueError(
                        f"episode {episode_id} has observations {o.shape} and actions {a.shape}, not "
                        f"(T + 1, {obs_shape}) and (T >= 1, {act_shape})"
                    )
                if o.dtype.kind != "f" or a.dtype.kind != "f":
                    raise ValueError(
                        f"episode {episode_id} holds {o.dtype} observations and {a.dtype} actions, not floats"
                    )
                if not (np.all(np.isfinite(o)) and np.all(np.isfinite(a))):
                    raise ValueError(f"episode {episode_id} holds values that are not finite (NaN or inf)")
                obs.append(o[:-1])
                act.append(a)
        except ValueError as exc:
            raise ValueError(f"{source}: {one_line(exc)}") from None
    if len(sizes) > 1:
        raise ValueError(f"the datasets' policy observations differ in size: {sorted(sizes)}")
    if not obs:
        raise ValueError("the datasets hold no episodes")
    return np.concatenate(obs), np.concatenate(act)


def _residual_transitions(datasets: Sequence[Any]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`transitions` with ``label="residual"``: ``(the runs' policy observations, their residuals)`` at the
    policy steps of every episode, checked as :func:`transitions` checks (and the datasets' residual settings
    equal)."""
    from fpgym.policies.bc_policy import RESIDUAL_KEYS

    keys = (RESIDUAL_KEY, RESIDUAL_OBS_KEY, POLICY_STEP_KEY)
    obs, act = [], []
    settings: list[dict[str, Any]] = []
    for dataset in datasets:
        source = _source(dataset)
        record = residual_record(dataset)
        if record is None:
            raise ValueError(
                f"{source}: the dataset holds no residual labels (only a replay of residual runs of "
                "the same settings records them: collect_demos.py --actors RUN ...)"
            )
        settings.append({k: v for k, v in record.items() if k != "about"})
        try:
            episodes = [(e.id, len(e.actions), e.infos) for e in dataset.iterate_episodes()]
        except Exception as exc:  # noqa: BLE001 - whatever the storage raises on a corrupt episode, in one line
            raise ValueError(f"{source}: episode data unreadable ({type(exc).__name__}: {one_line(exc)})") from None
        try:
            for episode_id, steps, infos in episodes:
                if not isinstance(infos, dict) or any(k not in infos for k in keys):
                    raise ValueError(f"episode {episode_id} holds no infos {list(keys)}")
                a, o, mask = (np.asarray(infos[k]) for k in keys)
                n_res = a.shape[-1] if a.ndim == 2 else -1
                if (
                    steps < 1
                    or a.shape != (steps + 1, n_res)
                    or o.shape != (steps + 1, record["size"])
                    or mask.shape != (steps + 1, 1)
                ):
                    raise ValueError(
                        f"episode {episode_id} has residuals {a.shape}, their observations {o.shape} "
                        f"and policy steps {mask.shape}, not (T + 1, k), (T + 1, {record['size']}) and "
                        "(T + 1, 1)"
                    )
                mask = mask[:, 0]
                if a.dtype.kind != "f" or o.dtype.kind != "f" or mask.dtype != np.bool_:
                    raise ValueError(
                        f"episode {episode_id} holds {a.dtype} residuals, {o.dtype} observations and "
                        f"{mask.dtype} policy steps, not floats and bools"
                    )
                if not (np.all(np.isfinite(o)) and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)):
                    raise ValueError(
                        f"episode {episode_id} holds residuals outside [-1, 1] or values that are not finite"
                    )
                if not mask[0] or mask[-1]:
                    raise ValueError(
                        f"episode {episode_id}: its first step is not a policy step, or its final observation is"
                    )
                obs.append(o[mask])
                act.append(a[mask])
        except ValueError as exc:
            raise ValueError(f"{source}: {one_line(exc)}") from None
    if any(s != settings[0] for s in settings):
        shown = [{k: s[k] for k in RESIDUAL_KEYS} for s in settings]
        raise ValueError(f"the datasets' runs acted with different residual settings: {shown}")
    if len({a.shape[1] for a in act}) > 1:
        raise ValueError("the datasets' residuals differ in size")
    if not obs:
        raise ValueError("the datasets hold no episodes")
    return np.concatenate(obs), np.concatenate(act)


__all__ = [
    "EXPERT_ACTION_KEY",
    "HISTORY",
    "LEVELS",
    "POLICY_OBS_KEY",
    "POLICY_STEP_KEY",
    "QUALITIES",
    "RESIDUAL_KEY",
    "RESIDUAL_OBS_KEY",
    "check_collection",
    "check_metadata",
    "collect",
    "datasets_path",
    "default_dataset_id",
    "episode_metadata",
    "fpgym_metadata",
    "load",
    "policy_observation_record",
    "recover_env",
    "residual_record",
    "summary",
    "transitions",
]
