"""A hook every evaluation episode and training checkpoint calls, for the tests' fault injection.

``FPGYM_JOB_HOOK="PATH:FUNCTION:ARGUMENT"`` names a Python file, a function in it and an argument. The driver reads
the variable once (:func:`read_hook`) and ships its value with every job, so that it reaches workers that started
before it was set (a pool's, a Ray cluster's); each job calls ``FUNCTION(ARGUMENT, seed)`` before its episode, each
training run after each checkpoint (:func:`call_hook`). The faults themselves — raise, hang, freeze, kill — are test
code (``tests/faults.py``); unset (the default), nothing is loaded and nothing is called.

The variable is the operator's, as ``PYTHONSTARTUP`` is: a run's or a dataset's file can never set it.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable
from functools import lru_cache
from typing import Any

HOOK_ENV = "FPGYM_JOB_HOOK"
"""The environment variable naming the hook (module docstring)."""


def read_hook() -> str | None:
    """The hook of this process's environment (``None``: none)."""
    return os.environ.get(HOOK_ENV) or None


@lru_cache(maxsize=4)
def _function(path: str, name: str) -> Callable[[str, int], Any]:
    spec = importlib.util.spec_from_file_location(f"fpgym_job_hook_{abs(hash(path))}", path)
    if spec is None or spec.loader is None:
        raise RuntimeError(f"{HOOK_ENV}: cannot load {path!r}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return getattr(module, name)


def call_hook(hook: str | None, seed: int) -> None:
    """Calls the hook (``"PATH:FUNCTION:ARGUMENT"``, as :func:`read_hook` gave it) for the job of ``seed``;
    nothing without one.

    Raises:
        RuntimeError: a hook that is not ``PATH:FUNCTION:ARGUMENT`` or whose file cannot be loaded; what the hook
            raises.
    """
    if not hook:
        return
    path, sep, rest = hook.partition(":")
    name, sep2, argument = rest.partition(":")
    if not (sep and sep2 and path and name):
        raise RuntimeError(f"{HOOK_ENV} must be PATH:FUNCTION:ARGUMENT, got {hook[:80]!r}")
    _function(path, name)(argument, seed)
