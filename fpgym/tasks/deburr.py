"""Deburring: burrs along the path that resist the tool and are worn away by it.

Each burr is a ridge across the path at path coordinate ``s_i`` [m] (distance along the path direction from its
start), of width ``w_i`` and height ``h_i``. While the tool's contact point is on a burr, the burr resists the
motion with a process force opposing the sliding velocity,

    F_p = μ_b · F_n · h / h_ref        (cutting resistance grows with the normal force and the burr height)

and loses material by Preston's law (removal rate ∝ pressure × sliding speed),

    dh/dt = −k_p · F_n · |v|           (k_p [1/N])

Both models are ours (documented, not from the papers); their constants are task kwargs. :class:`DeburrTask` is
the polishing task along a line (the edge) with burrs across it: the process force acts on the tool against its
motion along the edge, the task's progress term rewards the height removed, and success also needs every burr
down to ``residual_tolerance_m``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fpgym.tasks.base import MM, Measurement, Rig, take_kwargs
from fpgym.tasks.polish import (
    EVENT_KWARGS,
    SURFACE_KWARGS,
    TIMED_KWARGS,
    PolishSpec,
    PolishTask,
    surface_params,
)
from fpgym.validation import interval, non_negative, positive

MAX_BURRS = 100
"""The most burrs a path may carry (``burr_count``'s upper bound; the defaults draw 3–5)."""
BURR_KWARGS = ("burr_count", "burr_height_m", "burr_width_m", "burr_resistance", "burr_preston")
"""The deburring task's own kwargs: the burrs drawn per episode and the process model (:class:`BurrParams`)."""


@dataclass(frozen=True, kw_only=True)
class BurrParams:
    """Burr geometry ranges (drawn per episode) and the process model (the fields without a value are the task's
    ``burr_*`` kwargs; their defaults live in ``envs/*.toml``).

    Attributes:
        count: (min, max) number of burrs.
        height_m: (min, max) initial height [m].
        width_m: (min, max) width along the path [m].
        resistance: μ_b, process force per newton of normal force at the reference height [-].
        preston: k_p, removal rate per newton and metre per second of sliding [1/N].
        margin_m: no burr within this distance of either end of the path [m] (constant).
        h_ref_m: the reference height of μ_b [m] (constant).
    """

    count: tuple[int, int]
    height_m: tuple[float, float]
    width_m: tuple[float, float]
    resistance: float
    preston: float
    margin_m: float = 0.02
    h_ref_m: float = 1e-3

    @classmethod
    def from_kwargs(
        cls,
        count: Sequence[int],
        height_m: Sequence[float],
        width_m: Sequence[float],
        resistance: float,
        preston: float,
    ) -> BurrParams:
        """From an env's ``burr_*`` kwargs (lists, as a TOML spec gives them, are fine); a bad value is a
        ``ValueError`` that names its kwarg."""
        return cls(
            count=interval("burr_count", count, low=1, whole=True, high=MAX_BURRS),
            height_m=interval("burr_height_m", height_m, low=1e-9),
            width_m=interval("burr_width_m", width_m, low=1e-9),
            resistance=non_negative("burr_resistance", resistance),
            preston=non_negative("burr_preston", preston),
        )


@dataclass
class Burrs:
    """The burrs of one episode (mutable: heights decrease as they are removed)."""

    params: BurrParams
    centers_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    widths_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    heights_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    initial_m: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def draw(cls, params: BurrParams, path_length_m: float, rng: np.random.Generator) -> Burrs:
        """Burrs spread along a path of the given length (no two overlap)."""
        n = int(rng.integers(params.count[0], params.count[1] + 1))
        lo, hi = params.margin_m, path_length_m - params.margin_m
        slots = np.linspace(lo, hi, n + 1)
        centers = 0.5 * (slots[:-1] + slots[1:]) + rng.uniform(-0.2, 0.2, n) * (slots[1] - slots[0])
        widths = rng.uniform(*params.width_m, n)
        heights = rng.uniform(*params.height_m, n)
        return cls(params, centers, widths, heights, heights.copy())

    def __post_init__(self) -> None:
        # extents along the path and the heights as Python floats: a step looks up ≤ 5 burrs at 1 kHz
        self._extents = list(
            zip((self.centers_m - 0.5 * self.widths_m).tolist(), (self.centers_m + 0.5 * self.widths_m).tolist())
        )
        self._max = float(self.heights_m.max()) if self.heights_m.size else 0.0
        self.removed_m = 0.0  # height removed by the last step [m]

    def under(self, s_m: float) -> int:
        """Index of the burr under the tool at path coordinate s, or −1."""
        for i, (lo, hi) in enumerate(self._extents):
            if lo <= s_m <= hi:
                return i
        return -1

    def step(self, s_m: float, speed_mps: float, normal_force_n: float, dt: float) -> float:
        """Process force magnitude [N] at the tool, and removal over ``dt`` (Preston's law; the height removed
        is :attr:`removed_m` afterwards). Heights change only through this method."""
        self.removed_m = 0.0
        i = self.under(s_m)
        if i < 0 or normal_force_n <= 0.0:
            return 0.0
        p = self.params
        height = float(self.heights_m[i])
        force = p.resistance * normal_force_n * height / p.h_ref_m
        left = max(0.0, height - p.preston * normal_force_n * abs(speed_mps) * dt)
        if left != height:
            self.heights_m[i] = left
            self.removed_m = height - left
            self._max = float(self.heights_m.max())
        return force

    @property
    def residual_max_m(self) -> float:
        """The highest remaining burr [m]."""
        return self._max


@dataclass(frozen=True, kw_only=True)
class DeburrSpec(PolishSpec):
    """:class:`~fpgym.tasks.polish.PolishSpec` along a line (the edge), plus the burrs.

    Attributes:
        burrs: the burr ranges and the process model.
        residual_tolerance_m: success: the highest burr left [m] (constant).
    """

    burrs: BurrParams
    residual_tolerance_m: float = 1e-4

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.path != "line":
            raise ValueError("deburring runs along an edge: path must be 'line'")
        positive("path_length_m", self.path_length_m)
        if self.path_length_m <= 2 * self.burrs.margin_m:
            raise ValueError(f"path_length_m must exceed {2 * self.burrs.margin_m} m to leave room for burrs")


class DeburrTask(PolishTask):
    """Deburring: :class:`~fpgym.tasks.polish.PolishTask` over burrs (module docstring). ``info`` adds
    ``process_force_n`` and ``burr_residual_max_m``; ``reward_progress`` adds ``w_progress`` per mm removed; the
    scorecard adds ``burr_residual_max_m``.

    Args:
        spec: the parameters.
    """

    name = "deburr"
    scorecard_fields = ("burr_residual_max_m",)

    @classmethod
    def kwarg_names(cls, schedule: str) -> tuple[str, ...]:
        """The surface kwargs of the schedule (along a line: no ``path``) and the burrs' (:data:`BURR_KWARGS`)."""
        timed = TIMED_KWARGS if schedule == "timed" else EVENT_KWARGS
        return SURFACE_KWARGS + timed + BURR_KWARGS

    @classmethod
    def from_kwargs(cls, kwargs: dict[str, Any], rig: Rig) -> DeburrTask:
        """The task from exactly its kwargs: polishing's along a line (no ``path``, no ``circle_radius_m``:
        :meth:`PolishTask.from_kwargs <fpgym.tasks.polish.PolishTask.from_kwargs>`) and the burrs'.

        Arguments (defaults: ``envs/*Deburr-v0.toml``, ``envs/robots/*.toml``):
            burr_count, burr_height_m, burr_width_m: (min, max) of the burrs drawn per episode (count, height [m],
                width along the path [m]).
            burr_resistance, burr_preston: μ_b and k_p of the process model (module docstring).
        """
        kw = take_kwargs(f"task {cls.name!r}", kwargs, cls.kwarg_names(rig.schedule))
        burrs = BurrParams.from_kwargs(*(kw.pop(name) for name in BURR_KWARGS))
        return cls(DeburrSpec(burrs=burrs, **surface_params(kw, rig)), rig)

    def __init__(self, spec: DeburrSpec, rig: Rig) -> None:
        super().__init__(spec, rig)
        self.burrs: Burrs | None = None
        self._s_prev = 0.0

    def reset(self, rng: np.random.Generator, level: str) -> dict[str, float]:
        """The surface offset, then this episode's burrs (from the same seeded generator)."""
        draws = super().reset(rng, level)
        self.burrs = Burrs.draw(self.spec.burrs, self.spec.path_length_m, rng)
        self._s_prev = 0.0
        return draws

    def update(self, k: int, meas: Measurement) -> dict[str, Any]:
        info = super().update(k, meas)
        s = info["progress_m"]
        force = 0.0
        if k == 0:
            self._s_prev = s
        else:
            speed = (s - self._s_prev) / self.control_dt
            self._s_prev = s
            force = self.burrs.step(s, speed, info["force_n"], self.control_dt)
            info["reward_progress"] += self.spec.w_progress * self.burrs.removed_m / MM
            along = math.copysign(force, -speed) if abs(speed) > 1e-4 else 0.0  # ≥ 0, against the motion
            ux, uy, uz = self._u
            self.tool_force[0], self.tool_force[1], self.tool_force[2] = along * ux, along * uy, along * uz
        info["process_force_n"] = force
        info["burr_residual_max_m"] = self.burrs.residual_max_m
        return info

    def score(self, infos: list[dict[str, Any]], card: dict[str, Any]) -> None:
        super().score(infos, card)
        card["burr_residual_max_m"] = float(infos[-1]["burr_residual_max_m"])
        card["success"] = bool(card["success"] and card["burr_residual_max_m"] <= self.spec.residual_tolerance_m)
