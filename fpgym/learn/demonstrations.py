"""Expert demonstrations as Minari datasets (extra ``offline``; the logic behind ``baselines/collect_demos.py``).

:func:`collect` runs an env's expert (:func:`fpgym.make_expert`) for seeded episodes at one randomisation level and
writes them as a `Minari <https://minari.farama.org>`_ dataset: per episode the observations (the reset's and one
per step), the actions the env received, the rewards, terminations and truncations, the reset seed, and the
episode's scorecard (:class:`fpgym.wrappers.Scorecard`) **in the episode's own metadata** (Minari's per-episode
metadata takes any JSON-serialisable dict in the ``arrow`` format used here): ``episode_metadata(dataset)[i]
["scorecard"]``. The dataset's metadata adds an ``fpgym`` record (env id, kwargs, level, seeds, policy, versions)
and the protocol's evaluation env (the same kwargs at :data:`fpgym.eval.protocol.REPORT_LEVEL`) as Minari's
``eval_env_spec``, so ``dataset.recover_environment()`` rebuilds the collection env and
``recover_environment(eval_env=True)`` the reporting one.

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
import math
import os
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.eval.protocol import EVAL_SEEDS, REPORT_LEVEL

LEVELS = ("none", "train", "test")
DATA_FORMAT = "arrow"
POLICY = "expert"


def default_dataset_id(env_id: str, level: str, policy: str = POLICY, version: int = 0) -> str:
    """The default dataset id of an env's demonstrations, e.g. ``fpgym/PumaPolish/expert-train-v0``.

    Args:
        env_id: a registered fpgym id (``fpgym/PumaPolish-v0``).
        level: the randomisation level of the episodes.
        policy: the demonstrating policy's name.
        version: the dataset version.
    """
    name = env_id.split("/")[-1].rsplit("-v", 1)[0]
    return f"fpgym/{name}/{policy}-{level}-v{int(version)}"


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


def collect(
    env_id: str,
    episodes: int,
    level: str,
    seed0: int,
    dataset_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    data_path: str | os.PathLike[str] | None = None,
) -> Any:
    """Runs the env's expert for ``episodes`` seeded episodes and writes them as a Minari dataset.

    Episode ``i`` is reset with seed ``seed0 + i`` at randomisation level ``level``; the action recorded is the one
    the env received (the expert's, as the action space's dtype). Each episode's metadata holds its ``seed``,
    ``total_steps``, ``scorecard`` (the flat dict of :class:`fpgym.wrappers.Scorecard`), ``return`` and
    ``terminated`` (module docstring).

    Args:
        env_id: a registered fpgym id.
        episodes: how many episodes (>= 1).
        level: ``"none"``, ``"train"`` or ``"test"`` (the protocol trains on ``"train"``).
        seed0: the first episode's reset seed.
        dataset_id: Minari id (default :func:`default_dataset_id`).
        env_kwargs: more env kwargs (their ``randomize``, if any, must equal ``level``).
        data_path: Minari's dataset root for this call (default: ``$MINARI_DATASETS_PATH``, else ``~/.minari``).

    Returns:
        The written ``minari.MinariDataset``.

    Raises:
        ValueError: a bad level, episode count or kwarg, a seed among the protocol's evaluation seeds, a malformed
            id, or a dataset of that id already there.
    """
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage import get_dataset_path

    from fpgym.experts import make_expert
    from fpgym.wrappers import Scorecard

    if level not in LEVELS:
        raise ValueError(f"unknown randomisation level {level!r}; choose one of {LEVELS}")
    if int(episodes) < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    kwargs = dict(env_kwargs or {})
    if kwargs.get("randomize", level) != level:
        raise ValueError(f"env_kwargs randomize={kwargs['randomize']!r} contradicts level={level!r}")
    kwargs["randomize"] = level
    seeds = [int(seed0) + i for i in range(int(episodes))]
    clash = sorted(set(seeds) & set(EVAL_SEEDS))
    if clash:
        raise ValueError(f"seeds {clash[0]}..{clash[-1]} are the protocol's evaluation seeds (fpgym.eval.protocol."
                         "EVAL_SEEDS): demonstrations are training data, choose another seed0")
    dataset_id = dataset_id or default_dataset_id(env_id, level)
    parse_dataset_id(dataset_id)  # a malformed id fails here, before any episode runs

    with datasets_path(data_path):
        if os.path.exists(get_dataset_path(dataset_id)):
            raise ValueError(f"a Minari dataset {dataset_id} exists already under {get_dataset_path()}")
        raw = gym.make(env_id, **kwargs)
        env = Scorecard(raw)
        expert = make_expert(raw)
        dtype = env.action_space.dtype
        buffers, metadata = [], []
        for seed in seeds:
            obs, _ = env.reset(seed=seed)
            observations, actions, rewards, terminations, truncations = [obs], [], [], [], []
            while True:
                action = np.asarray(expert(obs), dtype=dtype)
                obs, reward, terminated, truncated, info = env.step(action)
                observations.append(obs)
                actions.append(action)
                rewards.append(float(reward))
                terminations.append(bool(terminated))
                truncations.append(bool(truncated))
                if terminated or truncated:
                    break
            buffers.append(EpisodeBuffer(seed=seed, observations=np.array(observations), actions=np.array(actions),
                                         rewards=rewards, terminations=terminations, truncations=truncations))
            card = {k: _json_value(v) for k, v in info["scorecard"].items()}
            metadata.append({"scorecard": card, "return": float(np.sum(rewards)), "terminated": bool(terminated)})
        spec = raw.spec
        env.close()
        assert spec is not None
        eval_spec = dataclasses.replace(spec, kwargs={**spec.kwargs, "randomize": REPORT_LEVEL})
        import fpgym

        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="`author_email` is set to None")  # fpgym has no address
            dataset = minari.create_dataset_from_buffers(
                dataset_id,
                buffers,
                env=spec,
                eval_env=eval_spec,
                algorithm_name=f"fpgym {POLICY}: fpgym.make_expert(env) ({env_id}), default variant",
                author="fpgym",
                code_permalink=f"fpgym {fpgym.__version__}: fpgym.learn.demonstrations.collect",
                description=(f"{len(seeds)} episodes of the expert on {env_id} at randomisation level {level!r}, "
                             f"reset seeds {seeds[0]}..{seeds[-1]}; episode metadata: scorecard, return, terminated"),
                data_format=DATA_FORMAT,
                requirements=_requirements(),
            )
        dataset.storage.update_episode_metadata(metadata, range(len(seeds)))
        dataset.storage.update_metadata({"fpgym": {
            "env_id": env_id, "env_kwargs": kwargs, "level": level, "seeds": seeds, "policy": POLICY,
            "fpgym_version": fpgym.__version__, "minari_version": minari.__version__}})
    return dataset


def load(dataset_id: str, data_path: str | os.PathLike[str] | None = None) -> Any:
    """``minari.load_dataset(dataset_id)`` under the root ``data_path`` (default: Minari's)."""
    import minari

    with datasets_path(data_path):
        return minari.load_dataset(dataset_id)


def episode_metadata(dataset: Any) -> list[dict[str, Any]]:
    """Every episode's metadata (``id``, ``seed``, ``total_steps``, ``scorecard``, ``return``, ``terminated``), in the
    dataset's episode order."""
    return list(dataset.storage.get_episode_metadata(dataset.episode_indices))


def fpgym_metadata(dataset: Any) -> dict[str, Any]:
    """The dataset's ``fpgym`` record (env id, kwargs, level, seeds, policy, versions)."""
    record = dataset.storage.metadata.get("fpgym")
    if not isinstance(record, dict):
        raise ValueError(f"{dataset.id} was not written by fpgym.learn.demonstrations.collect (no 'fpgym' metadata)")
    return record


def summary(dataset: Any) -> dict[str, Any]:
    """Id, episodes, steps, where it is on disk, and the mean scorecard success and e3 RMS of its episodes."""
    cards = [m["scorecard"] for m in episode_metadata(dataset)]

    def mean(key: str) -> float:
        values = [float(c[key]) for c in cards if math.isfinite(float(c[key]))]
        return float(np.mean(values)) if values else math.nan

    return {"id": dataset.id, "episodes": int(dataset.total_episodes), "steps": int(dataset.total_steps),
            "path": os.path.dirname(str(dataset.storage.data_path)), "success": mean("success"),
            "force_err_rms_n": mean("force_err_rms_n")}


def transitions(datasets: Sequence[Any]) -> tuple[np.ndarray, np.ndarray]:
    """``(observations, actions)`` of every step of the datasets: the observation each action was taken on (the
    episode's last observation, which has no action, is left out)."""
    obs, act = [], []
    for dataset in datasets:
        for episode in dataset.iterate_episodes():
            obs.append(np.asarray(episode.observations)[:-1])
            act.append(np.asarray(episode.actions))
    if not obs:
        raise ValueError("the datasets hold no episodes")
    return np.concatenate(obs), np.concatenate(act)


__all__ = ["LEVELS", "collect", "datasets_path", "default_dataset_id", "episode_metadata", "fpgym_metadata", "load",
           "summary", "transitions"]
