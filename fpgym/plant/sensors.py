"""Sensor models sampled at the controller rate: a JR3-like six-axis force/torque sensor."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WrenchSensorParams:
    """Noise, bias and filtering of the wrist force/torque sensor (the robots' ``ft_*`` kwargs; their defaults live in
    ``envs/*.toml``).

    Attributes:
        noise_n: white noise std of each force channel [N].
        noise_nm: white noise std of each torque channel [N·m].
        bias_n: per-episode bias of each force channel, uniform in ±this [N] (after the tare).
        bias_nm: per-episode bias of each torque channel, uniform in ±this [N·m].
        cutoff_hz: first-order low-pass cut-off of the reading [Hz] (≤ 0: unfiltered).
    """

    noise_n: float
    noise_nm: float
    bias_n: float
    bias_nm: float
    cutoff_hz: float


class WrenchSensor:
    """Samples a raw wrench, adds noise and bias, low-pass filters it (discrete first order at ``dt``).

    Args:
        params: the sensor's imperfections.
        dt: sampling period [s].
    """

    def __init__(self, params: WrenchSensorParams, dt: float) -> None:
        self.params = params
        self.dt = float(dt)
        tau = 1.0 / (2 * np.pi * params.cutoff_hz) if params.cutoff_hz > 0 else 0.0
        self.alpha = self.dt / (self.dt + tau)
        self.std = np.r_[np.full(3, params.noise_n), np.full(3, params.noise_nm)]
        self.bias = np.zeros(6)
        self.tare = np.zeros(6)
        self.value = np.zeros(6)

    def reset(self, rng: np.random.Generator, raw_at_rest: np.ndarray) -> None:
        """Tares on ``raw_at_rest`` (the unloaded reading) and draws this episode's bias."""
        p = self.params
        self.tare = np.asarray(raw_at_rest, dtype=float).copy()
        self.bias = rng.uniform(-1.0, 1.0, 6) * np.r_[np.full(3, p.bias_n), np.full(3, p.bias_nm)]
        self.value = self.bias.copy()

    def sample(self, raw: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One reading (a copy) from the raw wrench."""
        measured = np.asarray(raw, dtype=float) - self.tare + self.bias + rng.normal(0.0, 1.0, 6) * self.std
        self.value = self.value + self.alpha * (measured - self.value)
        return self.value.copy()
