"""Deprecated alias of :mod:`fpgym.learn.zoo`, for one release (:mod:`fpgym._aliases`); ``python -m fpgym.zoo``
runs it."""

from fpgym._aliases import alias, run_main

if __name__ == "__main__":
    run_main("fpgym.zoo")
else:
    alias(__name__)
