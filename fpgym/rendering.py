"""Rendering of the fpgym envs: MuJoCo's offscreen renderer for ``rgb_array``, its passive viewer for ``human``,
with the env's decorations (the argument and action checks are :mod:`fpgym.validation`'s)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

RENDER_MODES = ["rgb_array", "human"]


def check_render_mode(render_mode: str | None) -> str | None:
    """Validates the render mode.

    Raises:
        ValueError: for an unknown render mode.
    """
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be one of {RENDER_MODES} or None, got {render_mode!r}")
    return render_mode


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
