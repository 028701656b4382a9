"""The tests' fault injection (test-only code), called before every evaluation episode and after every training
checkpoint through the hook :data:`fpgym.eval.job_hook.HOOK_ENV` — in the driver, a pool's workers and Ray's alike.

``monkeypatch.setenv(HOOK_ENV, hook("seed=3:raise"))`` makes the job of seed 3 raise a ``RuntimeError``;
``seed=3:hang`` makes it sleep for an hour; ``seed=3:stop`` freezes its process (SIGSTOP); ``seed=3:kill`` makes its
worker process kill itself (SIGKILL), ``seed=3:kill:MARKER`` only until the file ``MARKER`` exists (the fault
creates it first, so the retry succeeds); ``seed=3:raise-once:MARKER`` raises likewise only once. Several,
separated by ``;``.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

MESSAGE = "injected fault"
"""What an injected exception's message starts with."""


def hook(faults: str) -> str:
    """The value of :data:`fpgym.eval.job_hook.HOOK_ENV` that injects ``faults`` (module docstring)."""
    return f"{Path(__file__).resolve()}:inject:{faults}"


def inject(faults: str, seed: int) -> None:
    """The faults of ``faults`` for the job of ``seed``."""
    for part in faults.split(";"):
        where, _, what = part.strip().partition(":")
        if where != f"seed={seed}":
            continue
        action, _, arg = what.partition(":")
        if action == "raise":
            raise RuntimeError(f"{MESSAGE} in the episode of seed {seed}")
        if action == "hang":
            time.sleep(3600)
        if action == "stop":  # frozen: SIGSTOP to itself
            os.kill(os.getpid(), signal.SIGSTOP)
        if action == "kill" and not arg:
            os.kill(os.getpid(), signal.SIGKILL)
        if action in ("kill", "raise-once") and not os.path.exists(arg):
            with open(arg, "w", encoding="utf-8") as f:
                f.write(str(os.getpid()))
            if action == "raise-once":
                raise RuntimeError(f"{MESSAGE} in the episode of seed {seed}, once")
            os.kill(os.getpid(), signal.SIGKILL)
