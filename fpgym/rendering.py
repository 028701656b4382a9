"""Rendering of the fpgym envs: MuJoCo's offscreen renderer for ``rgb_array``, its passive viewer for ``human``,
with the env's decorations (the argument and action checks are :mod:`fpgym.validation`'s).

Which OpenGL backend the offscreen renderer runs on is picked here, once per process, at the first frame
(docs/seeing.md, "Headless rendering"):

- :func:`backend_candidates`: the user's ``MUJOCO_GL`` if set (respected, never replaced); otherwise ``glfw`` when
  there is a display, then ``egl``, then ``osmesa`` (on Linux; elsewhere MuJoCo's own default).
- :func:`probe_backend`: a candidate is tried in a child Python that renders one 4×4 frame — a failed OpenGL
  initialisation can abort a process (MuJoCo's ``FatalError``, then ``abort()`` on the next attempt), so it is
  never tried in this one. A candidate whose library is absent is ruled out without a child.
- :func:`offscreen_renderer`: the first candidate that works is written to ``MUJOCO_GL`` (children inherit it)
  and MuJoCo's GL context module is re-read if it was imported with another; none working, or a failure in this
  process, is a :class:`RenderUnavailableError` saying how to get one, raised again on every later attempt
  without touching OpenGL.

``render_mode="human"`` needs a display (:func:`has_display`); without one it is refused at construction.
"""

from __future__ import annotations

import ctypes.util
import importlib
import os
import platform
import subprocess
import sys
import threading
from collections.abc import Callable, Mapping
from typing import Any

import mujoco
import numpy as np

RENDER_MODES = ["rgb_array", "human"]

HEADLESS_BACKENDS = ("egl", "osmesa")
"""The offscreen-only ``MUJOCO_GL`` backends, in the order tried when no display is there (Linux)."""

DISABLED_GL = ("disable", "disabled", "off", "false", "0")
"""``MUJOCO_GL`` values with which MuJoCo loads no OpenGL at all."""

BACKEND_LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}
"""The shared library each headless backend loads (``ctypes.util.find_library`` name)."""

PROBE_TIMEOUT_S = 60.0
"""How long a probe's child Python may take (importing MuJoCo and one software-rendered frame take ≈ 2 s)."""

HOW_TO_GET_ONE = (
    "for offscreen rendering set MUJOCO_GL=egl (needs libEGL with Mesa or a GPU driver, e.g. apt "
    "install libegl1 libgl1-mesa-dri) or MUJOCO_GL=osmesa (needs libOSMesa, e.g. apt install "
    "libosmesa6), or run with a display; render_mode=None needs no OpenGL"
)

_PROBE_CODE = """
import sys
sys.path = [p for p in sys.path if p]  # not the working directory
import mujoco
model = mujoco.MjModel.from_xml_string("<mujoco/>")
with mujoco.Renderer(model, 4, 4) as renderer:
    renderer.render()
print("fpgym-gl-ok")
"""


class RenderUnavailableError(RuntimeError):
    """No OpenGL backend works in this process; the message says which were tried and how to get one."""


def _gl_setting(environ: Mapping[str, str]) -> str:
    return environ.get("MUJOCO_GL", "").lower().strip()


def has_display(environ: Mapping[str, str] | None = None, system: str | None = None) -> bool:
    """Whether a window can be opened: on Linux ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set; anywhere, ``MUJOCO_GL``
    is not a headless backend (``egl``, ``osmesa``) and does not disable OpenGL.

    Args:
        environ: the environment (default ``os.environ``).
        system: ``platform.system()`` (default this machine's).
    """
    environ = os.environ if environ is None else environ
    system = platform.system() if system is None else system
    if _gl_setting(environ) in HEADLESS_BACKENDS + DISABLED_GL:
        return False
    if system in ("Darwin", "Windows"):
        return True
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def available_render_modes(environ: Mapping[str, str] | None = None) -> list[str]:
    """The render modes this process can serve: ``rgb_array`` always (it may still find no OpenGL, see
    :func:`offscreen_renderer`), ``human`` only with a display — the ``render_modes`` of an env's instance
    ``metadata``, which ``gymnasium.utils.env_checker.check_env`` makes an env of each."""
    return [m for m in RENDER_MODES if m != "human" or has_display(environ)]


def backend_candidates(environ: Mapping[str, str] | None = None, system: str | None = None) -> list[str]:
    """The ``MUJOCO_GL`` values to try, in order: the user's own if set; else on Linux ``glfw`` (with a display),
    ``egl``, ``osmesa``; else ``""`` (MuJoCo's default: CGL or GLFW on macOS, WGL or GLFW on Windows)."""
    environ = os.environ if environ is None else environ
    system = platform.system() if system is None else system
    user = _gl_setting(environ)
    if user:
        return [user]
    if system in ("Darwin", "Windows"):
        return [""]
    return (["glfw"] if has_display(environ, system) else []) + list(HEADLESS_BACKENDS)


def probe_backend(backend: str, environ: Mapping[str, str] | None = None) -> str | None:
    """Tries ``MUJOCO_GL=backend`` in a child Python (this process's environment otherwise) rendering one frame.

    Returns:
        ``None`` if it rendered, else why not in one line (the child's last error line, or the missing library).
    """
    environ = dict(os.environ if environ is None else environ)
    library = BACKEND_LIBRARIES.get(backend)
    if library is not None and ctypes.util.find_library(library) is None:
        return f"lib{library} not found"
    if backend:
        environ["MUJOCO_GL"] = backend
    else:
        environ.pop("MUJOCO_GL", None)
    try:
        child = subprocess.run(
            [sys.executable, "-c", _PROBE_CODE], env=environ, capture_output=True, text=True, timeout=PROBE_TIMEOUT_S
        )
    except subprocess.TimeoutExpired:
        return f"no frame within {PROBE_TIMEOUT_S:g} s"
    except OSError as exc:  # no Python to run (a frozen app) — treated as not working
        return f"could not start a probe: {exc}"
    if child.returncode == 0 and "fpgym-gl-ok" in child.stdout:
        return None
    lines = [line.strip() for line in child.stderr.splitlines() if line.strip()]
    reason = lines[-1] if lines else f"exit status {child.returncode}"
    return reason if len(reason) <= 200 else reason[:197] + "..."


def choose_backend(candidates: list[str], probe: Callable[[str], str | None], user_set: bool) -> str:
    """The first candidate ``probe`` accepts.

    Raises:
        RenderUnavailableError: none works; names each with its reason and how to get one.
    """
    reasons = []
    for backend in candidates:
        reason = probe(backend)
        if reason is None:
            return backend
        reasons.append(f"MUJOCO_GL={backend or '(unset)'}{', which you set,' if user_set else ''} fails: {reason}")
    raise RenderUnavailableError(f"no OpenGL for rendering in this process ({'; '.join(reasons)}); {HOW_TO_GET_ONE}")


class _Backend:
    """This process's pick: probed once, then the chosen backend or the error raised again on every attempt."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.chosen: str | None = None
        self.error: RenderUnavailableError | None = None

    def ensure(self) -> str:
        """The backend in use (picked and applied on the first call).

        Raises:
            RenderUnavailableError: none works (the same error on every call).
        """
        with self.lock:
            if self.error is not None:
                raise self.error
            if self.chosen is None:
                user_set = bool(_gl_setting(os.environ))
                try:
                    self.chosen = choose_backend(backend_candidates(), probe_backend, user_set)
                except RenderUnavailableError as exc:
                    self.error = exc
                    raise
                _apply_backend(self.chosen)
            return self.chosen

    def fail(self, exc: Exception) -> RenderUnavailableError:
        """Records a failure of OpenGL in this process, so that no later attempt touches it (MuJoCo aborts the
        process on a second context after a failed one)."""
        with self.lock:
            self.error = RenderUnavailableError(
                f"OpenGL failed in this process with MUJOCO_GL={self.chosen or '(unset)'} ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0] if str(exc) else ''}); {HOW_TO_GET_ONE}"
            )
            return self.error


_BACKEND = _Backend()


def _apply_backend(backend: str) -> None:
    """Makes MuJoCo use ``backend``: sets ``MUJOCO_GL`` if unset, and re-reads MuJoCo's GL context module if it was
    imported with another value (MuJoCo reads ``MUJOCO_GL`` once, when it is imported)."""
    if not backend:
        return
    os.environ.setdefault("MUJOCO_GL", backend)
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # MuJoCo before its rendering package
        from mujoco import gl_context

    if getattr(gl_context, "_MUJOCO_GL", None) != backend:
        importlib.reload(gl_context)


def offscreen_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer`` on this process's OpenGL backend (picked on the first call, see the module docstring).

    Raises:
        RenderUnavailableError: no backend works, or OpenGL failed here before (every later call, too).
        ValueError: a frame larger than the model's offscreen buffer (MuJoCo's message).
    """
    _BACKEND.ensure()
    try:
        return mujoco.Renderer(model, height, width)
    except ValueError:
        raise
    except Exception as exc:  # mujoco.FatalError, ImportError, OpenGL errors: OpenGL is unusable here
        raise _BACKEND.fail(exc) from exc


def check_render_mode(render_mode: str | None) -> str | None:
    """Validates the render mode.

    Raises:
        ValueError: for an unknown render mode, or ``"human"`` without a display.
        RenderUnavailableError: ``"human"`` with a display that gives no OpenGL window (probed once).
    """
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be one of {RENDER_MODES} or None, got {render_mode!r}")
    if render_mode == "human":
        if not has_display():
            raise ValueError(
                "render_mode='human' needs a display (DISPLAY or WAYLAND_DISPLAY, and MUJOCO_GL not "
                f"egl/osmesa; MUJOCO_GL={os.environ.get('MUJOCO_GL', '(unset)')}): use "
                "render_mode='rgb_array' for frames without one"
            )
        reason = _human_probe()
        if reason is not None:
            raise RenderUnavailableError(
                f"render_mode='human' finds a display but no window opens there "
                f"(MUJOCO_GL=glfw: {reason}); use render_mode='rgb_array', {HOW_TO_GET_ONE}"
            )
    return render_mode


_HUMAN: dict[str, str | None] = {}


def _human_probe() -> str | None:
    """Whether GLFW (which MuJoCo's viewer opens its window with) gives an OpenGL window here, probed once per
    process on Linux (a viewer that cannot start exits the process); ``None`` when it does."""
    if platform.system() in ("Darwin", "Windows"):
        return None
    if "glfw" not in _HUMAN:
        _HUMAN["glfw"] = probe_backend("glfw")
    return _HUMAN["glfw"]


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

    def _init_rendering(self, render_mode: str | None, width: int, height: int, camera: str, control_dt: float) -> None:
        """The render settings; one frame per control step (``metadata["render_fps"]``); ``metadata["render_modes"]``
        lists what this process can serve (no ``human`` without a display)."""
        self.metadata = {
            **self.metadata,
            "render_modes": available_render_modes(),  # type: ignore[has-type]
            "render_fps": int(round(1.0 / control_dt)),
        }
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
        """``rgb_array``: an (H, W, 3) uint8 frame from the env's camera; ``human``: syncs MuJoCo's viewer.

        Raises:
            RenderUnavailableError: ``rgb_array`` with no working OpenGL backend (:func:`offscreen_renderer`).
        """
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = offscreen_renderer(self.model, self._height, self._width)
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
