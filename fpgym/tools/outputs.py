"""Where the scripts write, and how they say so: every file a script writes is named on a line ``wrote PATH``,
its folder made first; a script's default outputs go under ``results/`` (:data:`RESULTS`), which git ignores."""

from __future__ import annotations

import os

RESULTS = "results"
"""The folder (relative to the current one) a script writes into when not told where; ``/results/`` in
``.gitignore``."""


def prepare(path: str) -> str:
    """Makes the folder ``path`` is to be written in (if it names one) and returns ``path``."""
    folder = os.path.dirname(path)
    if folder:
        os.makedirs(folder, exist_ok=True)
    return path


def wrote(path: str) -> str:
    """Names a file just written on a line of its own, ``wrote PATH`` (stdout), and returns ``path``."""
    print(f"wrote {path}", flush=True)
    return path


__all__ = ["RESULTS", "prepare", "wrote"]
