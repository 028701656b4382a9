"""A behaviour-cloned policy: an MLP ``obs → action`` in NumPy, saved as one ``.npz`` (what
:func:`fpgym.learn.bc_training.train` returns; docs/demonstrations.md).

The file holds the network's weights as NumPy arrays and the observation and action standardisation
(:meth:`BCPolicy.save`, :meth:`BCPolicy.load`): acting needs neither torch nor Minari, and costs a few
microseconds per step, so a policy runs inside the PUMA's 1 kHz loop. Evaluation loads it from here (the policy
registry's ``.npz`` kind, :mod:`fpgym.policies.registry`) without importing the trainer.

A policy file is data a user may be handed, so nothing in it runs code and nothing half-written is trusted
(docs/demonstrations.md): :meth:`BCPolicy.load` reads it with ``allow_pickle=False`` and refuses, in one line naming
the file, a file that is not a complete archive, an array missing, extra, not float, of a shape inconsistent with
the others, or not finite, and an env id that is not a registered fpgym id (gymnasium would import the module part
of an id ``module:Name-v0``) or kwargs that id does not take; :meth:`BCPolicy.check` then holds it against the env.
:meth:`BCPolicy.save` writes a temporary file beside the target and renames it, so a crash never leaves half a file
under the target's name. :func:`checked_file_env` and :func:`make_file_env` are the same checks for any file that
names an env (the Minari datasets of :mod:`fpgym.learn.demonstrations` use them too).
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import zipfile
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

ACTIVATIONS = ("relu", "tanh")
OBS_CLIP = 10.0
FORMAT = 1
FILE_KWARGS_FIXED = ("robot", "task")
"""Kwargs a file may repeat but not change: they say what the id is."""


def one_line(text: object) -> str:
    """``text`` on one line (runs of whitespace, newlines included, become one space)."""
    return " ".join(str(text).split())


def checked_file_env(env_id: Any, env_kwargs: Any, source: str) -> tuple[str, dict[str, Any]]:
    """The env id and kwargs a file names, checked before anything is imported or built.

    Args:
        env_id: the id the file names; it must be one of :func:`fpgym.registered_ids` (no ``module:Name-v0`` form,
            whose module gymnasium would import).
        env_kwargs: the kwargs the file names (``None``: none); every name must be one the id takes
            (:func:`fpgym.registration.check_kwargs`), and ``robot``/``task``, if there, the id's own.
        source: the file, for the messages.

    Returns:
        ``(env_id, kwargs)``, a copy of the kwargs.

    Raises:
        ValueError: in one line naming ``source`` and what is wrong.
    """
    import fpgym
    from fpgym.registration import check_kwargs

    ids = fpgym.registered_ids()
    if not isinstance(env_id, str) or env_id not in ids:
        raise ValueError(
            f"{source}: names env {one_line(repr(env_id))[:200]}, which is not a registered fpgym id "
            f"(one of {', '.join(ids)}); refused before anything is imported or built"
        )
    if env_kwargs is None:
        env_kwargs = {}
    if not isinstance(env_kwargs, Mapping) or not all(isinstance(k, str) for k in env_kwargs):
        raise ValueError(
            f"{source}: the env kwargs must be a mapping of names to values, got {one_line(repr(env_kwargs))[:200]}"
        )
    kwargs = dict(env_kwargs)
    try:
        check_kwargs(env_id, kwargs)
    except ValueError as exc:
        raise ValueError(f"{source}: {one_line(exc)}") from None
    own = gym.spec(env_id).kwargs
    for key in FILE_KWARGS_FIXED:
        if key in kwargs and kwargs[key] != own.get(key):
            raise ValueError(
                f"{source}: {key}={one_line(repr(kwargs[key]))[:100]} contradicts {env_id}, whose "
                f"{key} is {own.get(key)!r}"
            )
    return env_id, kwargs


def make_file_env(env_id: Any, env_kwargs: Any, source: str) -> gym.Env:
    """``gym.make(env_id, **env_kwargs)`` of an env a file names, after :func:`checked_file_env`; any failure of the
    constructor (a bad kwarg value, which the constructor names) becomes one line naming ``source``.

    Raises:
        ValueError: in one line naming ``source`` and what is wrong.
    """
    env_id, kwargs = checked_file_env(env_id, env_kwargs, source)
    try:
        return gym.make(env_id, **kwargs)
    except Exception as exc:  # any failure of a constructor fed from a file is the file's  # noqa: BLE001
        raise ValueError(
            f"{source}: {env_id} refuses the file's kwargs: {type(exc).__name__}: {one_line(exc)}"
        ) from None


class BCPolicy:
    """An MLP policy ``obs → action`` in NumPy (what :func:`fpgym.learn.bc_training.train` returns).

    Args:
        layers: ``(W, b)`` per layer, ``W`` of shape (inputs, outputs).
        obs_mean, obs_std: the observation standardisation.
        act_mean, act_std: the action standardisation (the network outputs standardised actions).
        low, high: the action space's bounds (actions are clipped to them).
        activation: the hidden layers' activation.
        info: what it was trained on and how (``env_id``, ``env_kwargs``, ``datasets``, ``config``, ``loss``, ...).
        base: ``(start, stop)`` of the observation's slice the network's action is added to, as
            ``base_scale · obs[start:stop] + base_offset`` (``None``: the network gives the whole action): the
            expert's action at the previous step (a signal of the policy observation) or the last command the
            robot accepted, so that the network learns only the step's change (docs/demonstrations.md).
        base_scale, base_offset: the base's affine map (default 1 and 0).
    """

    def __init__(
        self,
        layers: Sequence[tuple[np.ndarray, np.ndarray]],
        obs_mean: np.ndarray,
        obs_std: np.ndarray,
        act_mean: np.ndarray,
        act_std: np.ndarray,
        low: np.ndarray,
        high: np.ndarray,
        activation: str = "relu",
        info: dict[str, Any] | None = None,
        base: tuple[int, int] | None = None,
        base_scale: np.ndarray | None = None,
        base_offset: np.ndarray | None = None,
    ) -> None:
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {ACTIVATIONS}, got {activation!r}")
        self.base = None if base is None else (int(base[0]), int(base[1]))
        self._base = None if base is None else slice(*self.base)
        m = np.asarray(act_mean).shape
        self.base_scale = np.ones(m) if base_scale is None else np.asarray(base_scale, np.float64)
        self.base_offset = np.zeros(m) if base_offset is None else np.asarray(base_offset, np.float64)
        self.layers = [(np.asarray(w, dtype=np.float64), np.asarray(b, dtype=np.float64)) for w, b in layers]
        self.obs_mean, self.obs_inv_std = np.asarray(obs_mean, np.float64), 1.0 / np.asarray(obs_std, np.float64)
        self.act_mean, self.act_std = np.asarray(act_mean, np.float64), np.asarray(act_std, np.float64)
        self.low, self.high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        self.activation = activation
        self.info = dict(info or {})
        self._act: Callable[[np.ndarray], np.ndarray] = (
            (lambda z: np.maximum(z, 0.0)) if activation == "relu" else np.tanh
        )

    @property
    def obs_shape(self) -> tuple[int, ...]:
        """The observation shape it takes."""
        return self.obs_mean.shape

    @property
    def action_shape(self) -> tuple[int, ...]:
        """The action shape it returns."""
        return self.act_mean.shape

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        z = np.clip((np.asarray(obs, dtype=np.float64) - self.obs_mean) * self.obs_inv_std, -OBS_CLIP, OBS_CLIP)
        last = len(self.layers) - 1
        for k, (w, b) in enumerate(self.layers):
            z = z @ w + b
            if k < last:
                z = self._act(z)
        action = self.act_mean + self.act_std * z
        if self._base is not None:
            action = action + self.base_scale * np.asarray(obs, dtype=np.float64)[self._base] + self.base_offset
        action = action.astype(np.float32)
        return np.minimum(np.maximum(action, self.low), self.high)

    def check(self, env: gym.Env) -> None:
        """Refuses (one line, naming both) an env whose observation or action shape is not the policy's, or whose
        action bounds are narrower than the policy's (it would send actions the env refuses)."""
        name = env.unwrapped.spec.id if env.unwrapped.spec is not None else type(env.unwrapped).__name__
        self.check_shapes(tuple(env.observation_space.shape), env.action_space, name)

    def check_shapes(self, obs_shape: tuple[int, ...], action_space: gym.spaces.Box, name: str) -> None:
        """:meth:`check` against an observation shape and an action space (``name``: whose, for the message)."""
        have = (tuple(obs_shape), tuple(action_space.shape))
        if have != (self.obs_shape, self.action_shape):
            raise ValueError(
                f"the BC policy takes observations {self.obs_shape} and returns actions "
                f"{self.action_shape}, but {name} has {have[0]} and {have[1]}: it was trained on "
                "another env"
            )
        space = action_space
        if not (
            np.all(self.low >= np.asarray(space.low, np.float32))
            and np.all(self.high <= np.asarray(space.high, np.float32))
        ):
            raise ValueError(
                f"the BC policy's action bounds [{self.low.min():g}, {self.high.max():g}] exceed "
                f"{name}'s action space: it was trained on another env"
            )

    def save(self, path: str) -> str:
        """Writes the policy to ``path`` (``.npz``; the folder is created) and returns the path.

        The file is written beside ``path`` under a temporary name and renamed onto ``path`` (``os.replace``) once
        complete: a crash leaves the old file or none, never half of one.
        """
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        arrays: dict[str, np.ndarray] = {
            "obs_mean": self.obs_mean,
            "obs_std": 1.0 / self.obs_inv_std,
            "act_mean": self.act_mean,
            "act_std": self.act_std,
            "low": self.low,
            "high": self.high,
        }
        for k, (w, b) in enumerate(self.layers):
            arrays[f"w{k}"], arrays[f"b{k}"] = w, b
        meta = {"format": FORMAT, "layers": len(self.layers), "activation": self.activation, "info": self.info}
        if self.base is not None:
            meta["base"] = list(self.base)
            arrays["base_scale"], arrays["base_offset"] = self.base_scale, self.base_offset
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".partial", dir=folder)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, meta=np.array(json.dumps(meta, default=_json_default)), **arrays)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
        return path

    @classmethod
    def load(cls, path: str) -> BCPolicy:
        """A policy :meth:`save` wrote, checked (module docstring): read with ``allow_pickle=False``, every array
        present, float, finite and of a shape consistent with the others, the metadata a JSON object with a
        registered fpgym env id (or none) and kwargs it takes.

        Raises:
            ValueError: in one line naming ``path`` and what is wrong (also for a missing or truncated file).
        """
        source = os.fspath(path)
        if not os.path.isfile(source):
            raise ValueError(f"{source}: no BC policy file there")
        if not zipfile.is_zipfile(source):  # else np.load would try it as .npy or as a pickle
            raise ValueError(
                f"{source}: not a complete BC policy file (not a whole .npz archive: truncated, or "
                "another kind of file)"
            )
        try:
            with np.load(source, allow_pickle=False) as data:
                names = set(data.files)
                if "meta" not in names:
                    raise ValueError("no 'meta' array: not a BC policy file")
                meta = _decode_meta(data["meta"])
                layers_n = meta["layers"]
                expected = {
                    "meta",
                    *_VECTORS,
                    *(f"{c}{k}" for k in range(layers_n) for c in "wb"),
                    *(_BASE_VECTORS if meta.get("base") is not None else ()),
                }
                if names != expected:
                    missing, extra = sorted(expected - names), sorted(names - expected)
                    parts = ([f"arrays missing: {', '.join(missing)}"] if missing else []) + (
                        [f"unexpected arrays: {', '.join(extra)}"] if extra else []
                    )
                    raise ValueError("; ".join(parts))
                arrays = {name: _float_array(data, name) for name in sorted(expected - {"meta"})}
        except ValueError as exc:
            raise ValueError(f"{source}: {one_line(exc)}") from None
        except Exception as exc:  # a truncated or corrupt archive, whatever zipfile or NumPy raise  # noqa: BLE001
            raise ValueError(
                f"{source}: not a complete BC policy file ({type(exc).__name__}: {one_line(exc)})"
            ) from None
        try:
            _check_shapes(arrays, layers_n)
            base = _checked_base(meta.get("base"), arrays["obs_mean"].size, arrays["act_mean"].size)
            for name in _BASE_VECTORS if base is not None else ():
                if arrays[name].shape != arrays["act_mean"].shape:
                    raise ValueError(
                        f"array {name} has shape {arrays[name].shape}, act_mean {arrays['act_mean'].shape}"
                    )
        except ValueError as exc:
            raise ValueError(f"{source}: {one_line(exc)}") from None
        info = meta["info"]
        if info.get("env_id") is not None or info.get("env_kwargs"):
            checked_file_env(info.get("env_id"), info.get("env_kwargs"), source)
        try:
            observed_by(info)
            residual_of(info)
        except ValueError as exc:
            raise ValueError(f"{source}: {one_line(exc)}") from None
        layers = [(arrays[f"w{k}"], arrays[f"b{k}"]) for k in range(layers_n)]
        return cls(
            layers,
            arrays["obs_mean"],
            arrays["obs_std"],
            arrays["act_mean"],
            arrays["act_std"],
            arrays["low"],
            arrays["high"],
            meta["activation"],
            info,
            base,
            arrays.get("base_scale"),
            arrays.get("base_offset"),
        )


def observed_by(info: Mapping[str, Any]) -> tuple[str, int] | None:
    """What a policy's ``info`` says it acts on: ``None`` for the env's observation (``observation`` absent or
    ``"env"``), else ``(expert, history)`` for the policy observation of that expert (a name of
    :data:`fpgym.policies.registry.EXPERTS`, checked where the expert is built) with that history
    (:class:`fpgym.residual.observation.ExpertObserved`).

    Raises:
        ValueError: another ``observation``, or a ``history`` or ``expert`` that are not one.
    """
    from fpgym.residual.observation import MAX_HISTORY

    mode = info.get("observation", "env")
    if mode == "env":
        return None
    if mode != "policy":
        raise ValueError(f"'observation' must be 'env' or 'policy', got {one_line(repr(mode))[:50]}")
    history, expert = info.get("history"), info.get("expert", "expert")
    if isinstance(history, bool) or not isinstance(history, int) or not 0 <= history <= MAX_HISTORY:
        raise ValueError(f"'history' must be a whole number in 0..{MAX_HISTORY}, got {one_line(repr(history))[:50]}")
    if not isinstance(expert, str):
        raise ValueError(f"'expert' must be an expert's name, got {one_line(repr(expert))[:50]}")
    return expert, history


RESIDUAL_KEYS = ("expert", "space", "scale", "policy_period", "history")
"""The ``info["residual"]`` record of a residual policy file: :class:`fpgym.residual.observation.ExpertCorrected`'s
settings."""


def residual_settings(spec: Any) -> dict[str, Any]:
    """The ``residual`` record (:data:`RESIDUAL_KEYS`) of a saved residual run: its
    :class:`fpgym.policies.saved_run.RunSpec`'s fields of those names."""
    return {k: getattr(spec, k) for k in RESIDUAL_KEYS}


def residual_of(info: Mapping[str, Any]) -> dict[str, Any] | None:
    """What a policy's ``info`` says it corrects: ``None`` for a policy of the whole action (no ``residual``),
    else the ``residual`` record (:data:`RESIDUAL_KEYS`: the expert's name, its residual space, the authority, the
    policy period and the history), checked — the policy then acts through
    :class:`fpgym.residual.observation.ExpertCorrected`, on the policy observation of that expert.

    Raises:
        ValueError: a record that is not one, or that disagrees with ``info``'s ``observation`` / ``expert`` /
            ``history``.
    """
    from fpgym.residual.observation import MAX_HISTORY

    record = info.get("residual")
    if record is None:
        return None
    if not isinstance(record, dict) or sorted(record) != sorted(RESIDUAL_KEYS):
        raise ValueError(f"'residual' must be a record of {list(RESIDUAL_KEYS)}, got {one_line(repr(record))[:80]}")
    expert, space, scale, period, history = (record[k] for k in RESIDUAL_KEYS)
    if not isinstance(expert, str) or not (space is None or isinstance(space, str)):
        raise ValueError(f"'residual' names its expert and space by name, got {expert!r}, {space!r}")
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 <= scale < float("inf"):
        raise ValueError(f"'residual' scale must be a finite number >= 0, got {one_line(repr(scale))[:50]}")
    for name, value, top in (("policy_period", period, 10_000), ("history", history, MAX_HISTORY)):
        if (
            isinstance(value, bool)
            or not isinstance(value, int)
            or not (name == "history" or value >= 1)
            or not 0 <= value <= top
        ):
            raise ValueError(
                f"'residual' {name} must be a whole number in {int(name != 'history')}..{top}, got "
                f"{one_line(repr(value))[:50]}"
            )
    if observed_by(info) != (expert, history):
        raise ValueError(
            "a residual policy acts on its expert's policy observation: 'observation' must be 'policy' "
            "with the residual's expert and history"
        )
    return dict(record)


_VECTORS = ("obs_mean", "obs_std", "act_mean", "act_std", "low", "high")
"""The 1-D arrays of a policy file beside the layers' ``w<k>``, ``b<k>``."""
_BASE_VECTORS = ("base_scale", "base_offset")
"""The base's affine map, in a file with a ``base``."""


def _decode_meta(array: np.ndarray) -> dict[str, Any]:
    """The metadata of a policy file: a 0-d string array holding a JSON object of the format :data:`FORMAT`."""
    if array.shape != () or array.dtype.kind not in "US":
        raise ValueError(f"'meta' must be one string, got an array {array.dtype} of shape {array.shape}")
    text = array.item()
    text = text.decode("utf-8") if isinstance(text, bytes) else text
    meta = json.loads(text)
    if not isinstance(meta, dict):
        raise ValueError("'meta' is not a JSON object")
    if meta.get("format") != FORMAT:
        raise ValueError(f"not a BC policy of format {FORMAT} (format {one_line(repr(meta.get('format')))[:50]})")
    layers = meta.get("layers")
    if isinstance(layers, bool) or not isinstance(layers, int) or not 1 <= layers <= 64:
        raise ValueError(f"'layers' must be a whole number in 1..64, got {one_line(repr(layers))[:50]}")
    if meta.get("activation") not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {ACTIVATIONS}, got {one_line(repr(meta.get('activation')))[:50]}")
    info = meta.get("info", {})
    if not isinstance(info, dict):
        raise ValueError("'info' is not a JSON object")
    meta["info"] = info
    return meta


def _checked_base(base: Any, n_obs: int, n_act: int) -> tuple[int, int] | None:
    """A file's ``base``: absent, or ``[start, stop]`` of an observation slice of the action's size."""
    if base is None:
        return None
    ok = isinstance(base, list) and len(base) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in base)
    if not ok or not 0 <= base[0] < base[1] <= n_obs or base[1] - base[0] != n_act:
        raise ValueError(
            f"'base' must be [start, stop] of an observation slice of the action's size {n_act} within "
            f"the observation's {n_obs}, got {one_line(repr(base))[:50]}"
        )
    return base[0], base[1]


def _float_array(data: Any, name: str) -> np.ndarray:
    """The array ``name`` of an open ``.npz``, float (16, 32 or 64 bits) and finite."""
    array = data[name]
    if array.dtype.kind != "f":
        raise ValueError(f"array {name} must be float, got {array.dtype}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"array {name} holds values that are not finite (NaN or inf)")
    return np.asarray(array, dtype=np.float64)


def _check_shapes(arrays: dict[str, np.ndarray], layers: int) -> None:
    """Refuses arrays whose shapes do not make one MLP ``obs (n,) → action (m,)`` with positive scales."""
    for name in _VECTORS:
        if arrays[name].ndim != 1 or arrays[name].size == 0:
            raise ValueError(f"array {name} must be a non-empty vector, got shape {arrays[name].shape}")
    n, m = arrays["obs_mean"].shape[0], arrays["act_mean"].shape[0]
    for name, size in (("obs_std", n), ("act_std", m), ("low", m), ("high", m)):
        if arrays[name].shape != (size,):
            raise ValueError(
                f"array {name} has shape {arrays[name].shape}, {'obs' if size == n else 'act'}_mean ({size},)"
            )
    if not np.all(arrays["obs_std"] > 0) or not np.all(arrays["act_std"] > 0):
        raise ValueError("obs_std and act_std must be > 0")
    if not np.all(arrays["low"] <= arrays["high"]):
        raise ValueError("low must be <= high")
    inputs = n
    for k in range(layers):
        w, b = arrays[f"w{k}"], arrays[f"b{k}"]
        outputs = m if k == layers - 1 else (w.shape[1] if w.ndim == 2 else -1)
        if w.shape != (inputs, outputs) or outputs < 1:
            raise ValueError(
                f"array w{k} has shape {w.shape}, expected ({inputs}, {outputs if outputs > 0 else 'n'})"
                f"{' (the action size)' if k == layers - 1 else ''}"
            )
        if b.shape != (outputs,):
            raise ValueError(f"array b{k} has shape {b.shape}, expected ({outputs},)")
        inputs = outputs


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    if isinstance(value, (tuple, set)):
        return list(value)
    return str(value)


__all__ = [
    "ACTIVATIONS",
    "FORMAT",
    "OBS_CLIP",
    "BCPolicy",
    "checked_file_env",
    "make_file_env",
    "observed_by",
    "one_line",
    "residual_of",
    "residual_settings",
    "RESIDUAL_KEYS",
]
