"""fpgym's optional extras (``pip install "fpgym[viz]"``, ...): which modules each brings, and one check that names
the missing extra in one line before any work starts.

``pip install fpgym`` is enough for the envs and the experts. What needs more says so through :func:`require`:
a script calls it while it reads its arguments (``evaluate.py --plots`` without matplotlib ends there, in one line
and exit status 2, not after its episodes ran), and every lazy import of an optional package calls it first, so
that code calling fpgym gets :class:`MissingExtraError` (an ``ImportError``) naming the extra instead of a raw
``ModuleNotFoundError``. The check looks the modules up (:func:`importlib.util.find_spec`) without importing
them.
"""

from __future__ import annotations

import importlib.util
import sys
from typing import NoReturn

EXTRAS: dict[str, tuple[str, ...]] = {
    "train": ("torch", "stable_baselines3", "tqdm", "rich", "tensorboard"),
    "viz": ("rerun", "matplotlib", "moviepy"),
    "ray": ("ray",),
    "offline": ("minari", "pyarrow"),
    "zoo": ("rl_zoo3", "yaml"),
    "dev": ("pytest", "hypothesis", "rliable"),
    "docs": ("mkdocs", "material", "mkdocstrings"),
    "offline-rl": ("d3rlpy", "h5py", "structlog", "sklearn", "gym"),
}
"""Each extra of ``pyproject.toml`` and the modules it installs (their import names)."""


class MissingExtraError(ImportError):
    """An optional extra is not installed: the message names it and the ``pip install`` that brings it."""


def missing(*modules: str) -> list[str]:
    """The modules among ``modules`` that cannot be imported here (found by name, none imported)."""
    out = []
    for name in modules:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a parent package missing, or a module set to None in sys.modules
            found = False
        if not found:
            out.append(name)
    return out


NO_DEPS = {"offline-rl": '"d3rlpy>=2.8,<3"'}
"""Packages an extra needs that are installed without their dependencies (d3rlpy 2.8 pins gymnasium==1.0.0)."""


def install_hint(extra: str) -> str:
    """``pip install "fpgym[EXTRA]"`` (and the ``--no-deps`` install of :data:`NO_DEPS`' package)."""
    hint = f'pip install "fpgym[{extra}]"'
    return hint + (f" && pip install --no-deps {NO_DEPS[extra]}" if extra in NO_DEPS else "")


def require(extra: str, *modules: str, what: str | None = None) -> None:
    """Checks that ``extra``'s modules (``modules``: those of them this use needs; default: every module of the
    extra) can be imported.

    Args:
        extra: a key of :data:`EXTRAS`.
        modules: the import names needed (each one of the extra's own).
        what: what needs it, as the message's subject (``"--plots"``; default ``"this"``).

    Raises:
        MissingExtraError: one line, e.g. ``--plots needs the viz extra (matplotlib is not installed): pip install
            "fpgym[viz]"``.
        ValueError: an unknown extra, or a module that is not one of its own.
    """
    if extra not in EXTRAS:
        from fpgym.validation import unknown_choice

        raise ValueError(unknown_choice("extra", extra, tuple(EXTRAS)))
    foreign = [m for m in modules if m not in EXTRAS[extra]]
    if foreign:
        raise ValueError(f"the {extra} extra brings {', '.join(EXTRAS[extra])}, not {', '.join(foreign)}")
    absent = missing(*(modules or EXTRAS[extra]))
    if absent:
        verb = "is" if len(absent) == 1 else "are"
        raise MissingExtraError(
            f"{what or 'this'} needs the {extra} extra ({', '.join(absent)} {verb} not "
            f"installed): {install_hint(extra)}"
        )


def require_or_exit(prog: str, extra: str, *modules: str, what: str | None = None) -> None:
    """:func:`require` for a script: a missing extra ends it with ``PROG: error: MESSAGE`` on stderr (one line) and
    exit status 2, as argparse ends a bad argument."""
    try:
        require(extra, *modules, what=what)
    except MissingExtraError as exc:
        exit_with(prog, str(exc))


def exit_with(prog: str, message: str) -> NoReturn:
    """Ends a script: ``PROG: error: MESSAGE`` on stderr in one line, exit status 2."""
    print(f"{prog}: error: {' '.join(str(message).split())}", file=sys.stderr)
    raise SystemExit(2)


__all__ = ["EXTRAS", "MissingExtraError", "exit_with", "install_hint", "missing", "require", "require_or_exit"]
