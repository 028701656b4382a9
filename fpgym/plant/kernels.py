"""Compiled per-step helpers of the plants (numba): the period's mean contact force from MuJoCo's sensor history
and the PUMA's drive command, written into preallocated arrays without NumPy temporaries (the robot interfaces'
own kernels live beside them, e.g. :mod:`fpgym.interfaces.puma_kernels`; ``tests/plant/test_kernels.py`` holds each to
its NumPy form)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def period_mean(samples: np.ndarray, axis: np.ndarray, out: np.ndarray) -> int:
    """The mean of a period's force samples (``n × 3``) into ``out[:3]``, its component along ``−axis`` (the
    workpiece's inward normal) into ``out[3]``; returns the number of samples with any non-zero component (the
    physics steps in contact)."""
    n = samples.shape[0]
    fx = 0.0
    fy = 0.0
    fz = 0.0
    touching = 0
    for i in range(n):
        x, y, z = samples[i, 0], samples[i, 1], samples[i, 2]
        fx += x
        fy += y
        fz += z
        if x != 0.0 or y != 0.0 or z != 0.0:
            touching += 1
    inv = 1.0 / n
    fx *= inv
    fy *= inv
    fz *= inv
    out[0] = fx
    out[1] = fy
    out[2] = fz
    out[3] = -(fx * axis[0] + fy * axis[1] + fz * axis[2])
    return touching


@njit(cache=True, nogil=True)
def drive_command(command: np.ndarray, voltage_max: np.ndarray, clipped: np.ndarray, ctrl: np.ndarray) -> None:
    """``clipped = clip(command, −1, 1)``, ``ctrl = clipped · voltage_max`` (the PUMA's armature voltages)."""
    for j in range(command.shape[0]):
        c = command[j]
        c = -1.0 if c < -1.0 else (1.0 if c > 1.0 else c)
        clipped[j] = c
        ctrl[j] = c * voltage_max[j]
