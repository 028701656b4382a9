"""Record episodes to Rerun (extra ``viz``: rerun-sdk 0.41): 3D poses, tool path, contact wrench, time series.

``rerun`` is imported when a recorder is created, never by ``import fpgym`` or ``import fpgym.wrappers``.
"""

from __future__ import annotations

import numbers
import os
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

FORCE_SCALE_M_PER_N = 1.5e-3  # arrow length per newton, as in the rendered frames


class RerunRecorder(gym.Wrapper):
    """Logs an fpgym env to a Rerun recording.

    Entities (under ``prefix``): ``world/bodies/<name>`` (a ``Transform3D`` per MuJoCo body),
    ``world/arm`` (line strip through the body origins), ``world/reference_path`` (static), ``world/tool_path``
    (the TCP so far), ``world/contact_force`` (``Arrows3D`` of the force exerted by the tool on the workpiece),
    ``world/workpiece`` (its boxes; its cylinders under ``world/workpiece/cylinders``); time series
    ``signals/<key>`` for every scalar ``info`` key (errors, forces, reward terms, ...) and its per-joint arrays
    (``signals/joint_err_deg/j1`` ...), ``motor/current/j<i>`` (armature currents) and ``phase`` (task phase / FSM
    state, as text on change and as its index). Timelines: ``sim_time`` (seconds) and ``step``.

    Args:
        env: an fpgym env.
        path: write the recording to this ``.rrd`` file; ``None`` with ``spawn=False`` logs to ``recording``.
        every: log every ``every``-th step (the env runs at 1 kHz; 10 gives 100 Hz).
        prefix: entity-path prefix, e.g. one per episode or policy.
        recording: an existing ``rerun.RecordingStream`` to log into (shared by several recorders).
        spawn: open a live viewer instead of a file.

    A file it writes is compacted when the recorder is closed (``rerun rrd optimize``: one chunk per logged step
    and entity becomes a few per entity).
    """

    def __init__(
        self,
        env: gym.Env,
        path: str | None = None,
        every: int = 10,
        prefix: str = "",
        recording: Any = None,
        spawn: bool = False,
    ) -> None:
        super().__init__(env)
        from fpgym.extras import require

        require("viz", "rerun", what="a Rerun recording")
        import rerun as rr

        self._rr = rr
        self._owns_file = False
        self._path_rrd = path
        if recording is None:
            recording = rr.RecordingStream("fpgym")
            if spawn:
                recording.spawn()
            elif path is not None:
                recording.save(path)
                self._owns_file = True
        self.recording = recording
        self.every = max(1, int(every))
        self.prefix = prefix.strip("/")
        self._step = 0
        self._phase: Any = None
        self._tool_path: list[np.ndarray] = []

    def _path(self, name: str) -> str:
        return f"{self.prefix}/{name}" if self.prefix else name

    def _log_static(self) -> None:
        rr, rec, base = self._rr, self.recording, self.env.unwrapped
        if len(base.path_points):
            rec.log(
                self._path("world/reference_path"),
                rr.LineStrips3D([base.path_points], colors=[[30, 200, 80]]),
                static=True,
            )
        model, data = base.model, base.data
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "workpiece")
        kinds = {
            kind: [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_type[g] == kind]
            for kind in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER)
        }
        boxes, cylinders = kinds[mujoco.mjtGeom.mjGEOM_BOX], kinds[mujoco.mjtGeom.mjGEOM_CYLINDER]
        if boxes:  # the workpiece (a plate, or the block with the hole) at the start of the episode
            rec.log(
                self._path("world/workpiece"),
                rr.Boxes3D(
                    centers=data.geom_xpos[boxes],
                    half_sizes=model.geom_size[boxes],
                    quaternions=self._quats(boxes),
                    colors=[[140, 150, 170]],
                ),
                static=True,
            )
        if cylinders:  # a curved workpiece (its axis along the geom's z, as Rerun's)
            rec.log(
                self._path("world/workpiece/cylinders"),
                rr.Cylinders3D(
                    lengths=2 * model.geom_size[cylinders, 1],
                    radii=model.geom_size[cylinders, 0],
                    centers=data.geom_xpos[cylinders],
                    quaternions=self._quats(cylinders),
                    colors=[[140, 150, 170]],
                ),
                static=True,
            )

    def _quats(self, geoms: list[int]) -> list[Any]:
        """The geoms' orientations (Rerun quaternions, xyzw)."""
        quats = []
        for g in geoms:
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, self.env.unwrapped.data.geom_xmat[g])
            quats.append(self._rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]]))
        return quats

    def _log_state(self, info: dict[str, Any], obs: np.ndarray) -> None:
        rr, rec, base = self._rr, self.recording, self.env.unwrapped
        model, data = base.model, base.data
        rec.set_time("sim_time", duration=float(data.time))
        rec.set_time("step", sequence=self._step)
        for b in range(1, model.nbody):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
            rec.log(
                self._path(f"world/bodies/{name}"),
                rr.Transform3D(translation=data.xpos[b], mat3x3=data.xmat[b].reshape(3, 3)),
            )
        rec.log(self._path("world/arm"), rr.LineStrips3D([data.xpos[1:]], colors=[[230, 140, 40]]))
        plant = getattr(base, "plant", None)
        if plant is not None:
            self._tool_path.append(plant.tcp_position().copy())
            rec.log(
                self._path("world/tool_path"), rr.LineStrips3D([np.array(self._tool_path)], colors=[[60, 120, 230]])
            )
            force, normal, _ = plant.contact_force()
            if normal > 0:
                rec.log(
                    self._path("world/contact_force"),
                    rr.Arrows3D(
                        origins=[plant.contact_point()], vectors=[FORCE_SCALE_M_PER_N * force], colors=[[240, 40, 30]]
                    ),
                )
            else:
                rec.log(self._path("world/contact_force"), rr.Clear(recursive=False))
            for j, current in enumerate(getattr(plant, "current", ())):  # DC-motor plants only
                rec.log(self._path(f"motor/current/j{j + 1}"), rr.Scalars(float(current)))
        for key, value in info.items():
            if isinstance(value, (bool, np.bool_)):
                rec.log(self._path(f"signals/{key}"), rr.Scalars(float(value)))
            elif isinstance(value, numbers.Real):
                if np.isfinite(value):
                    rec.log(self._path(f"signals/{key}"), rr.Scalars(float(value)))
            elif isinstance(value, np.ndarray) and value.ndim == 1 and value.size <= 12:
                for j, v in enumerate(value):
                    rec.log(self._path(f"signals/{key}/j{j + 1}"), rr.Scalars(float(v)))
        phase = info.get("phase")
        if phase is not None and phase != self._phase:
            rec.log(self._path("phase"), rr.TextLog(f"phase: {phase}"))
            self._phase = phase

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._step, self._phase, self._tool_path = 0, None, []
        self._log_static()
        self._log_state(info, obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._step += 1
        if self._step % self.every == 0 or terminated or truncated:
            self._log_state(info, obs)
        if terminated or truncated:
            self.recording.flush()
        return obs, reward, terminated, truncated, info

    def close(self) -> None:
        """Flushes the recording; a file this recorder writes (``path``) is closed and compacted
        (:func:`optimize_rrd`)."""
        self.recording.flush()
        if self._owns_file:
            self.recording.disconnect()
            optimize_rrd(self._path_rrd)
            self._owns_file = False
        super().close()


def rerun_command() -> list[str]:
    """The ``rerun`` CLI that ships with rerun-sdk: the executable beside this Python if there is one (a venv's
    ``bin/``), else on ``PATH``, else ``python -m rerun``."""
    import shutil
    import sys

    exe = shutil.which("rerun", path=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    return [exe] if exe else [sys.executable, "-m", "rerun"]


def optimize_rrd(path: str) -> bool:
    """Compacts a written ``.rrd`` file in place — its many small chunks (one per logged step and entity) merged
    into few (``rerun rrd optimize``, the CLI that ships with rerun-sdk). Returns whether it did; on a failure the
    file is left as written."""
    import subprocess

    tmp = path + ".optimized"
    proc = subprocess.run(
        [*rerun_command(), "rrd", "optimize", path, "-o", tmp], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0 or not os.path.isfile(tmp):
        if os.path.exists(tmp):
            os.remove(tmp)
        return False
    os.replace(tmp, path)
    return True
