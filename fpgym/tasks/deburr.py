"""Deburring: burrs along the path that resist the tool and are worn away by it.

Each burr is a ridge across the path at path coordinate ``s_i`` [m] (distance along the path direction from its
start), of width ``w_i`` and height ``h_i``. While the tool's contact point is on a burr, the burr resists the
motion with a process force opposing the sliding velocity,

    F_p = μ_b · F_n · h / h_ref        (cutting resistance grows with the normal force and the burr height)

and loses material by Preston's law (removal rate ∝ pressure × sliding speed),

    dh/dt = −k_p · F_n · |v|           (k_p [1/N])

Both models are ours (documented, not from the papers); their constants are task kwargs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class BurrParams:
    """Burr geometry ranges (drawn per episode) and the process model.

    Attributes:
        count: (min, max) number of burrs.
        height_m: (min, max) initial height [m].
        width_m: (min, max) width along the path [m].
        margin_m: no burr within this distance of either end of the path [m].
        resistance: μ_b, process force per newton of normal force at the reference height [-].
        h_ref_m: the reference height of μ_b [m].
        preston: k_p, removal rate per newton and metre per second of sliding [1/N].
    """

    count: tuple[int, int] = (3, 5)
    height_m: tuple[float, float] = (2e-4, 8e-4)
    width_m: tuple[float, float] = (0.006, 0.012)
    margin_m: float = 0.02
    resistance: float = 0.3
    h_ref_m: float = 1e-3
    preston: float = 5e-4

    @classmethod
    def from_kwargs(
        cls, count: Sequence[int], height_m: Sequence[float], width_m: Sequence[float], resistance: float,
        preston: float,
    ) -> "BurrParams":
        """From an env's ``burr_*`` kwargs (lists, as a TOML spec gives them, are fine)."""
        return cls(count=(int(count[0]), int(count[1])), height_m=tuple(height_m), width_m=tuple(width_m),
                   resistance=float(resistance), preston=float(preston))


@dataclass
class Burrs:
    """The burrs of one episode (mutable: heights decrease as they are removed)."""

    params: BurrParams
    centers_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    widths_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    heights_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    initial_m: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def draw(cls, params: BurrParams, path_length_m: float, rng: np.random.Generator) -> "Burrs":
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
        self._extents = list(zip((self.centers_m - 0.5 * self.widths_m).tolist(),
                                 (self.centers_m + 0.5 * self.widths_m).tolist()))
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
