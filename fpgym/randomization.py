"""Domain randomisation levels shared by the envs: ``randomize="none" | "train" | ...``, per id version.

Each parameter has a training range and out-of-distribution ranges disjoint from it (so that a policy is evaluated
on conditions it was not trained on); every draw comes from the env's seeded ``np_random``. Which levels an env has
is its **level scheme**, the robot kwarg ``randomization`` (:data:`SCHEMES`): the ``-v0`` ids have ``"none"``,
``"train"`` and ``"test"``; the ``-v1`` ids have ``"none"``, ``"train"`` (the headline distribution, evaluated on
new seeds) and two labelled out-of-distribution levels, ``"ood-near"`` and ``"ood-far"`` (docs/benchmark.md,
"Levels"). The plant tables below are **scale factors or offsets around the env's kwargs** (``friction=0.3`` with
``randomize="test"`` draws a friction around 0.3, never around the spec's default): the robot interface multiplies
the compiled model's values by them, and never touches the controller's model (a mismatch between the two is what
residual learning is for). Where the workpiece really is (its height, a hole's pose) is the task's draw
(:mod:`fpgym.tasks`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

LEVELS = ("none", "train", "test", "ood-near", "ood-far")
"""Every level name of every scheme (an env takes those of its scheme: :data:`SCHEMES`)."""

OOD_LEVELS = ("test", "ood-near", "ood-far")
"""The levels drawn outside the training interval."""

SCHEMES: dict[str, tuple[str, ...]] = {
    "v0": ("none", "train", "test"),
    "v1": ("none", "train", "ood-near", "ood-far"),
}
"""Level scheme → its levels: the ``-v0`` ids' (a training and a test level) and the ``-v1`` ids' (``train`` is the
headline distribution, two out-of-distribution columns beside it)."""

HEADLINE: dict[str, str] = {"v0": "test", "v1": "train"}
"""Level scheme → the level its headline figures are measured at (on the evaluation seeds, never trained on): the
``-v0`` protocol reported the held-out ``test`` ranges; ``-v1`` reports new seeds of the distribution a learner
trains on (as Procgen's unseen levels do), the out-of-distribution levels as separate columns."""


@dataclass(frozen=True)
class Range:
    """Uniform draws: one training interval and, per out-of-distribution level, intervals disjoint from it.

    Attributes:
        train: (low, high) of the training level.
        test: intervals of the ``"test"`` level (scheme ``v0``; drawn with probability proportional to their widths).
        nominal: the value at level ``"none"``.
        near: intervals of ``"ood-near"`` (scheme ``v1``).
        far: intervals of ``"ood-far"`` (scheme ``v1``), disjoint from ``near`` too.
    """

    train: tuple[float, float]
    test: tuple[tuple[float, float], ...]
    nominal: float
    near: tuple[tuple[float, float], ...] = ()
    far: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        lo, hi = self.train
        for level, intervals in self.ood.items():
            for a, b in intervals:
                if not (b <= lo or a >= hi):
                    raise ValueError(f"{level} interval {(a, b)} overlaps the training interval {self.train}")
        for a, b in self.near:
            for c, d in self.far:
                if not (b <= c or a >= d):
                    raise ValueError(f"ood-far interval {(c, d)} overlaps the ood-near interval {(a, b)}")

    @property
    def ood(self) -> dict[str, tuple[tuple[float, float], ...]]:
        """Out-of-distribution level → its intervals (the levels this range has)."""
        return {k: v for k, v in (("test", self.test), ("ood-near", self.near), ("ood-far", self.far)) if v}

    @property
    def levels(self) -> tuple[str, ...]:
        """The levels this range draws at."""
        return ("none", "train", *self.ood)

    def draw(self, level: str, rng: np.random.Generator) -> float:
        """A value for the level.

        Raises:
            ValueError: a level this range does not have (another scheme's).
        """
        if level == "none":
            return self.nominal
        if level == "train":
            return float(rng.uniform(*self.train))
        intervals = self.ood.get(level)
        if not intervals:
            raise ValueError(f"this range has no level {level!r}; its levels are {', '.join(self.levels)}")
        widths = np.array([b - a for a, b in intervals])
        a, b = intervals[int(rng.choice(len(intervals), p=widths / widths.sum()))]
        return float(rng.uniform(a, b))

    def scaled(self, factor: float) -> Range:
        """The same range with every bound and the nominal × ``factor`` (> 0: e.g. degrees to radians)."""

        def s(intervals: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
            return tuple((a * factor, b * factor) for a, b in intervals)

        lo, hi = self.train
        return Range((lo * factor, hi * factor), s(self.test), self.nominal * factor, s(self.near), s(self.far))


@dataclass(frozen=True)
class Uniform:
    """Uniform draws in ``(low, high)`` at every level (``"none"`` included): something the task always draws,
    e.g. the unknown height of the IRB140's workpiece."""

    low: float
    high: float

    def draw(self, level: str, rng: np.random.Generator) -> float:
        """A value (the level does not matter)."""
        return float(rng.uniform(self.low, self.high)) if self.high > self.low else float(self.low)


def tilt_range(value: Any, name: str = "surface_tilt_deg") -> Range | Uniform:
    """The draw of an unknown workpiece tilt [rad] from its kwarg [deg]: a pair (train max, test max) of magnitudes
    (scheme ``v0``: ``train`` uniform in ±train max, ``test`` between the two with either sign, disjoint from train;
    both 0: no tilt, nothing drawn), or a table of levels in degrees as :func:`parse_draw` reads it (``{"train":
    (-3, 3), "ood-near": [(-4, -3), (3, 4)], "ood-far": [...]}``), 0 at ``none``.

    Raises:
        ValueError: naming ``name``: another shape, bad numbers, overlapping intervals.
    """
    if isinstance(value, dict):
        return parse_draw(name, value).scaled(math.pi / 180.0)  # type: ignore[union-attr]
    from fpgym.validation import interval

    train_max_deg, test_max_deg = interval(name, value)
    a, b = math.radians(train_max_deg), math.radians(test_max_deg)
    if not 0.0 <= a < b and not a == b == 0.0:
        raise ValueError(f"a tilt range needs 0 <= train max < test max [deg], got ({train_max_deg}, {test_max_deg})")
    if b == 0.0:
        return Uniform(0.0, 0.0)
    return Range((-a, a), ((-b, -a), (a, b)), 0.0)


TABLE_KEYS: tuple[frozenset[str], ...] = (frozenset({"train", "test"}), frozenset({"train", "ood-near", "ood-far"}))
"""The keys a table of levels may have: a scheme's levels beside ``none`` (:data:`SCHEMES`)."""


def parse_draw(name: str, value: Any, nominal: float = 0.0, positive: bool = False) -> Range | Uniform:
    """A draw written as a kwarg or in a spec file — the one parser of them: a pair ``(low, high)`` is drawn
    uniformly at every level (``"none"`` included, :class:`Uniform`); a table of levels is drawn at those levels and
    is ``nominal`` at ``"none"`` (:class:`Range`): ``{"train": (low, high), "test": (low, high) or [(low, high),
    ...]}`` (scheme ``v0``) or ``{"train": ..., "ood-near": ..., "ood-far": ...}`` (scheme ``v1``), every other
    level's intervals disjoint from the training one (and ``ood-far``'s from ``ood-near``'s).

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

    def intervals(level: str) -> tuple[tuple[float, float], ...]:
        item = value[level]
        if isinstance(item, (list, tuple)) and bool(item) and isinstance(item[0], (list, tuple)):
            return tuple(pair(f"{name}[{level!r}][{k}]", t) for k, t in enumerate(item))
        return (pair(f"{name}[{level!r}]", item),)

    if isinstance(value, dict):
        if set(value) not in TABLE_KEYS:
            expected = " or ".join(str(sorted(keys)) for keys in TABLE_KEYS)
            raise ValueError(f"{name} as a table needs exactly the keys {expected}, got {sorted(value)}")
        train = pair(f"{name}['train']", value["train"])
        ood = {level: intervals(level) for level in value if level != "train"}
        try:
            return Range(train, ood.get("test", ()), float(nominal), ood.get("ood-near", ()), ood.get("ood-far", ()))
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
    return Uniform(*pair(name, value))


def offset_draw(name: str, value: Any) -> Range | Uniform:
    """A task's draw of an unknown offset [m] from its kwarg (:func:`parse_draw`, 0 at ``"none"``).

    Raises:
        ValueError: naming ``name``, for another shape or bad numbers.
    """
    return parse_draw(name, value)


def check_level(level: str, levels: tuple[str, ...] = LEVELS, scheme: str | None = None) -> str:
    """Validates a randomisation level: one of ``levels`` (an env's: its scheme's, :data:`SCHEMES`)."""
    if level not in levels:
        from fpgym.validation import did_you_mean

        of = f" (randomization scheme {scheme!r})" if scheme else ""
        raise ValueError(
            f"randomize must be one of {', '.join(levels)}{of}, got {level!r}{did_you_mean(str(level), levels)}"
        )
    return level


def check_scheme(scheme: str) -> str:
    """Validates a level scheme (the robot kwarg ``randomization``)."""
    from fpgym.validation import choice

    return str(choice("randomization", scheme, tuple(SCHEMES)))


def draw_all(table: dict[str, Range], level: str, rng: np.random.Generator) -> dict[str, float]:
    """One value per parameter of ``table`` (in the table's order, so draws are reproducible)."""
    return {name: r.draw(level, rng) for name, r in table.items()}


def robot_table(scheme: str) -> str:
    """The table of a robot's spec file holding a scheme's ranges: ``randomization`` (``v0``), ``randomization-v1``."""
    return "randomization" if check_scheme(scheme) == "v0" else f"randomization-{scheme}"


def robot_ranges(robot: str, scheme: str = "v0") -> dict[str, Range]:
    """A robot's randomisation for a level scheme, as written in its spec file (``envs/robots/<robot>.toml``,
    :func:`robot_table`: ``[randomization]`` for ``v0``, ``[randomization-v1]``): per parameter a ``Range`` of the
    scheme's levels and ``nominal``, in the file's order (the order of the draws).

    Raises:
        ValueError: an unknown scheme; an entry that is not such a table or whose levels are not the scheme's
            (naming the file and the entry).
    """
    from fpgym.resources import robot_spec

    table = robot_table(scheme)
    levels = SCHEMES[scheme]
    out: dict[str, Range] = {}
    for name, entry in robot_spec(robot)[table].items():
        try:
            keys = [k for k in levels if k != "none"]
            drawn = parse_draw(name, {k: entry[k] for k in keys}, entry["nominal"], positive=True)
            if not isinstance(drawn, Range) or set(entry) != {*keys, "nominal"}:
                raise TypeError(f"its keys are {sorted(entry)}, not {sorted([*keys, 'nominal'])}")
            out[name] = drawn
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(
                f"envs/robots/{robot}.toml: {table}.{name} is not a range of {', '.join(keys)} and "
                f"nominal ({type(exc).__name__}: {exc})"
            ) from None
    return out


PUMA_RANGES: dict[str, Range] = robot_ranges("puma")
"""The PUMA plant's parameters of the ``-v0`` ids, as factors of the compiled model's (the kwargs):
``envs/robots/puma.toml``, ``[randomization]`` (the ``-v1`` ids': ``robot_ranges("puma", "v1")``)."""

IRB140_RANGES: dict[str, Range] = robot_ranges("irb140")
"""The IRB140 plant's and sensor's parameters of the ``-v0`` ids, as factors of the kwargs:
``envs/robots/irb140.toml``, ``[randomization]`` (the ``-v1`` ids': ``robot_ranges("irb140", "v1")``)."""
