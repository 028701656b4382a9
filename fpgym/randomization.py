"""Domain randomisation levels shared by the envs: ``randomize="none" | "train" | "test"``.

Each parameter has a training range and test ranges disjoint from it (so that a policy is evaluated on
conditions it was not trained on); every draw comes from the env's seeded ``np_random``. The plant tables below
are **scale factors or offsets around the env's kwargs** (``friction=0.3`` with ``randomize="test"`` draws a
friction around 0.3, never around the spec's default): the robot interface multiplies the compiled model's
values by them, and never touches the controller's model (a mismatch between the two is what residual learning
is for). Where the workpiece really is (its height, a hole's pose) is the task's draw (:mod:`fpgym.tasks`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

LEVELS = ("none", "train", "test")


@dataclass(frozen=True)
class Range:
    """Uniform draws: one training interval and one or more test intervals, disjoint from it.

    Attributes:
        train: (low, high) of the training level.
        test: intervals of the test level (drawn with probability proportional to their widths).
        nominal: the value at level ``"none"``.
    """

    train: tuple[float, float]
    test: tuple[tuple[float, float], ...]
    nominal: float

    def __post_init__(self) -> None:
        lo, hi = self.train
        for a, b in self.test:
            if not (b <= lo or a >= hi):
                raise ValueError(f"test interval {(a, b)} overlaps the training interval {self.train}")

    def draw(self, level: str, rng: np.random.Generator) -> float:
        """A value for the level."""
        if level == "none":
            return self.nominal
        if level == "train":
            return float(rng.uniform(*self.train))
        widths = np.array([b - a for a, b in self.test])
        a, b = self.test[int(rng.choice(len(self.test), p=widths / widths.sum()))]
        return float(rng.uniform(a, b))


@dataclass(frozen=True)
class Uniform:
    """Uniform draws in ``(low, high)`` at every level (``"none"`` included): something the task always draws,
    e.g. the unknown height of the IRB140's workpiece."""

    low: float
    high: float

    def draw(self, level: str, rng: np.random.Generator) -> float:
        """A value (the level does not matter)."""
        return float(rng.uniform(self.low, self.high)) if self.high > self.low else float(self.low)


def tilt_range(train_max_deg: float, test_max_deg: float) -> Range | Uniform:
    """The draw of an unknown workpiece tilt [rad] from its largest magnitudes per level [deg]: ``train`` uniform in
    ±``train_max_deg``, ``test`` in ``train_max_deg``–``test_max_deg`` with either sign (disjoint from train),
    ``none`` level; both 0: no tilt (nothing drawn)."""
    a, b = math.radians(train_max_deg), math.radians(test_max_deg)
    if not 0.0 <= a < b and not a == b == 0.0:
        raise ValueError(f"a tilt range needs 0 <= train max < test max [deg], got ({train_max_deg}, {test_max_deg})")
    if b == 0.0:
        return Uniform(0.0, 0.0)
    return Range((-a, a), ((-b, -a), (a, b)), 0.0)


def parse_draw(name: str, value: Any, nominal: float = 0.0, positive: bool = False) -> Range | Uniform:
    """A draw written as a kwarg or in a spec file — the one parser of them: a pair ``(low, high)`` is drawn
    uniformly at every level (``"none"`` included, :class:`Uniform`); a table ``{"train": (low, high), "test":
    (low, high) or [(low, high), ...]}`` is drawn at those levels, the test intervals disjoint from the training
    one, and is ``nominal`` at ``"none"`` (:class:`Range`).

    Args:
        name: what a message names (the kwarg, or the file's entry).
        value: the pair or the table.
        nominal: the value at ``"none"`` of a table.
        positive: every bound must be > 0 (a radius, a factor).

    Raises:
        ValueError: naming ``name``, for another shape, bad numbers or overlapping intervals.
    """
    from fpgym.validation import vector

    def pair(label: str, item: Any) -> tuple[float, float]:
        low, high = vector(label, item, 2)
        if positive and not 0.0 < low <= high:
            raise ValueError(f"{label} must be (low, high) with 0 < low <= high, got {item!r}")
        if high < low:
            raise ValueError(f"{label} must be (low, high) with low <= high, got {item!r}")
        return low, high

    if isinstance(value, dict):
        if set(value) != {"train", "test"}:
            raise ValueError(f"{name} as a table needs exactly the keys 'train' and 'test', got {sorted(value)}")
        train, test = pair(f"{name}['train']", value["train"]), value["test"]
        nested = isinstance(test, (list, tuple)) and bool(test) and isinstance(test[0], (list, tuple))
        tests = (
            tuple(pair(f"{name}['test'][{k}]", t) for k, t in enumerate(test))
            if nested
            else (pair(f"{name}['test']", test),)
        )
        try:
            return Range(train, tests, float(nominal))
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
    return Uniform(*pair(name, value))


def offset_draw(name: str, value: Any) -> Range | Uniform:
    """A task's draw of an unknown offset [m] from its kwarg (:func:`parse_draw`, 0 at ``"none"``).

    Raises:
        ValueError: naming ``name``, for another shape or bad numbers.
    """
    return parse_draw(name, value)


def check_level(level: str) -> str:
    """Validates a randomisation level."""
    if level not in LEVELS:
        from fpgym.validation import did_you_mean

        raise ValueError(f"randomize must be one of {', '.join(LEVELS)}, got {level!r}{did_you_mean(level, LEVELS)}")
    return level


def draw_all(table: dict[str, Range], level: str, rng: np.random.Generator) -> dict[str, float]:
    """One value per parameter of ``table`` (in the table's order, so draws are reproducible)."""
    return {name: r.draw(level, rng) for name, r in table.items()}


def robot_ranges(robot: str) -> dict[str, Range]:
    """A robot's randomisation, as written in its spec file's ``[randomization]`` table
    (``envs/robots/<robot>.toml``): per parameter a ``Range`` of ``train``, ``test`` and ``nominal``, in the file's
    order (the order of the draws).

    Raises:
        ValueError: an entry that is not such a table (naming the file and the entry).
    """
    from fpgym.resources import robot_spec

    out: dict[str, Range] = {}
    for name, entry in robot_spec(robot)["randomization"].items():
        try:
            drawn = parse_draw(name, {k: entry[k] for k in ("train", "test")}, entry["nominal"], positive=True)
            if not isinstance(drawn, Range):  # pragma: no cover - a table is always a Range
                raise TypeError("not a table")
            out[name] = drawn
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(
                f"envs/robots/{robot}.toml: randomization.{name} is not a range of train, test and "
                f"nominal ({type(exc).__name__}: {exc})"
            ) from None
    return out


PUMA_RANGES: dict[str, Range] = robot_ranges("puma")
"""The PUMA plant's parameters, as factors of the compiled model's (the kwargs): ``envs/robots/puma.toml``."""

IRB140_RANGES: dict[str, Range] = robot_ranges("irb140")
"""The IRB140 plant's and sensor's parameters, as factors of the kwargs: ``envs/robots/irb140.toml``."""
