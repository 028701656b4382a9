"""What the fpgym envs share: rendering (MuJoCo's offscreen renderer for ``rgb_array``, its passive viewer for
``human``, with the env's decorations) and the checks of constructor arguments and actions."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

RENDER_MODES = ["rgb_array", "human"]


def check_arguments(render_mode: str | None, timestep: float, control_dt: float) -> int:
    """Validates the render mode and the rates; returns the physics steps per control step.

    Raises:
        ValueError: for an unknown render mode, or a control period that is not a positive multiple of the
            physics step.
    """
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be one of {RENDER_MODES} or None, got {render_mode!r}")
    substeps = control_dt / timestep if timestep > 0 else 0.0
    if timestep <= 0 or control_dt <= 0 or abs(substeps - round(substeps)) > 1e-6 or round(substeps) < 1:
        raise ValueError(f"control_dt ({control_dt}) must be a positive multiple of timestep ({timestep})")
    return int(round(substeps))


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


def constructor_kwargs(arguments: dict[str, Any]) -> dict[str, Any]:
    """An env's constructor arguments (``locals()`` at the top of its ``__init__``) as pickling re-creates the
    env from them: without ``self``, lists (as a TOML spec gives them) made tuples."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in arguments.items() if k not in ("self", "__class__")}


class RenderMixin:
    """Adds ``model``/``data`` (of ``self.plant``), the physics snapshot used by pickling, ``render()`` and
    ``close()`` to an env that has ``plant``, a ``_decorate(scene)`` method and called :meth:`_init_rendering`."""

    plant: Any
    render_mode: str | None
    _width: int
    _height: int
    _camera: str
    _renderer: Any
    _viewer: Any

    def _init_rendering(self, render_mode: str | None, width: int, height: int, camera: str,
                        control_dt: float) -> None:
        """The render settings; one frame per control step (``metadata["render_fps"]``)."""
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / control_dt))}  # type: ignore[has-type]
        self.render_mode = render_mode
        self._width, self._height, self._camera = int(width), int(height), camera
        self._renderer = None
        self._viewer = None

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model."""
        return self.plant.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data."""
        return self.plant.data

    def _physics_state(self) -> tuple[Any, ...]:
        """What ``mj_step`` continues from: time, positions, velocities, activations, controls, warm start."""
        d = self.data
        return d.time, d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.ctrl.copy(), d.qacc_warmstart.copy()

    def _restore_physics(self, state: tuple[Any, ...]) -> None:
        """Inverse of :meth:`_physics_state` (derived quantities are recomputed by the caller's ``mj_forward``)."""
        d = self.data
        d.time, qpos, qvel, act, ctrl, warm = state
        d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:], d.qacc_warmstart[:] = qpos, qvel, act, ctrl, warm

    def _decorate(self, scene: mujoco.MjvScene) -> None:  # pragma: no cover - overridden
        """Extra geoms drawn into the scene."""

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an (H, W, 3) uint8 frame from the env's camera; ``human``: syncs MuJoCo's viewer."""
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = mujoco.Renderer(self.model, self._height, self._width)
            self._renderer.update_scene(self.data, camera=self._camera)
            self._decorate(self._renderer.scene)
            return self._renderer.render()
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer as mj_viewer

                self._viewer = mj_viewer.launch_passive(self.model, self.data)
            with self._viewer.lock():
                self._viewer.user_scn.ngeom = 0
                self._decorate(self._viewer.user_scn)
            self._viewer.sync()
        return None

    def close(self) -> None:
        """Releases the renderer and viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
