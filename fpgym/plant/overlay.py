"""Decorations drawn into a MuJoCo scene for rendering: the reference path and the contact force arrow."""

from __future__ import annotations

import mujoco
import numpy as np

PATH_RGBA = np.array([0.1, 0.8, 0.3, 1.0], dtype=np.float32)
FORCE_RGBA = np.array([0.95, 0.15, 0.1, 1.0], dtype=np.float32)
FORCE_SCALE_M_PER_N = 1.5e-3  # a 100 N force is drawn 0.15 m long


def _add(
    scene: mujoco.MjvScene, geom_type: int, width: float, start: np.ndarray, end: np.ndarray, rgba: np.ndarray
) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, geom_type, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
    mujoco.mjv_connector(geom, geom_type, width, np.asarray(start, float), np.asarray(end, float))
    scene.ngeom += 1


def simplify_polyline(points: np.ndarray, tolerance_m: float = 2e-4) -> np.ndarray:
    """The fewest of ``points`` (the first and the last kept) whose polyline stays within ``tolerance_m`` of every
    point dropped (Ramer–Douglas–Peucker): a sampled straight path becomes one segment, a circle a few dozen.

    Each segment :func:`draw_path` adds is a capsule that every frame renders, in the shadow pass too: the 199
    segments of a 200-point line tripled the cost of a frame on a CPU renderer. At 0.2 mm, far below the drawn
    line's 3 mm radius, the picture does not change."""
    pts = np.asarray(points, dtype=float)
    if len(pts) <= 2:
        return pts
    keep = np.zeros(len(pts), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(pts) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        chord = pts[j] - pts[i]
        rel = pts[i + 1 : j] - pts[i]
        length = float(np.linalg.norm(chord))
        if length < 1e-12:
            dist = np.linalg.norm(rel, axis=1)
        else:
            dist = np.linalg.norm(rel - np.outer(rel @ chord / length**2, chord), axis=1)
        k = int(np.argmax(dist))
        if dist[k] > tolerance_m:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return pts[keep]


def draw_path(scene: mujoco.MjvScene, points: np.ndarray, width: float = 0.003, lift_m: float = 0.0015) -> None:
    """The reference path as a green polyline, lifted slightly above the surface so it stays visible."""
    pts = np.asarray(points, dtype=float) + np.array([0.0, 0.0, lift_m])
    for a, b in zip(pts[:-1], pts[1:]):
        if np.linalg.norm(b - a) > 1e-9:
            _add(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, width, a, b, PATH_RGBA)


def draw_force(scene: mujoco.MjvScene, point: np.ndarray, force_n: np.ndarray, width: float = 0.016) -> None:
    """The contact force exerted by the tool on the workpiece as a red arrow from its point of application (into
    the workpiece, which the scene draws translucent)."""
    force = np.asarray(force_n, dtype=float)
    if force @ force < 1e-6:
        return
    start = np.asarray(point, dtype=float)
    _add(scene, mujoco.mjtGeom.mjGEOM_ARROW, width, start, start + FORCE_SCALE_M_PER_N * force, FORCE_RGBA)
