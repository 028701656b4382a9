"""Rendering never aborts the process (issue 24, item 3): the OpenGL backend is picked by a probe in a child Python
(:mod:`fpgym.rendering`), no backend is a :class:`~fpgym.rendering.RenderUnavailableError`, ``human`` without a
display is a ``ValueError`` at ``gym.make``, and ``check_env`` passes on every id with its render check.

The end-to-end tests run a child Python with a scrubbed environment — no ``DISPLAY``, ``WAYLAND_DISPLAY``,
``MUJOCO_GL``, ``PYOPENGL_PLATFORM`` (this test process has ``MUJOCO_GL=egl`` from conftest) — and check its exit
status and stderr: a process abort (``SIGABRT``, ``libc++abi``) or a viewer's exit fails them.
"""

from __future__ import annotations

import os
import subprocess
import sys

import mujoco
import pytest
from conftest import ENV_IDS, REPO, short_kwargs

from fpgym import rendering
from fpgym.rendering import RenderUnavailableError

SCRUBBED = ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM", "MUJOCO_EGL_DEVICE_ID")
"""What decides the OpenGL backend, removed from the child's environment."""

ABORT_MARKS = ("Aborted", "libc++abi", "core dumped", "could not initialize GLFW")


def run_child(code: str, timeout_s: float = 300.0, **env: str) -> subprocess.CompletedProcess:
    """``python -c code`` in a headless environment (the worktree's fpgym first), plus ``env``."""
    environ = {k: v for k, v in os.environ.items() if k not in SCRUBBED}
    environ["PYTHONPATH"] = os.pathsep.join([str(REPO)] + [p for p in [os.environ.get("PYTHONPATH")] if p])
    environ.update(env)
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout_s, env=environ, cwd=str(REPO)
    )


def assert_no_abort(child: subprocess.CompletedProcess) -> None:
    """The child ended by itself with status 0 and said nothing of an abort."""
    assert child.returncode == 0, f"status {child.returncode}\nstdout: {child.stdout}\nstderr: {child.stderr}"
    for mark in ABORT_MARKS:
        assert mark not in child.stderr, child.stderr


RENDER_TWICE = """
import os, gymnasium as gym, fpgym
from fpgym.rendering import RenderUnavailableError
env = gym.make("fpgym/PumaPolish-v0", render_mode="rgb_array", width=64, height=48, duration_s=0.4, ramp_s=0.1)
env.reset(seed=0)
env.step(env.action_space.sample())
print("GL before", os.environ.get("MUJOCO_GL"))
for _ in range(2):
    try:
        frame = env.render()
        print("FRAME", *frame.shape, frame.dtype, int(frame.max()))
    except RenderUnavailableError as exc:
        print("ERROR", exc)
print("GL after", os.environ.get("MUJOCO_GL"))
env.close()
"""


def _outcomes(stdout: str) -> list[str]:
    return [line for line in stdout.splitlines() if line.startswith(("FRAME", "ERROR"))]


def test_rgb_array_without_display_gives_a_frame_or_an_exception():
    """No display, no ``MUJOCO_GL``: two frames of the right shape, or twice the same error naming how to get
    OpenGL; the probe runs at the first frame, not at import or construction. ``gym.make`` imported MuJoCo
    before the pick (its GL module then chose GLFW), so a frame also shows that the pick reaches MuJoCo."""
    child = run_child(RENDER_TWICE)
    assert_no_abort(child)
    outcomes = _outcomes(child.stdout)
    assert len(outcomes) == 2, child.stdout
    assert "GL before None" in child.stdout  # import, make, reset and step chose nothing
    if outcomes[0].startswith("FRAME"):
        assert outcomes == ["FRAME 48 64 3 uint8 " + outcomes[0].split()[-1]] * 2
        assert int(outcomes[0].split()[-1]) > 0  # not a black frame
        assert "GL after egl" in child.stdout or "GL after osmesa" in child.stdout
    else:
        assert outcomes[0] == outcomes[1] and "MUJOCO_GL=egl" in outcomes[0] and "osmesa" in outcomes[0]


@pytest.mark.slow  # a child process per backend
def test_user_backend_that_cannot_work_is_an_exception_twice():
    """``MUJOCO_GL=glfw`` with no display (MuJoCo's ``FatalError``, then an abort, before): the user's choice is
    kept (nothing else tried) and both attempts raise the error with the advice."""
    child = run_child(RENDER_TWICE, MUJOCO_GL="glfw")
    assert_no_abort(child)
    outcomes = _outcomes(child.stdout)
    assert len(outcomes) == 2 and outcomes[0] == outcomes[1], child.stdout
    assert outcomes[0].startswith("ERROR no OpenGL"), outcomes[0]
    assert "MUJOCO_GL=glfw, which you set, fails" in outcomes[0] and "MUJOCO_GL=egl" in outcomes[0]
    assert "GL after glfw" in child.stdout


@pytest.mark.slow  # a child process per backend
def test_no_backend_at_all_is_an_exception_naming_each():
    """With PyOpenGL pinned to a platform neither EGL nor OSMesa accepts, both fail in their probes: one error
    naming both, twice, no abort."""
    child = run_child(RENDER_TWICE, PYOPENGL_PLATFORM="nowhere")
    assert_no_abort(child)
    outcomes = _outcomes(child.stdout)
    assert len(outcomes) == 2 and outcomes[0] == outcomes[1], child.stdout
    assert "MUJOCO_GL=egl fails" in outcomes[0] and "MUJOCO_GL=osmesa fails" in outcomes[0], outcomes[0]
    assert "apt install libosmesa6" in outcomes[0] and "GL after None" in child.stdout


MAKE_HUMAN = """
import gymnasium as gym, fpgym
from fpgym.rendering import RenderUnavailableError
try:
    gym.make("fpgym/PumaPolish-v0", render_mode="human")
except (ValueError, RenderUnavailableError) as exc:
    print(type(exc).__name__, exc)
else:
    print("MADE")
"""


@pytest.mark.slow  # a child process per backend
@pytest.mark.parametrize(
    "env",
    [{}, {"DISPLAY": ":0", "MUJOCO_GL": "egl"}, {"MUJOCO_GL": "osmesa"}],
    ids=["no-display", "display-but-egl", "osmesa"],
)
def test_human_without_display_is_a_value_error_at_make(env):
    child = run_child(MAKE_HUMAN, **env)
    assert_no_abort(child)
    assert child.stdout.startswith("ValueError render_mode='human' needs a display"), child.stdout
    assert "render_mode='rgb_array'" in child.stdout


@pytest.mark.slow  # a child process per backend
def test_human_with_a_display_that_opens_no_window_is_an_exception_at_make():
    """``DISPLAY`` names no X server: the viewer would exit the process; the window is probed at construction."""
    child = run_child(MAKE_HUMAN, DISPLAY=":77")
    assert_no_abort(child)
    assert child.stdout.startswith("RenderUnavailableError render_mode='human' finds a display but no window"), (
        child.stdout
    )


CHECK_EVERY_ID = """
import sys, gymnasium as gym, fpgym
from gymnasium.utils.env_checker import check_env
for env_id, kwargs in {cases!r}:
    env = gym.make(env_id, width=64, height=48, **kwargs)
    assert env.unwrapped.metadata["render_modes"] == ["rgb_array"], env.unwrapped.metadata
    check_env(env.unwrapped)
    env.close()
    print("CHECKED", env_id, flush=True)
"""


@pytest.mark.slow  # check_env renders every id
def test_check_env_with_its_render_check_passes_on_every_id_without_display():
    """``check_env(env.unwrapped)`` with the default ``skip_render_check=False`` makes an env of every instance
    render mode and renders it: only ``rgb_array`` is offered without a display, and it renders."""
    cases = [(env_id, short_kwargs(env_id)) for env_id in ENV_IDS]
    child = run_child(CHECK_EVERY_ID.format(cases=cases), timeout_s=900.0)
    assert_no_abort(child)
    assert [line.split()[1] for line in child.stdout.splitlines() if line.startswith("CHECKED")] == ENV_IDS


# ------------------------------------------------------------ the parts, in this process (no OpenGL touched)
def test_has_display():
    assert not rendering.has_display({}, "Linux")
    assert rendering.has_display({"DISPLAY": ":0"}, "Linux")
    assert rendering.has_display({"WAYLAND_DISPLAY": "wayland-0"}, "Linux")
    assert not rendering.has_display({"DISPLAY": ":0", "MUJOCO_GL": "EGL "}, "Linux")
    assert not rendering.has_display({"DISPLAY": ":0", "MUJOCO_GL": "osmesa"}, "Linux")
    assert not rendering.has_display({"MUJOCO_GL": "disable"}, "Darwin")
    assert rendering.has_display({}, "Darwin")


def test_backend_candidates_order():
    assert rendering.backend_candidates({}, "Linux") == ["egl", "osmesa"]
    assert rendering.backend_candidates({"DISPLAY": ":1"}, "Linux") == ["glfw", "egl", "osmesa"]
    assert rendering.backend_candidates({"MUJOCO_GL": " OSMesa", "DISPLAY": ":1"}, "Linux") == ["osmesa"]
    assert rendering.backend_candidates({"MUJOCO_GL": ""}, "Linux") == ["egl", "osmesa"]  # empty is unset
    assert rendering.backend_candidates({}, "Darwin") == [""]


@pytest.mark.skipif(sys.platform != "linux", reason="a display is assumed elsewhere")
def test_available_render_modes():
    assert rendering.available_render_modes({}) == ["rgb_array"]
    assert rendering.available_render_modes({"DISPLAY": ":0", "WAYLAND_DISPLAY": "w"}) == ["rgb_array", "human"]


def test_choose_backend_takes_the_first_that_works_and_otherwise_names_each():
    tried = []

    def probe(backend: str) -> str | None:
        tried.append(backend)
        return None if backend == "osmesa" else f"{backend} broken"

    assert rendering.choose_backend(["glfw", "egl", "osmesa"], probe, user_set=False) == "osmesa"
    assert tried == ["glfw", "egl", "osmesa"]
    with pytest.raises(
        RenderUnavailableError,
        match="MUJOCO_GL=glfw fails: glfw broken; MUJOCO_GL=egl fails: egl "
        "broken.*MUJOCO_GL=egl.*MUJOCO_GL=osmesa.*a display",
    ):
        rendering.choose_backend(["glfw", "egl"], probe, user_set=False)
    with pytest.raises(RenderUnavailableError, match="MUJOCO_GL=egl, which you set, fails"):
        rendering.choose_backend(["egl"], probe, user_set=True)
    assert issubclass(RenderUnavailableError, RuntimeError)


def test_a_missing_library_is_ruled_out_without_a_child(monkeypatch):
    monkeypatch.setattr(rendering.ctypes.util, "find_library", lambda name: None)

    def no_child(*args, **kwargs):
        raise AssertionError("a probe ran a child for a backend whose library is absent")

    monkeypatch.setattr(rendering.subprocess, "run", no_child)
    assert rendering.probe_backend("osmesa") == "libOSMesa not found"
    assert rendering.probe_backend("egl") == "libEGL not found"


def test_a_failure_in_this_process_is_raised_again_without_touching_opengl(monkeypatch):
    """After OpenGL failed here, MuJoCo would abort on the next context: the next attempt must not make one."""
    backend = rendering._Backend()
    backend.chosen = "egl"  # as if probed
    monkeypatch.setattr(rendering, "_BACKEND", backend)
    calls = []

    def failing_renderer(*args):
        calls.append(args)
        raise mujoco.FatalError("an OpenGL platform library has not been loaded into this process")

    monkeypatch.setattr(rendering.mujoco, "Renderer", failing_renderer)
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    for _ in range(2):
        with pytest.raises(
            RenderUnavailableError,
            match="OpenGL failed in this process with MUJOCO_GL=egl "
            r"\(FatalError: an OpenGL platform.*MUJOCO_GL=osmesa",
        ):
            rendering.offscreen_renderer(model, 4, 4)
    assert len(calls) == 1


def test_a_frame_too_large_is_not_an_opengl_failure(monkeypatch):
    """MuJoCo's ``ValueError`` for a frame above the offscreen buffer is the caller's: it passes through and
    leaves the backend usable."""
    backend = rendering._Backend()
    backend.chosen = "egl"
    monkeypatch.setattr(rendering, "_BACKEND", backend)

    def too_large(*args):
        raise ValueError("Image width 9999 > framebuffer width 640.")

    monkeypatch.setattr(rendering.mujoco, "Renderer", too_large)
    with pytest.raises(ValueError, match="framebuffer width"):
        rendering.offscreen_renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 4, 9999)
    assert backend.error is None
