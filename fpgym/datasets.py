"""Deprecated alias of :mod:`fpgym.learn.demonstrations`, for one release (:mod:`fpgym._aliases`)."""

from fpgym._aliases import alias

alias(__name__)
