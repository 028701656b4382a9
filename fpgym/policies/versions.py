"""What a saved policy or a data set records of the env it was made in, and the check that the env here is that one.

A run's ``run.json`` (:func:`fpgym.policies.saved_run.save_run`) and a dataset's ``fpgym`` metadata
(:func:`fpgym.learn.demonstrations.collect`) carry :func:`version_record`: the id (``env_id``), its version (the
``N`` of ``-vN``: ``env_version``), fpgym's version (``fpgym_version``) and every kwarg the env was built with
(``env_kwargs_resolved``: :func:`fpgym.env.resolved_kwargs`, the spec file's defaults merged with the
given kwargs). An id's version is bumped on any change to its dynamics, reward, observation or success rule
(docs/versioning.md; ``tests/tools/test_version_pins.py`` holds the expert's scorecard of every id to it).

:func:`check_record` compares a record with this installation before a saved policy acts, and refuses in one line
(:class:`VersionMismatchError`) a record

* of no version (written before fpgym recorded them),
* of another version of its id than the one registered here,
* whose kwargs resolve here to other values than it recorded (a spec file's default changed), or take a kwarg
  the id no longer takes;

or, allowed (``allow_version_mismatch=True``, ``evaluate.py --allow-version-mismatch``, or
:data:`ALLOW_ENV` ``=1`` in the environment, which worker processes inherit), warns loudly
(:class:`VersionMismatchWarning`) and lets it act in the id's current version. The drawing kwargs
(:data:`fpgym.registration.RENDER_KWARGS`) are not compared; a kwarg this version added and the record lacks is
not a difference (a new kwarg's default keeps the id's behaviour, or the id's version is bumped). fpgym's own
version is recorded and named in the messages, but a difference in it alone is no refusal: the id's version is
the contract.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from typing import Any

from fpgym.registration import RENDER_KWARGS, current_id, env_version, known_kwargs, plain

VERSION_KEYS = ("env_id", "env_version", "fpgym_version", "env_kwargs_resolved")
"""The keys :func:`version_record` adds to a record."""
ALLOW_ENV = "FPGYM_ALLOW_VERSION_MISMATCH"
"""The environment variable that allows a mismatch when the caller does not say (``1``; set by ``evaluate.py
--allow-version-mismatch``, inherited by its local workers; on a Ray cluster set it in the workers' environment)."""
ALLOW_HINT = f"evaluate.py --allow-version-mismatch (or {ALLOW_ENV}=1) evaluates it anyway, with a warning"
SHOWN = 3
"""How many differing kwargs a message names (then "and N more")."""


class VersionMismatchError(ValueError):
    """A saved policy or data set made in another env version or kwargs than this installation has (one line)."""


class VersionMismatchWarning(UserWarning):
    """A saved policy acting in another env version or kwargs than it was made in, allowed by the caller."""


def fpgym_version() -> str:
    """The installed fpgym's version (``fpgym.__version__``)."""
    import fpgym

    return str(fpgym.__version__)


def version_record(env_id: str, kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The versions and resolved kwargs of ``gym.make(env_id, **kwargs)`` here (:data:`VERSION_KEYS`).

    Raises:
        ValueError: an unknown id, or a kwarg it does not take.
    """
    from fpgym.env import resolved_kwargs  # MuJoCo is imported only when a record is made or checked

    return {
        "env_id": env_id,
        "env_version": env_version(env_id),
        "fpgym_version": fpgym_version(),
        "env_kwargs_resolved": resolved_kwargs(env_id, dict(kwargs or {})),
    }


def allowed(allow: bool | None) -> bool:
    """``allow``, or when it is ``None`` whether :data:`ALLOW_ENV` is set to ``1`` (``true``, ``yes``)."""
    if allow is not None:
        return bool(allow)
    return os.environ.get(ALLOW_ENV, "").strip().lower() in ("1", "true", "yes")


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _differences(recorded: Mapping[str, Any], now: Mapping[str, Any]) -> list[str]:
    out = []
    for key, value in recorded.items():
        if key in RENDER_KWARGS:
            continue
        if key not in now:
            out.append(f"{key}={_shown(value)} (a kwarg it no longer takes)")
        elif plain(value) != now[key]:
            out.append(f"{key}={_shown(value)}, here {_shown(now[key])}")
    return out


def mismatch(record: Mapping[str, Any], env_id: str, kwargs: Mapping[str, Any], source: str) -> str | None:
    """What differs between a record and this installation, in one line naming ``source`` (``None``: nothing).

    Args:
        record: the saved record (a ``run.json``, a dataset's ``fpgym`` record).
        env_id: the id it names; kwargs: the kwargs it was made with (as given, before resolution).
        source: the record's file, for the message.

    Raises:
        VersionMismatchError: a record no version of whose id is registered here, or whose version keys are
            malformed (no flag allows either).
    """
    made = f"fpgym {record.get('fpgym_version', 'of unknown version')}"
    here = f"fpgym {fpgym_version()}"
    current = current_id(env_id)
    if current is None:
        raise VersionMismatchError(f"{source}: trained on {env_id} ({made}), of which {here} registers no version")
    if "env_version" not in record:
        return (
            f"{source}: trained on {env_id} by an fpgym that recorded no env version (before fpgym recorded them): "
            f"its env's dynamics are unknown; {ALLOW_HINT}"
        )
    version, resolved = record.get("env_version"), record.get("env_kwargs_resolved")
    if (
        not isinstance(version, int)
        or isinstance(version, bool)
        or version != env_version(env_id)
        or record.get("env_id", env_id) != env_id
        or not isinstance(resolved, dict)
    ):
        raise VersionMismatchError(
            f"{source}: its env_id, env_version and env_kwargs_resolved do not describe "
            f"{env_id} (a version record fpgym did not write)"
        )
    if current != env_id:
        return f"{source}: trained on {env_id} ({made}) but evaluating {current} ({here}); {ALLOW_HINT}"
    from fpgym.env import resolved_kwargs

    taken = set(known_kwargs(env_id))  # a kwarg given then that the id no longer takes: named below
    now = resolved_kwargs(env_id, {k: v for k, v in kwargs.items() if k in taken})
    differ = _differences(resolved, now)
    if not differ:
        return None
    more = f" and {len(differ) - SHOWN} more" if len(differ) > SHOWN else ""
    return (
        f"{source}: trained on {env_id} ({made}) with other resolved kwargs than {env_id} here ({here}): "
        f"{'; '.join(differ[:SHOWN])}{more}; {ALLOW_HINT}"
    )


def check_record(
    record: Mapping[str, Any], env_id: str, kwargs: Mapping[str, Any], source: str, allow: bool | None = None
) -> str:
    """The id a saved policy of ``record`` acts in: ``env_id`` when the record matches this installation
    (:func:`mismatch`); on a mismatch, a refusal or — allowed — a :class:`VersionMismatchWarning` and the id's
    current version.

    Args:
        record, env_id, kwargs, source: as for :func:`mismatch`.
        allow: evaluate despite a mismatch (``None``: :data:`ALLOW_ENV` decides, :func:`allowed`).

    Raises:
        VersionMismatchError: a mismatch not allowed, or one no flag allows (:func:`mismatch`).
    """
    text = mismatch(record, env_id, kwargs, source)
    if text is None:
        return env_id
    if not allowed(allow):
        raise VersionMismatchError(text)
    text = text.split(f"; {ALLOW_HINT}")[0]
    warnings.warn(f"VERSION MISMATCH, evaluated anyway: {text}", VersionMismatchWarning, stacklevel=2)
    return str(current_id(env_id))


__all__ = [
    "ALLOW_ENV",
    "ALLOW_HINT",
    "VERSION_KEYS",
    "VersionMismatchError",
    "VersionMismatchWarning",
    "allowed",
    "check_record",
    "fpgym_version",
    "mismatch",
    "version_record",
]
