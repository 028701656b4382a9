"""Deprecated alias of :mod:`fpgym.tools.speed`, for one release (:mod:`fpgym._aliases`); ``python -m fpgym.bench``
runs it."""

from fpgym._aliases import alias, run_main

if __name__ == "__main__":
    run_main("fpgym.bench")
else:
    alias(__name__)
