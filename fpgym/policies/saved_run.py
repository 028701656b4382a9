"""A saved run's folder, read and written: its files, their hashes, its atomic write and its lock.

A run folder (``train.py``'s ``--out``, or :func:`fpgym.learn.zoo.export`'s) holds

* ``policy.pt`` — the policy network's weights, a torch state dict read with ``torch.load(weights_only=True)``
  (tensors only: no code runs when it is read);
* ``obs_norm.npz`` — the observation normalisation (SB3 ``VecNormalize``'s running mean and variance, clip and
  epsilon), read with ``np.load(allow_pickle=False)`` and validated (:func:`read_norm`);
* ``model.zip`` and ``vecnormalize.pkl`` — the same, as stable-baselines3 writes them, for SB3 users: fpgym never
  loads them on this path (an SB3 zip and a VecNormalize pickle are pickles, and a pickle runs code);
* ``run.json``, written last — the env id and kwargs, the wrapper settings (:class:`RunSpec`), the versions and
  every kwarg the env was built with (``env_id``, ``env_version``, ``fpgym_version``, ``env_kwargs_resolved``:
  :func:`fpgym.policies.versions.version_record`), the network that ``policy.pt`` fits (algorithm, policy kwargs,
  observation and action spaces: the SB3 policy is built fresh from it) and the SHA-256 of every file above
  (``files``).

:func:`load_run` / :func:`pack` / :class:`RunPolicy` refuse — one line, a :class:`RunFileError` naming the file
and what is wrong — a folder whose vouched files are missing, do not match their hashes or fail validation. A
plain SB3 zip (no ``run.json`` beside it) and a run folder of the first format (no hashes; its model loaded by
unpickling) load only with ``trust=True`` (``evaluate.py --trust``): :data:`TRUST_HINT`. A run trained on another
version of its id, on kwargs that resolve otherwise here, or recording no version (written before fpgym recorded
them) is refused in one line, or acts in the id's current version with a loud warning under
``allow_version_mismatch=True`` (``evaluate.py --allow-version-mismatch``):
:func:`fpgym.policies.versions.check_record`.

A writer builds the run in a sibling staging folder (:func:`begin_run`: ``<out>.partial``) and renames it into
place when it is complete (:func:`publish_run`), holding ``<out>.lock`` (:class:`RunLock`) meanwhile; so a folder
named ``<out>`` is a whole run or nothing, and two writers into one ``<out>`` cannot mix their files.

This module imports no env, wrapper or trainer, and neither torch nor stable-baselines3 until a model is read.
:func:`fpgym.eval.run_env.make_run_env` rebuilds the env a run was trained in; the expert a run names is checked
where the name is looked up (:mod:`fpgym.policies.registry`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import os
import shutil
import stat
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.extras import require
from fpgym.policies.versions import VERSION_KEYS, VersionMismatchError, check_record, version_record
from fpgym.registration import RENDER_KWARGS

RUN_FILE = "run.json"
NORM_FILE = "obs_norm.npz"
MODEL_FILE = "model.zip"
WEIGHTS_FILE = "policy.pt"
VECNORM_FILE = "vecnormalize.pkl"
VOUCHED = (WEIGHTS_FILE, NORM_FILE, MODEL_FILE, VECNORM_FILE)
"""The files ``run.json`` may vouch for (by SHA-256); any other name in its ``files`` is refused."""
FORMAT = 2
"""``run.json``'s format: 2 carries ``files`` (hashes) and ``network``; 1 (before) neither."""
TRUST_HINT = "an SB3 zip unpickles code; pass --trust only for files you made"
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Identity")
"""The ``torch.nn`` activations a recorded network may name (``policy_kwargs["activation_fn"]``)."""
ALGOS = ("sac", "td3", "ppo", "a2c", "ddpg")
"""The stable-baselines3 algorithms whose ``MlpPolicy`` a run's network is rebuilt as."""
IGNORED_KWARGS = ("optimizer_class", "optimizer_kwargs")
"""Policy kwargs that do not act (the optimiser): not recorded, not rebuilt."""


class RunFileError(ValueError):
    """A run file that is missing, changed, malformed or untrusted; or a run folder in use (one line)."""


@dataclass(frozen=True)
class RunSpec:
    """How a model was trained (``run.json``).

    Attributes:
        env: the env id.
        env_kwargs: its kwargs (the training randomisation level included as ``randomize``).
        algo: ``"sac"``, ``"td3"`` or ``"ppo"``.
        residual: the policy's action is a residual over the expert (else: the whole action, a zero expert).
        expert: the classical controller the residual is over, by name (:data:`fpgym.policies.registry.EXPERTS`:
            ``"expert"``, ``"expert-wrist"``, ...; runs written before this field: ``"expert"``).
        scale: residual authority (from scratch: 1).
        policy_period: env steps per policy step.
        observation, history, reward: the :class:`fpgym.wrappers.Residual` settings.
        obs_shape: the policy's observation shape.
        extra: training settings (seed, timesteps, network, ...), for the record.
        space: the expert's residual space the policy acts in (:class:`fpgym.residual.space.ResidualSpace`; runs written
            before this field: ``"action"``, the only one there was).
        reward_force_scale_n: the residual reward's force scale (``ResidualReward.force_scale_n``; ``None``: the
            task's).
    """

    env: str
    env_kwargs: dict[str, Any]
    algo: str
    residual: bool
    scale: float
    policy_period: int
    # The defaults below are the file format's (what a record that predates the field meant), not the defaults
    # table's (fpgym.residual.defaults): a record must keep meaning what it meant when the table changes.
    observation: str = "policy"
    history: int = 3
    reward: str = "residual"
    obs_shape: tuple[int, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)
    expert: str = "expert"
    space: str = "action"
    reward_force_scale_n: float | None = None

    def to_json(self) -> dict[str, Any]:
        """The JSON record (without ``files`` and ``network``: :func:`save_run` adds them)."""
        return {
            "format": FORMAT,
            "env": self.env,
            "env_kwargs": self.env_kwargs,
            "algo": self.algo,
            "residual": self.residual,
            "scale": self.scale,
            "policy_period": self.policy_period,
            "observation": self.observation,
            "history": self.history,
            "reward": self.reward,
            "obs_shape": list(self.obs_shape),
            "extra": self.extra,
            "expert": self.expert,
            "space": self.space,
            "reward_force_scale_n": self.reward_force_scale_n,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunSpec:
        """From a :meth:`to_json` record.

        Raises:
            KeyError, TypeError, ValueError: a record that is not one (:func:`_spec_of` turns them into one line).
        """
        keys = (
            "env",
            "env_kwargs",
            "algo",
            "residual",
            "scale",
            "policy_period",
            "observation",
            "history",
            "reward",
            "extra",
        )
        return cls(
            **{k: data[k] for k in keys},
            obs_shape=tuple(int(n) for n in data["obs_shape"]),
            expert=data.get("expert", "expert"),
            space=data.get("space", "action"),
            reward_force_scale_n=data.get("reward_force_scale_n"),
        )


def sha256(data: bytes) -> str:
    """The SHA-256 of ``data``, as hex."""
    return hashlib.sha256(data).hexdigest()


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:200]}" if text else type(exc).__name__


# --- the network a run's weights fit -------------------------------------------------------------------------------


def _box_record(space: gym.Space, what: str) -> dict[str, Any]:
    if not isinstance(space, gym.spaces.Box):
        raise ValueError(f"a run records Box {what} spaces only, not {type(space).__name__}")

    def values(bound: np.ndarray) -> list[float | str]:  # strict JSON: an infinite bound as "inf" / "-inf"
        return [v if np.isfinite(v) else str(v) for v in bound.astype(float).ravel().tolist()]

    return {"shape": list(space.shape), "dtype": str(space.dtype), "low": values(space.low), "high": values(space.high)}


def _encode_kwargs(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in kwargs.items():
        if key in IGNORED_KWARGS:
            continue
        if key == "activation_fn":
            name = value if isinstance(value, str) else getattr(value, "__name__", repr(value))
            if name not in ACTIVATIONS:
                raise ValueError(f"a run records the activations {ACTIVATIONS}, not {name}")
            out[key] = name
            continue
        try:
            json.dumps(value, allow_nan=False)
        except (TypeError, ValueError):
            raise ValueError(f"a run records plain policy kwargs only, not {key}={value!r}") from None
        out[key] = value
    return out


POLICY_NAMES = ("MlpPolicy", "LayerNormCriticPolicy")
"""The policy classes a run may name: SB3's ``MlpPolicy``, or SAC's/TD3's with LayerNorm critics
(:mod:`fpgym.policies.critic_norm`, whose :data:`~fpgym.policies.critic_norm.POLICY_NAME` is the second)."""


def network_record(
    algo: str,
    policy_kwargs: Mapping[str, Any],
    observation_space: gym.Space,
    action_space: gym.Space,
    use_sde: bool = False,
    policy: str = "MlpPolicy",
) -> dict[str, Any]:
    """``run.json``'s ``network``: what an SB3 ``MlpPolicy`` is rebuilt from (:func:`build_policy`).

    Args:
        algo: one of :data:`ALGOS`.
        policy_kwargs: the model's ``policy_kwargs`` (``activation_fn`` as a ``torch.nn`` class or its name; the
            optimiser's kwargs are left out).
        observation_space, action_space: the policy's Box spaces.
        use_sde: PPO/A2C: the algorithm's ``use_sde`` (SAC/TD3 carry it in ``policy_kwargs``).
        policy: ``"MlpPolicy"`` (SB3's), or SAC's/TD3's with LayerNorm critics
            (:data:`fpgym.policies.critic_norm.POLICY_NAME`).

    Raises:
        ValueError: an algorithm, a space or a kwarg a run cannot record as plain data.
    """
    if algo not in ALGOS:
        raise ValueError(f"a run records the algorithms {ALGOS}, not {algo!r}")
    if policy not in POLICY_NAMES or (policy != "MlpPolicy" and algo not in ("sac", "td3")):
        raise ValueError(f"a run records the policies {POLICY_NAMES} (the second for SAC/TD3), not {policy!r}")
    return {
        "algo": algo,
        "policy": policy,
        "policy_kwargs": _encode_kwargs(policy_kwargs),
        "use_sde": bool(use_sde),
        "observation_space": _box_record(observation_space, "observation"),
        "action_space": _box_record(action_space, "action"),
    }


def _box_of(record: Mapping[str, Any]) -> gym.spaces.Box:
    shape = tuple(int(n) for n in record["shape"])
    dtype = np.dtype(str(record["dtype"]))
    if dtype.kind != "f":
        raise ValueError(f"space dtype {dtype} is not a float type")
    low = np.array([float(v) for v in record["low"]]).reshape(shape).astype(dtype)
    high = np.array([float(v) for v in record["high"]]).reshape(shape).astype(dtype)
    return gym.spaces.Box(low, high, shape, dtype)


def _decode_kwargs(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    import torch

    out = dict(kwargs)
    if "activation_fn" in out:
        if out["activation_fn"] not in ACTIVATIONS:
            raise ValueError(f"activation_fn {out['activation_fn']!r} is not one of {ACTIVATIONS}")
        out["activation_fn"] = getattr(torch.nn, out["activation_fn"])
    return out


def require_train(what: str) -> None:
    """Torch and stable-baselines3 (the ``train`` extra) for ``what`` (a saved policy, its files), else
    :class:`fpgym.extras.MissingExtraError` naming the extra in one line."""
    require("train", "torch", "stable_baselines3", what=what)


MAX_NETWORK_PARAMS = 50_000_000
"""The most parameters a run's network may have (200 MB of float32 per copy; train.py's default net has ≈ 40 000):
a record edited to huge layers is refused before torch tries to allocate them."""


def network_size(net_arch: Any, n_obs: int, n_act: int) -> float:
    """An upper estimate of an MLP policy's parameters: every list of layer widths in ``net_arch`` (a list, or a
    dict of lists: actor, critic) as a chain from the observation to the action, ×4 for the critics and targets.

    Raises:
        ValueError: a width that is not a whole number ≥ 1.
    """
    chains = net_arch.values() if isinstance(net_arch, Mapping) else [net_arch or [64, 64]]
    total = 0.0
    for chain in chains:
        widths = [n_obs, *chain, n_act]
        for w in chain:
            if isinstance(w, bool) or not isinstance(w, int) or w < 1:
                raise ValueError(f"net_arch has a layer of {str(w)[:30]} units, not a whole number >= 1")
        total += sum(float(a + 1) * float(b) for a, b in zip(widths[:-1], widths[1:]))
    return 4.0 * total


def build_policy(network: Mapping[str, Any], state: Mapping[str, Any], source: str = "the run") -> Any:
    """The SB3 ``MlpPolicy`` that ``network`` (:func:`network_record`) describes, built fresh, with the weights
    ``state`` loaded (strictly: every tensor, each of its shape), on the CPU, in evaluation mode — what SB3's own
    ``load`` builds, without unpickling anything.

    Raises:
        RunFileError: a network record that is not one, or weights that do not fit it.
    """
    require_train(f"the policy of {source}")
    import stable_baselines3 as sb3

    try:
        algo = str(network["algo"])
        name = network.get("policy", "MlpPolicy")
        if algo not in ALGOS or name not in POLICY_NAMES or (name != "MlpPolicy" and algo not in ("sac", "td3")):
            raise ValueError(f"one of {POLICY_NAMES} of {ALGOS}, not {name!r} of {algo!r}")
        if name == "MlpPolicy":
            policy_class = getattr(sb3, algo.upper()).policy_aliases["MlpPolicy"]
        else:  # a class of fpgym's own table, by name: the file carries no code
            from fpgym.policies.critic_norm import POLICIES

            policy_class = POLICIES[algo]
        kwargs = _decode_kwargs(network.get("policy_kwargs") or {})
        if algo in ("ppo", "a2c"):
            kwargs["use_sde"] = bool(network.get("use_sde", False))
        if algo == "ddpg":
            kwargs.setdefault("n_critics", 1)
        spaces = _box_of(network["observation_space"]), _box_of(network["action_space"])
        size = network_size(kwargs.get("net_arch"), int(np.prod(spaces[0].shape)), int(np.prod(spaces[1].shape)))
        if size > MAX_NETWORK_PARAMS:
            raise ValueError(
                f"its layers hold ≈ {size:.3g} parameters, more than the {MAX_NETWORK_PARAMS:.3g} a run may describe"
            )
        policy = policy_class(*spaces, lambda _: 0.0, **kwargs)
    except (KeyError, TypeError, ValueError, AttributeError, RuntimeError, MemoryError, OverflowError) as exc:
        raise RunFileError(f"{source}: {RUN_FILE}'s network cannot be built ({_one_line(exc)})") from None
    try:
        policy.load_state_dict(dict(state), strict=True)
    except (RuntimeError, TypeError, ValueError) as exc:
        raise RunFileError(
            f"{source}: {WEIGHTS_FILE} does not fit the network {RUN_FILE} describes ({_one_line(exc)})"
        ) from None
    policy.set_training_mode(False)
    return policy.to("cpu")


def read_weights(data: bytes, source: str, name: str = WEIGHTS_FILE) -> dict[str, Any]:
    """A state dict of tensors from ``data`` (``torch.load(weights_only=True)``: anything else, a pickled object
    with code among it included, is refused without running it).

    Raises:
        RunFileError: not a state dict of tensors.
    """
    require_train(f"{source}'s {name}")
    import torch

    try:
        state = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - whatever the bytes are, one line naming the file
        raise RunFileError(f"{source}: {name} is not a plain tensor state dict ({_one_line(exc)})") from None
    if (
        not isinstance(state, Mapping)
        or not state
        or not all(isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items())
    ):
        raise RunFileError(f"{source}: {name} is not a state dict of named tensors")
    return dict(state)


def weights_bytes(state: Mapping[str, Any]) -> bytes:
    """A state dict as :data:`WEIGHTS_FILE`'s bytes."""
    import torch

    buffer = io.BytesIO()
    torch.save({k: v.detach().cpu() for k, v in state.items()}, buffer)
    return buffer.getvalue()


# --- the observation normalisation ---------------------------------------------------------------------------------


def read_norm(data: bytes, shape: Sequence[int], source: str) -> tuple[np.ndarray, np.ndarray, float]:
    """``obs_norm.npz`` validated: ``(mean, 1/sqrt(var + epsilon), clip)``.

    The file must hold ``mean`` and ``var`` of the policy observation's ``shape`` (finite; the variance > 0),
    ``clip`` (finite, > 0) and ``epsilon`` (finite, > 0), as numbers, no pickled objects.

    Raises:
        RunFileError: what is wrong, naming the file.
    """
    where = f"{source}: {NORM_FILE}"
    try:
        npz = np.load(io.BytesIO(data), allow_pickle=False)
        arrays = {key: npz[key] for key in ("mean", "var", "clip", "epsilon") if key in npz.files}
    except Exception as exc:  # noqa: BLE001 - bad bytes of any kind: one line
        raise RunFileError(f"{where} is not a NumPy .npz of arrays ({_one_line(exc)})") from None
    missing = [key for key in ("mean", "var", "clip", "epsilon") if key not in arrays]
    if missing:
        raise RunFileError(f"{where} lacks {', '.join(missing)}")
    for key, value in arrays.items():
        if value.dtype.kind not in "fiu":
            raise RunFileError(f"{where}: {key} is of dtype {value.dtype}, not numbers")
    shape = tuple(int(n) for n in shape)
    for key in ("mean", "var"):
        if arrays[key].shape != shape:
            raise RunFileError(f"{where}: {key} has shape {arrays[key].shape}, the policy's observation {shape}")
    for key in ("clip", "epsilon"):
        if arrays[key].shape != ():
            raise RunFileError(f"{where}: {key} has shape {arrays[key].shape}, not a scalar")
    mean, var = arrays["mean"].astype(np.float64), arrays["var"].astype(np.float64)
    clip, epsilon = float(arrays["clip"]), float(arrays["epsilon"])
    if not np.isfinite(mean).all():
        raise RunFileError(f"{where}: mean is not finite")
    if not (np.isfinite(var).all() and (var > 0).all()):
        raise RunFileError(f"{where}: var is not finite and > 0 (min {np.min(var)!r})")
    for key, value in (("clip", clip), ("epsilon", epsilon)):
        if not (np.isfinite(value) and value > 0):
            raise RunFileError(f"{where}: {key} is {value!r}, not finite and > 0")
    return arrays["mean"], 1.0 / np.sqrt(arrays["var"] + arrays["epsilon"]), clip


def norm_bytes(obs_rms: Any, clip_obs: float, epsilon: float) -> bytes:
    """A VecNormalize's ``obs_rms`` (mean, var), clip and epsilon as :data:`NORM_FILE`'s bytes."""
    buffer = io.BytesIO()
    np.savez(buffer, mean=obs_rms.mean, var=obs_rms.var, clip=clip_obs, epsilon=epsilon)
    return buffer.getvalue()


# --- run.json ------------------------------------------------------------------------------------------------------


def _record_of(data: bytes, source: str) -> dict[str, Any]:
    if len(data) > FILE_LIMITS[RUN_FILE]:
        raise RunFileError(
            f"{source}: {RUN_FILE} is {len(data)} bytes, more than the {FILE_LIMITS[RUN_FILE]} a run file may have"
        )
    try:
        record = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise RunFileError(f"{source}: {RUN_FILE} is not JSON ({_one_line(exc)})") from None
    except (RecursionError, MemoryError):
        raise RunFileError(f"{source}: {RUN_FILE} is nested too deep or too large to read") from None
    if not isinstance(record, dict):
        raise RunFileError(f"{source}: {RUN_FILE} is not a JSON object")
    return record


def _spec_of(record: dict[str, Any], source: str) -> RunSpec:
    try:
        spec = RunSpec.from_json(record)
    except KeyError as exc:
        raise RunFileError(f"{source}: {RUN_FILE} lacks the field {exc}") from None
    except (TypeError, ValueError) as exc:
        raise RunFileError(f"{source}: {RUN_FILE} is not a run record ({_one_line(exc)})") from None
    if not (isinstance(spec.env, str) and isinstance(spec.env_kwargs, dict) and isinstance(spec.extra, dict)):
        raise RunFileError(f"{source}: {RUN_FILE}'s env must be a string, env_kwargs and extra objects")
    problem = settings_problem(spec)
    if problem:
        raise RunFileError(f"{source}: {RUN_FILE}'s {problem}")
    return spec


MAX_POLICY_PERIOD = 1000
"""The most env steps a policy step may span (1 s of the PUMA's 1 kHz; train.py refuses more)."""
MAX_SCALE = 4.0
"""The largest residual authority of any residual space (:class:`fpgym.residual.space.ResidualSpace`'s ``max_scale``);
the run env checks a run's against its own space's."""
MAX_OBS_SIZE = 100_000
"""The most floats a policy observation may have."""


def settings_problem(spec: RunSpec) -> str | None:
    """What is wrong with a run's settings, against the bounds the trainer keeps (``None``: nothing): a record
    edited to values it never writes would otherwise be scored as something else."""

    def whole(value: Any) -> bool:
        return isinstance(value, int) and not isinstance(value, bool)

    def real(value: Any) -> bool:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(float(value))

    from fpgym.residual.observation import MAX_HISTORY, OBSERVATIONS
    from fpgym.residual.reward import REWARDS

    if spec.algo not in ALGOS:
        return f"algo must be one of {', '.join(ALGOS)}, not {spec.algo!r}"
    if not isinstance(spec.residual, bool):
        return f"residual must be true or false, not {spec.residual!r}"
    if not (real(spec.scale) and 0.0 <= float(spec.scale) <= MAX_SCALE):
        return f"scale must be in [0, {MAX_SCALE:g}], not {str(spec.scale)[:40]}"
    if not (whole(spec.policy_period) and 1 <= spec.policy_period <= MAX_POLICY_PERIOD):
        return f"policy_period must be a whole number in [1, {MAX_POLICY_PERIOD}], not {str(spec.policy_period)[:40]}"
    if not (whole(spec.history) and 0 <= spec.history <= MAX_HISTORY):
        return f"history must be a whole number in [0, {MAX_HISTORY}], not {str(spec.history)[:40]}"
    if spec.observation not in OBSERVATIONS or spec.reward not in REWARDS:
        return (
            f"observation and reward must be of {OBSERVATIONS} and {REWARDS}, not {spec.observation!r}, {spec.reward!r}"
        )
    if not (spec.obs_shape and all(n >= 1 for n in spec.obs_shape) and math.prod(spec.obs_shape) <= MAX_OBS_SIZE):
        return f"obs_shape must be positive sizes of at most {MAX_OBS_SIZE} floats in all, not {spec.obs_shape}"
    if spec.reward_force_scale_n is not None and not (
        real(spec.reward_force_scale_n) and 0.0 < float(spec.reward_force_scale_n) <= 1e6
    ):
        return f"reward_force_scale_n must be null or in (0, 1e6] N, not {str(spec.reward_force_scale_n)[:40]}"
    if not (isinstance(spec.expert, str) and isinstance(spec.space, str)):
        return "expert and space must be names"
    return None


def _hashes_of(record: dict[str, Any], source: str) -> dict[str, str]:
    files = record.get("files")
    if not isinstance(files, dict) or WEIGHTS_FILE not in files:
        raise RunFileError(f"{source}: {RUN_FILE} vouches for no {WEIGHTS_FILE} (its 'files' hashes)")
    for name, digest in files.items():
        if name not in VOUCHED:
            raise RunFileError(f"{source}: {RUN_FILE} vouches for {name!r}, not a run file ({', '.join(VOUCHED)})")
        if not (isinstance(digest, str) and len(digest) == 64):
            raise RunFileError(f"{source}: {RUN_FILE}'s hash of {name} is not a SHA-256")
    return files


def _check_hash(name: str, data: bytes, hashes: Mapping[str, str], source: str) -> None:
    if sha256(data) != hashes[name]:
        raise RunFileError(
            f"{source}: {name} does not match its SHA-256 in {RUN_FILE}: the file was changed or cut short"
        )


def save_run(
    folder: str,
    spec: RunSpec,
    network: Mapping[str, Any],
    weights: Mapping[str, Any],
    obs_rms: Any = None,
    clip_obs: float = 10.0,
    epsilon: float = 1e-8,
    vouch: Sequence[str] = (MODEL_FILE, VECNORM_FILE),
) -> None:
    """Writes a run's files into ``folder`` — ``policy.pt`` (``weights``, a state dict), ``obs_norm.npz`` (from a
    VecNormalize's ``obs_rms``, if given) and, last, ``run.json`` with ``network`` (:func:`network_record`) and
    the SHA-256 of those two and of the files of ``vouch`` that ``folder`` holds (SB3's ``model.zip`` and
    ``vecnormalize.pkl``, written before), and the versions and resolved kwargs of ``spec.env`` with
    ``spec.env_kwargs`` here (:func:`fpgym.policies.versions.version_record`). Write into a staging folder
    (:func:`begin_run`), then publish it.

    Raises:
        ValueError: ``spec.env`` is not a registered fpgym id, or takes no kwarg of ``spec.env_kwargs``.
    """
    versions = version_record(spec.env, spec.env_kwargs)  # before any file is written
    files = {WEIGHTS_FILE: weights_bytes(weights)}
    if obs_rms is not None:
        files[NORM_FILE] = norm_bytes(obs_rms, clip_obs, epsilon)
    hashes = {}
    for name, data in files.items():
        with open(os.path.join(folder, name), "wb") as f:
            f.write(data)
        hashes[name] = sha256(data)
    for name in vouch:
        path = os.path.join(folder, name)
        if os.path.isfile(path):
            with open(path, "rb") as f:
                hashes[name] = sha256(f.read())
    record = {**spec.to_json(), **versions, "network": dict(network), "files": hashes, "obs_norm": NORM_FILE in files}
    tmp = os.path.join(folder, RUN_FILE + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(record, f, indent=2)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, os.path.join(folder, RUN_FILE))


# --- reading -------------------------------------------------------------------------------------------------------

FILE_LIMITS = {
    RUN_FILE: 4 << 20,
    WEIGHTS_FILE: 512 << 20,
    NORM_FILE: 16 << 20,
    MODEL_FILE: 1 << 30,
    VECNORM_FILE: 64 << 20,
}
"""The largest size a run file may have [bytes]: a run.json of 4 MiB, weights of 512 MiB (a policy of 128 million
float32 parameters, far above the largest network a run may describe: :data:`MAX_NETWORK_PARAMS`), ... A file
beyond it, or one that is not a regular file (a FIFO, a device, a symlink to one), is refused before it is
read: it would hang the reader or exhaust its memory."""


def _read(path: str, source: str, why: str = "", size: int | None = None) -> bytes:
    """A run file's bytes: only a regular file, at most :data:`FILE_LIMITS` of its name (and of ``size`` bytes
    exactly, when the record gives it).

    Raises:
        RunFileError: missing, not a regular file, too large, of another size than recorded, or unreadable.
    """
    name = os.path.basename(path)
    limit = FILE_LIMITS.get(name, FILE_LIMITS[MODEL_FILE])
    try:
        info = os.stat(path)  # follows a symlink: what would be read
        if not stat.S_ISREG(info.st_mode):
            raise RunFileError(
                f"{source}: {name} is not a regular file (a FIFO, a device or a symlink to one is never read)"
            )
        if info.st_size > limit:
            raise RunFileError(f"{source}: {name} is {info.st_size} bytes, more than the {limit} a run file may have")
        if size is not None and info.st_size != size:
            raise RunFileError(
                f"{source}: {name} is {info.st_size} bytes, not the {size} {RUN_FILE} records: the "
                f"file was changed or cut short"
            )
        with open(path, "rb") as f:
            return f.read(limit + 1)
    except FileNotFoundError:
        raise RunFileError(f"{source}: {name} is missing{why}") from None
    except (OSError, MemoryError) as exc:
        raise RunFileError(f"{source}: {name} cannot be read ({_one_line(exc)})") from None


def pack(model_path: str) -> dict[str, bytes]:
    """A saved run's files as bytes, to load here or ship to another process (:class:`RunPolicy`).

    ``model_path``: a run's ``model.zip`` (or any path in its folder). A folder with a ``run.json`` of the
    current format is checked whole — every file it vouches for present and matching its hash — and packed as
    ``run.json``, ``policy.pt`` and ``obs_norm.npz`` (what acting needs). Without a ``run.json``: the model file
    alone (a plain SB3 zip, which only a trusted load reads); a first-format ``run.json``: it with ``model.zip`` and
    ``obs_norm.npz``.

    Raises:
        RunFileError: a missing, changed or malformed file, named.
    """
    folder = os.path.dirname(os.path.abspath(model_path))
    run_path = os.path.join(folder, RUN_FILE)
    if os.path.lexists(run_path) and not os.path.isfile(run_path):
        raise RunFileError(
            f"{folder}: {RUN_FILE} is not a regular file (a FIFO, a device or a symlink to one is never read)"
        )
    if not os.path.isfile(run_path):
        if os.path.isdir(model_path) or not os.path.exists(model_path):
            raise RunFileError(f"{model_path}: no such model file (and no {RUN_FILE} beside it)")
        return {MODEL_FILE: _read(model_path, folder)}
    data = _read(run_path, folder)
    record = _record_of(data, folder)
    if record.get("format", 1) != FORMAT:
        out = {RUN_FILE: data}
        for name in (MODEL_FILE, NORM_FILE):
            if os.path.isfile(os.path.join(folder, name)):
                out[name] = _read(os.path.join(folder, name), folder)
        return out
    hashes = _hashes_of(record, folder)
    out = {RUN_FILE: data}
    for name in hashes:
        why = f" ({RUN_FILE} vouches for it): the run was not saved whole"
        content = _read(os.path.join(folder, name), folder, why)
        _check_hash(name, content, hashes, folder)
        if name in (WEIGHTS_FILE, NORM_FILE):
            out[name] = content
    return out


class RunPolicy:
    """A trained policy as it was trained: ``obs → action`` on the run's env
    (:func:`fpgym.eval.run_env.make_run_env`).

    A run folder of the current format is loaded without unpickling: the SB3 policy is built fresh from
    ``run.json``'s network and given ``policy.pt``'s tensors (:func:`build_policy`); ``obs_norm.npz`` is validated
    (:func:`read_norm`). A plain SB3 zip or a first-format run is loaded by SB3's own unpickling, only if trusted.

    Args:
        files: :func:`pack`'s dict.
        source: where the files came from (for messages).
        trust: load a plain SB3 zip, or a first-format run, by unpickling (``evaluate.py --trust``).
        allow_version_mismatch: act, with a :class:`~fpgym.policies.versions.VersionMismatchWarning`, although the
            run was trained on another version of its id, on kwargs that resolve otherwise here, or records no
            version (``None``: :data:`fpgym.policies.versions.ALLOW_ENV` decides; ``evaluate.py
            --allow-version-mismatch`` sets it).

    Attributes:
        spec: the run's :class:`RunSpec` (``None``: a plain SB3 zip); allowed a version mismatch, its ``env`` is
            the id's current version.
        versions: the run's version record (:data:`fpgym.policies.versions.VERSION_KEYS`; ``{}``: none).
        model: the SB3 policy (or, trusted, the SB3 model): ``predict`` and ``observation_space``.

    Raises:
        RunFileError: a missing, changed, malformed or untrusted file, or a version mismatch not allowed, in one
            line.
    """

    def __init__(
        self,
        files: Mapping[str, bytes],
        source: str = "the model",
        trust: bool = False,
        allow_version_mismatch: bool | None = None,
    ) -> None:
        require_train(f"the saved policy {source}")
        set_policy_threads()
        self.source = source
        self.spec: RunSpec | None = None
        self.versions: dict[str, Any] = {}
        self._norm: tuple[np.ndarray, np.ndarray, float] | None = None
        if RUN_FILE not in files:
            if not trust:
                raise RunFileError(f"{source} is a plain stable-baselines3 zip (no {RUN_FILE} beside it): {TRUST_HINT}")
            self.model = _load_sb3(files[MODEL_FILE], source)
            return
        record = _record_of(files[RUN_FILE], source)
        self.spec = _spec_of(record, source)
        if record.get("format", 1) != FORMAT:
            if not trust:
                raise RunFileError(
                    f"{source}: {RUN_FILE} is of format {record.get('format', 1)!r}, without hashes, "
                    f"and its model loads by unpickling ({TRUST_HINT})"
                )
            if MODEL_FILE not in files:
                raise RunFileError(f"{source}: {MODEL_FILE} is missing")
            self.model = _load_sb3(files[MODEL_FILE], source)
            shape = tuple(self.model.observation_space.shape)
        else:
            hashes = _hashes_of(record, source)
            for name in (WEIGHTS_FILE, NORM_FILE):
                if name in hashes and name not in files:
                    raise RunFileError(f"{source}: {name} is missing ({RUN_FILE} vouches for it)")
                if name in files:
                    if name not in hashes:
                        raise RunFileError(f"{source}: {RUN_FILE} does not vouch for {name}")
                    _check_hash(name, files[name], hashes, source)
            normalised = record.get("obs_norm", VECNORM_FILE in hashes)  # train.py writes both or neither
            if normalised != (NORM_FILE in hashes):
                raise RunFileError(
                    f"{source}: {RUN_FILE} records observations {'' if normalised else 'not '}"
                    f"normalised, but {'does not vouch' if normalised else 'vouches'} for {NORM_FILE}"
                    f": the record and the files disagree"
                )
            network = record.get("network")
            if not isinstance(network, dict):
                raise RunFileError(f"{source}: {RUN_FILE} describes no network")
            self.model = build_policy(network, read_weights(files[WEIGHTS_FILE], source), source)
            shape = tuple(self.model.observation_space.shape)
            if self.spec.obs_shape != shape:
                raise RunFileError(
                    f"{source}: {RUN_FILE}'s obs_shape {self.spec.obs_shape} is not its network's {shape}"
                )
        if NORM_FILE in files:
            self._norm = read_norm(files[NORM_FILE], shape, source)
        self.versions = {key: record[key] for key in VERSION_KEYS if key in record}
        try:
            env = check_record(
                record, self.spec.env, self.spec.env_kwargs, f"{source}: {RUN_FILE}", allow_version_mismatch
            )
        except VersionMismatchError as exc:
            raise RunFileError(str(exc)) from None
        if env != self.spec.env:
            self.spec = dataclasses.replace(self.spec, env=env)

    def check(self, env: gym.Env) -> None:
        """Refuses (one line, naming both shapes and the env kwargs that differ from the run's) an env whose
        observation space does not fit the model's."""
        want = tuple(self.model.observation_space.shape)
        have = tuple(env.observation_space.shape)
        mine, theirs = getattr(self.model, "action_space", None), env.action_space
        if (
            self.spec is not None
            and isinstance(mine, gym.spaces.Box)
            and isinstance(theirs, gym.spaces.Box)
            and (
                mine.shape != theirs.shape
                or not np.array_equal(mine.low, theirs.low)
                or not np.array_equal(mine.high, theirs.high)
            )
        ):
            raise ValueError(
                f"{self.source} acts in [{mine.low.min():.3g}, {mine.high.max():.3g}]^{mine.shape}, but "
                f"the env it runs in takes [{theirs.low.min():.3g}, {theirs.high.max():.3g}]^"
                f"{theirs.shape}: {RUN_FILE}'s network action space was changed"
            )
        if want != have:
            name = env.unwrapped.spec.id if env.unwrapped.spec is not None else type(env.unwrapped).__name__
            differ = differing_kwargs(self.spec, env) if self.spec is not None else []
            why = (
                f"the env kwargs differ: {'; '.join(differ)}" if differ else "it was trained on another env or wrapper"
            )
            raise ValueError(
                f"{self.source} expects observations of shape {want}, but {name} (as wrapped here) gives {have}: {why}"
            )

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self._norm is not None:
            mean, inv_std, clip = self._norm
            obs = np.clip((obs - mean) * inv_std, -clip, clip)
        return self.model.predict(obs, deterministic=True)[0]


UNSHAPING_KWARGS = ("randomize", *RENDER_KWARGS)
"""Env kwargs that change neither the observation nor the action space (left out of :func:`differing_kwargs`)."""


def differing_kwargs(spec: RunSpec, env: gym.Env) -> list[str]:
    """The env kwargs in which ``env`` differs from the one the run was trained on, one ``name: trained X, here Y``
    each, in name order. The run's are its id's registered kwargs updated by those ``run.json`` records; the env's
    those it was made with (``env.unwrapped.spec.kwargs``). A kwarg one side lacks shows as ``(unset)``; an env
    without a spec, or of another id than the run's, gives ``[]`` (its kwargs are not comparable)."""
    here_spec = getattr(env.unwrapped, "spec", None)
    if here_spec is None or here_spec.id != spec.env:
        return []
    try:
        trained = {**gym.spec(spec.env).kwargs, **spec.env_kwargs}
    except gym.error.Error:  # an id not registered here: only what run.json records
        trained = dict(spec.env_kwargs)
    here = dict(here_spec.kwargs)
    unset = object()
    out = []
    for key in sorted(set(trained) | set(here)):
        a, b = trained.get(key, unset), here.get(key, unset)
        if key in UNSHAPING_KWARGS or _same(a, b):
            continue
        shown = ["(unset)" if v is unset else repr(v) for v in (a, b)]
        out.append(f"{key}: trained {shown[0]}, here {shown[1]}")
    return out


def _same(a: Any, b: Any) -> bool:
    """Equal kwarg values, a list and a tuple of equal items alike (JSON turns tuples into lists)."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 - values that do not compare (arrays): unequal unless identical
        return a is b


TORCH_THREADS_ENV = "FPGYM_TORCH_THREADS"
"""The environment variable that sets torch's threads in a process that acts with a saved policy (default 1:
with torch's default threads, one per core, an evaluation episode of a trained PUMA policy took 17–20 s on 2 cores
against 3 s with one; ``evaluate.py --torch-threads`` and ``learning_table.py --torch-threads`` set it, and the
local worker processes inherit it, Ray tasks get it in their runtime_env: fpgym.eval.scaleout.FORWARDED_ENV)."""


def policy_threads() -> int:
    """Torch's threads for a saved policy: :data:`TORCH_THREADS_ENV`, else 1.

    Raises:
        ValueError: naming the variable, for a value that is not a whole number ≥ 1.
    """
    raw = os.environ.get(TORCH_THREADS_ENV, "1").strip()
    if not raw.isdigit() or int(raw) < 1:
        raise ValueError(f"{TORCH_THREADS_ENV} must be a whole number >= 1, got {raw!r}")
    return int(raw)


def set_policy_threads() -> None:
    """Sets torch's threads in this process to :func:`policy_threads` (before a saved policy acts)."""
    import torch

    threads = policy_threads()
    if torch.get_num_threads() != threads:
        torch.set_num_threads(threads)


def _load_sb3(data: bytes, source: str) -> Any:
    """An SB3 model from a zip's bytes, by SB3's own load — which unpickles: for trusted files only."""
    import stable_baselines3 as sb3

    errors = []
    for name in ("SAC", "TD3", "PPO", "A2C", "DDPG"):
        try:
            return getattr(sb3, name).load(io.BytesIO(data), device="cpu")
        except Exception as exc:  # noqa: BLE001 - try the next algorithm class
            errors.append(f"{name}: {type(exc).__name__}")
    raise RunFileError(f"{source} is not a stable-baselines3 model this version can load ({'; '.join(errors)})")


def load_run(model_path: str, trust: bool = False, allow_version_mismatch: bool | None = None) -> RunPolicy:
    """The policy saved at ``model_path`` (a run's ``model.zip`` or folder; see :func:`pack`, :class:`RunPolicy`,
    whose ``trust`` and ``allow_version_mismatch`` these are)."""
    if os.path.isdir(model_path):
        model_path = os.path.join(model_path, MODEL_FILE)
    return RunPolicy(pack(model_path), model_path, trust, allow_version_mismatch)


def zip_member(path: str, member: str, limit: int = 1 << 30) -> bytes:
    """One member of a zip file, read without unpickling anything (an SB3 zip's ``policy.pth``).

    Raises:
        RunFileError: no zip, no such member, or one larger than ``limit`` bytes.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            info = archive.getinfo(member)
            if info.file_size > limit:
                raise RunFileError(f"{path}: {member} is {info.file_size} bytes, more than {limit}")
            return archive.read(info)
    except KeyError:
        raise RunFileError(f"{path} holds no {member}") from None
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise RunFileError(f"{path} is not a readable zip ({_one_line(exc)})") from None


# --- writing: the lock and the staging folder ----------------------------------------------------------------------


class RunLock:
    """``<out>.lock``: one writer per run folder. The file holds the writer's pid under an exclusive ``flock``,
    which the kernel releases when the writer's process ends however it ends: a second writer is refused while the
    first lives, and a lock file left by a dead process (stale) is simply taken over.

    Args:
        out: the run folder.
    """

    def __init__(self, out: str) -> None:
        self.out = out
        self.path = os.path.abspath(out).rstrip(os.sep) + ".lock"
        self._fd: int | None = None

    def owner(self) -> int | None:
        """The pid written in the lock file (``None``: no lock file, or no pid in it) — held or stale."""
        try:
            with open(self.path, encoding="utf-8") as f:
                return int(f.read().strip())
        except (OSError, ValueError):
            return None

    def holder(self) -> int | None:
        """The pid of a live process holding the lock (``None``: nobody holds it; a stale file is no holder)."""
        import fcntl

        if self._fd is not None:
            return os.getpid()
        try:
            fd = os.open(self.path, os.O_RDONLY)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return self.owner() or -1
        finally:
            os.close(fd)
        return None

    def acquire(self) -> RunLock:
        """Takes the lock.

        Raises:
            RunFileError: another live process holds it, or the lock file cannot be made.
        """
        import fcntl

        try:
            os.makedirs(os.path.dirname(self.path) or ".", exist_ok=True)
            while True:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    raise RunFileError(
                        f"{self.out} is in use by another run (pid {self.owner()}; lock {self.path})"
                    ) from None
                try:  # the file may have been released and removed between open and flock: lock the one in place
                    same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
                except FileNotFoundError:
                    same = False
                if same:
                    break
                os.close(fd)
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        except OSError as exc:
            raise RunFileError(f"{self.out}: cannot take the lock {self.path} ({_one_line(exc)})") from None
        self._fd = fd
        return self

    def release(self) -> None:
        """Gives the lock up (if this object holds it) and removes the lock file."""
        if self._fd is None:
            return
        try:
            os.remove(self.path)
        except FileNotFoundError:
            pass
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def begin_run(out: str, overwrite: bool = False, keep: bool = False) -> str:
    """The staging folder ``<out>.partial`` of a run to be written into ``out`` (created empty; a leftover of an
    interrupted writer is removed, unless ``keep``: then a leftover folder is kept as it is, for a resumed run to
    continue from its checkpoints). Call it holding ``out``'s :class:`RunLock`.

    Raises:
        FileExistsError: ``out`` holds a run and ``overwrite`` is not set.
        RunFileError: ``out`` exists and is neither a run folder nor empty (never replaced).
    """
    out = os.path.abspath(out).rstrip(os.sep)
    if os.path.exists(out):
        if not os.path.isdir(out):
            raise RunFileError(f"{out} is a file, not a run folder")
        if os.path.isfile(os.path.join(out, RUN_FILE)):
            if not overwrite:
                raise FileExistsError(f"{out} holds a run already (pass --overwrite to replace it)")
        elif os.listdir(out):
            raise RunFileError(
                f"{out} exists and is not a run folder (no {RUN_FILE}): only a run is replaced; choose another --out"
            )
    staging = out + ".partial"
    if keep and os.path.isdir(staging) and not os.path.islink(staging):
        return staging
    if os.path.lexists(staging):
        shutil.rmtree(staging) if os.path.isdir(staging) and not os.path.islink(staging) else os.remove(staging)
    os.makedirs(staging)
    return staging


def publish_run(staging: str, out: str) -> None:
    """Moves a complete staging folder into place as ``out``, replacing what was there whole (old checkpoints and
    logs included): ``out`` is never a part of a run."""
    out = os.path.abspath(out).rstrip(os.sep)
    if os.path.exists(out):
        old = out + ".old"
        if os.path.exists(old):
            shutil.rmtree(old)
        os.rename(out, old)
        os.rename(staging, out)
        shutil.rmtree(old)
    else:
        os.rename(staging, out)


__all__ = [
    "ACTIVATIONS",
    "ALGOS",
    "FORMAT",
    "MODEL_FILE",
    "NORM_FILE",
    "RUN_FILE",
    "TRUST_HINT",
    "VECNORM_FILE",
    "TORCH_THREADS_ENV",
    "VOUCHED",
    "WEIGHTS_FILE",
    "RunFileError",
    "RunLock",
    "RunPolicy",
    "RunSpec",
    "begin_run",
    "build_policy",
    "load_run",
    "network_record",
    "norm_bytes",
    "pack",
    "policy_threads",
    "publish_run",
    "read_norm",
    "read_weights",
    "save_run",
    "set_policy_threads",
    "sha256",
    "weights_bytes",
    "zip_member",
]
