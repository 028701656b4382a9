"""Deprecated alias of :mod:`fpgym.eval.scaleout`, for one release (:mod:`fpgym._aliases`)."""

from fpgym._aliases import alias

alias(__name__)
