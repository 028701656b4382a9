"""Checks of constructor arguments shared by every fpgym env: a bad kwarg is a ``ValueError`` that names it.

Every check returns the value converted to the type the env uses (``float``, ``int``, a tuple of floats), so a
constructor reads ``force_n = positive("force_n", force_n)`` and never sees a string, a NaN or a list of the
wrong length.
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Callable, Iterable, Sequence
from numbers import Integral, Real
from typing import Any

import numpy as np


class UnknownKwargError(TypeError, ValueError):
    """A kwarg nothing takes: a ``TypeError``, as Python raises for an unexpected keyword argument, and a
    ``ValueError``, as fpgym raises for every bad kwarg value (either ``except`` catches it).

    ``gymnasium.make`` re-raises a ``TypeError`` of the env's constructor as a new one of its type, its message
    followed by ``was raised from the environment creator for ID with kwargs ({...})`` — every kwarg of the id, a
    screenful. This error keeps its own message alone: the id is in the message already, and the kwarg that is
    wrong, the closest known one and every known one with it."""

    CREATOR_NOTE = " was raised from the environment creator for "
    """Where gymnasium's addition to the message begins."""

    def __init__(self, message: object = "", *args: object) -> None:
        text = str(message)
        super().__init__(text.split(self.CREATOR_NOTE)[0], *args)


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """`` (did you mean 'force_n'?)`` for the choice closest to a misspelt ``name``
    (:func:`difflib.get_close_matches`), or ``""`` when none is close."""
    close = difflib.get_close_matches(str(name), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def unknown_names(names: Iterable[str], choices: Iterable[str]) -> str:
    """The unknown ``names``, each quoted with its :func:`did_you_mean`: ``'forse_n' (did you mean 'force_n'?)``."""
    options = list(choices)
    return ", ".join(f"{n!r}{did_you_mean(n, options)}" for n in names)


def choice_arg(what: str, choices: Sequence[str]) -> Callable[[str], str]:
    """An ``argparse`` ``type`` that takes one of ``choices`` and refuses anything else with :func:`unknown_choice`'s
    line (argparse's own ``choices`` names no close match)."""
    import argparse

    def parse(text: str) -> str:
        if text not in choices:
            raise argparse.ArgumentTypeError(unknown_choice(what, text, choices))
        return text

    parse.__name__ = what  # argparse names the type in its messages
    return parse


def unknown_choice(what: str, name: str, choices: Sequence[str], more: str = "") -> str:
    """The one line refusing an unknown name: ``unknown WHAT 'NAME' (did you mean 'X'?); choose one of A, B, C``
    (``more`` appended to the choices, e.g. ``" or all"``)."""
    return f"unknown {what} {unknown_names([name], choices)}; choose one of {', '.join(map(str, choices))}{more}"


MIN_TIMESTEP_S = 1e-6
"""The shortest physics step accepted [s]: MuJoCo integrates below it too, but a 1 ms control period would then cost
more than 1 000 physics steps."""
MAX_CONTROL_DT_S = 0.1
"""The longest control period accepted [s] (10 Hz; the IRB140's serial link runs at 33 Hz)."""


MAX_LENGTH_M = 10.0
"""The largest length or coordinate a task kwarg may take [m]: nothing in a robot cell is longer (both arms reach
under 1 m)."""


MIN_LENGTH_M = 1e-6
"""The smallest length a task kwarg may take [m] (one micrometre: plans and rewards divide by lengths)."""


def length(name: str, value: Any, zero: bool = False) -> float:
    """A length in [:data:`MIN_LENGTH_M`, :data:`MAX_LENGTH_M`] (with ``zero``: [0, :data:`MAX_LENGTH_M`]) [m].

    Raises:
        ValueError: naming ``name`` and the allowed range.
    """
    return at_most(name, value, MAX_LENGTH_M, zero=True, low=0.0 if zero else MIN_LENGTH_M)


def point(name: str, value: Any, size: int = 2) -> tuple[float, ...]:
    """A position of ``size`` coordinates, each within ±:data:`MAX_LENGTH_M` [m].

    Raises:
        ValueError: naming ``name``.
    """
    xs = vector(name, value, size)
    if any(abs(x) > MAX_LENGTH_M for x in xs):
        raise ValueError(f"{name} must lie within ±{MAX_LENGTH_M:g} m, got {_shown(value)}")
    return xs


def plain_numbers(value: Any) -> Any:
    """``value`` with NumPy numbers as Python numbers and NumPy arrays as (nested) lists, inside lists, tuples and
    dicts too; anything else as it is. Every kwarg goes through it once, first (:class:`fpgym.env.ContactEnv`), so
    an array of the documented shape is taken as the list it holds and the checks below see only Python values."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list):
        return [plain_numbers(v) for v in value]
    if isinstance(value, tuple):
        return tuple(plain_numbers(v) for v in value)
    if isinstance(value, dict):
        return {k: plain_numbers(v) for k, v in value.items()}
    return value


def _shown(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (a 10**100 or a long list stays one short line)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 3]}..."


def number(name: str, value: Any) -> float:
    """A finite real number (``bool`` and strings are refused; an integer too large for a float is refused).

    Raises:
        ValueError: naming ``name``, the value and its type.
    """
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f"{name} must be a number, got {_shown(value)} ({type(value).__name__})")
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(
            f"{name} must be a finite number, got an integer of {len(str(abs(int(value))))} digits "
            f"(beyond a float's ±1.8e308)"
        ) from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {_shown(value)}")
    return out


def positive(name: str, value: Any) -> float:
    """A finite number > 0."""
    out = number(name, value)
    if out <= 0.0:
        raise ValueError(f"{name} must be > 0, got {_shown(value)}")
    return out


def non_negative(name: str, value: Any) -> float:
    """A finite number ≥ 0."""
    out = number(name, value)
    if out < 0.0:
        raise ValueError(f"{name} must be >= 0, got {_shown(value)}")
    return out


def at_most(name: str, value: Any, high: float, zero: bool = False, low: float = 0.0) -> float:
    """A number in (``low``, ``high``] (with ``zero``: [``low``, ``high``]).

    Raises:
        ValueError: naming ``name`` and the allowed range.
    """
    x = number(name, value)
    if x > high or x < low or (x == low and not zero):
        raise ValueError(f"{name} must be in {'[' if zero else '('}{low:g}, {high:g}], got {_shown(value)}")
    return x


def fraction(name: str, value: Any, low: float = 0.0, high: float = 1.0) -> float:
    """A finite number in the closed interval [low, high]."""
    out = number(name, value)
    if not low <= out <= high:
        raise ValueError(f"{name} must be in [{low:g}, {high:g}], got {_shown(value)}")
    return out


def integer(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """A whole number (``bool`` refused) in [low, high]."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ValueError(f"{name} must be a whole number, got {_shown(value)} ({type(value).__name__})")
    out = int(value)
    if (low is not None and out < low) or (high is not None and out > high):
        raise ValueError(f"{name} must be in [{low}, {high}], got {_shown(value)}")
    return out


def vector(name: str, value: Any, size: int) -> tuple[float, ...]:
    """A sequence of ``size`` finite numbers."""
    if isinstance(value, (str, bytes, dict)) or not isinstance(value, Sequence) and not hasattr(value, "__len__"):
        raise ValueError(f"{name} must be a sequence of {size} numbers, got {_shown(value)} ({type(value).__name__})")
    items = list(plain_numbers(value))
    if len(items) != size:
        raise ValueError(f"{name} must have {size} values, got {len(items)}: {_shown(value)}")
    return tuple(number(f"{name}[{k}]", x) for k, x in enumerate(items))


def interval(name: str, value: Any, low: float = 0.0, whole: bool = False, high: float = math.inf) -> tuple[Any, Any]:
    """A ``(min, max)`` pair with ``low ≤ min ≤ max ≤ high`` (whole numbers with ``whole``)."""
    pair = vector(name, value, 2)
    if whole:
        ints = tuple(integer(f"{name}[{k}]", v) for k, v in enumerate(value))
        pair = ints  # type: ignore[assignment]
    if pair[0] < low or pair[1] < pair[0] or pair[1] > high:
        bound = f" <= {high:g}" if math.isfinite(high) else ""
        raise ValueError(f"{name} must be (min, max) with {low:g} <= min <= max{bound}, got {_shown(value)}")
    return pair


def choice(name: str, value: Any, options: Sequence[str]) -> str:
    """One of the named options."""
    if value not in options:
        raise ValueError(f"unknown {name} {value!r}{did_you_mean(str(value), options)}; choose one of {tuple(options)}")
    return str(value)


def flag(name: str, value: Any) -> bool:
    """A boolean (``0``/``1`` accepted, strings refused)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, Integral) and value in (0, 1):
        return bool(value)
    raise ValueError(f"{name} must be True or False, got {_shown(value)}")


def scene_name(value: Any) -> Any:
    """The ``scene`` kwarg: a string (``""`` for the task's scene, or a file name in ``envs/scenes``) or a path object
    (your own template; :func:`fpgym.resources.scene_template` reads either).

    Raises:
        ValueError: naming ``scene``, for anything else.
    """
    if isinstance(value, (str, os.PathLike)):
        return value
    raise ValueError(f"scene must be a name in envs/scenes or a pathlib.Path, got {_shown(value)}")


def substeps(timestep: float, control_dt: float) -> int:
    """The physics steps per control period, checked: ``timestep`` ≥ :data:`MIN_TIMESTEP_S`, ``control_dt`` ≤
    :data:`MAX_CONTROL_DT_S` and a positive multiple of ``timestep``.

    Raises:
        ValueError: naming the kwarg (both, when the one is not a multiple of the other).
    """
    timestep, control_dt = positive("timestep", timestep), at_most("control_dt", control_dt, MAX_CONTROL_DT_S)
    if timestep < MIN_TIMESTEP_S:
        raise ValueError(f"timestep must be >= {MIN_TIMESTEP_S:g} s, got {timestep!r}")
    ratio = control_dt / timestep
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ValueError(f"control_dt ({control_dt}) must be a positive multiple of timestep ({timestep})")
    return int(round(ratio))


def check_action(action: Any, size: int) -> np.ndarray:
    """The action as float64 after the checks of every fpgym env.

    Raises:
        ValueError: for a wrong shape or a non-finite value.
    """
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"action must be {size} numbers, got {action!r}") from exc
    if a.shape != (size,):
        raise ValueError(f"action must have shape ({size},), got {a.shape}")
    # a sum is finite only if every term is (inf and nan propagate); only an overflowing sum needs a closer look
    if not math.isfinite(sum(a.tolist())) and not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {a}")
    return a


def solver_params(name: str, value: Any, size: int) -> tuple[float, ...]:
    """A MuJoCo ``solref``/``solimp``-like tuple: ``size`` finite numbers."""
    return vector(name, value, size)


MAX_TIMECONST_S = 1.0
"""The longest contact time constant (``solref``, ``solreffriction``) accepted [s]: 500× the shipped normal one; a
contact that slow no longer holds the tool up."""
MAX_DAMPRATIO = 100.0
"""The largest contact damping ratio accepted [-] (the shipped ones are 1)."""


def solver_ref(name: str, value: Any) -> tuple[float, float]:
    """A contact's ``(time constant [s], damping ratio)``: in (0, :data:`MAX_TIMECONST_S`] × (0, :data:`MAX_DAMPRATIO`]
    (MuJoCo's standard, positive form).

    Raises:
        ValueError: naming ``name`` and what it accepts.
    """
    timeconst, ratio = vector(name, value, 2)
    if not (0.0 < timeconst <= MAX_TIMECONST_S and 0.0 < ratio <= MAX_DAMPRATIO):
        raise ValueError(
            f"{name} must be (time constant in (0, {MAX_TIMECONST_S:g}] s, damping ratio in "
            f"(0, {MAX_DAMPRATIO:g}]), got {_shown(value)}"
        )
    return timeconst, ratio


def solver_imp(name: str, value: Any) -> tuple[float, float, float]:
    """A contact's impedance ``(dmin, dmax, width [m])``: dmin and dmax in (0, 1), width in (0, :data:`MAX_LENGTH_M`].

    Raises:
        ValueError: naming ``name`` and what it accepts.
    """
    dmin, dmax, width = vector(name, value, 3)
    if not (0.0 < dmin < 1.0 and 0.0 < dmax < 1.0 and 0.0 < width <= MAX_LENGTH_M):
        raise ValueError(
            f"{name} must be (dmin in (0, 1), dmax in (0, 1), width in (0, {MAX_LENGTH_M:g}] m), got {_shown(value)}"
        )
    return dmin, dmax, width


def parse_kwargs(items: Sequence[str]) -> dict[str, Any]:
    """Env kwargs from command-line ``KEY=VALUE`` items (``--set``): each value read as a Python literal
    (``True``, ``50``, ``[0.1, 0.2]``), else kept as a string (``path=circle``).

    Raises:
        ValueError: an item without ``=`` or with an empty key.
    """
    import ast

    kwargs: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set takes KEY=VALUE items, got {item!r}")
        try:
            kwargs[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            kwargs[key] = value
    return kwargs
