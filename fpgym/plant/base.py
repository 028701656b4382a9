"""What every fpgym plant shares: the compiled scene, ids and sensor addresses, the ground-truth contact
signals (from MuJoCo sensors computed inside ``mj_step``: the instantaneous net contact force, and its samples at
every physics step of the last control period, which MuJoCo keeps in ``mjData.history``), the workpiece's
reference frame, and the divergence checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from fpgym.plant.kernels import period_mean
from fpgym.robots.mjcf import FT_SITE, TCP_SITE, TOOL_BODY, TOOL_TIP_GEOM
from fpgym.robots.model import RobotParams

_ZERO3 = np.zeros(3)


_WARNINGS = tuple(w for name, w in mujoco.mjtWarning.__members__.items() if name != "mjNWARNING")


@dataclass(frozen=True)
class PlantViews:
    """Views into a plant's ``mjData`` (made once: MuJoCo never moves its buffers) for compiled per-period passes.

    Attributes:
        period_force: the contact force at every physics step of the last period (MuJoCo's sensor history, n × 3).
        workpiece_axis: the workpiece's outward normal (world).
        contact_force, contact_pos: the contact sensor at the last physics step: net force, point (world).
        tcp: the TCP position (world).
        xaxis, xanchor: the joints' axes and anchors (world).
        qpos, qvel, act: MuJoCo's state.
        period_out: where the period's mean force (3) and its normal component are written.
    """

    period_force: np.ndarray
    workpiece_axis: np.ndarray
    contact_force: np.ndarray
    contact_pos: np.ndarray
    tcp: np.ndarray
    xaxis: np.ndarray
    xanchor: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    period_out: np.ndarray


class ScenePlant:
    """Base of the robot plants: a compiled scene whose first ``robot.dof`` dofs are the arm's joints.

    Args:
        robot: the robot parameter set.
        model: the compiled scene (with the sensors ``ft_force``, ``ft_torque``, ``tcp_pos``, ``tool_contact``,
            ``tool_contact_period`` — the latter with one history sample per physics step of a control period —
            and the site ``workpiece_top``).
        max_contact_force_n: a normal force above this counts as divergence [N].
        step_s: simulated time per control step [s].
    """

    def __init__(self, robot: RobotParams, model: mujoco.MjModel, max_contact_force_n: float, step_s: float) -> None:
        self.robot = robot
        self.model = model
        self.data = mujoco.MjData(model)
        self.dof = robot.dof
        self.max_contact_force_n = float(max_contact_force_n)
        m = model
        self.tcp_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
        self.ft_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, FT_SITE)
        self.tool_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, TOOL_BODY)
        self.tool_force = self.data.xfrc_applied[self.tool_body, :3]  # a view: force applied at the tool [N]
        self.workpiece_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "workpiece_top")
        self.workpiece_body = int(m.site_bodyid[self.workpiece_site])
        self._wp_pose0 = (m.body_pos[self.workpiece_body].copy(), m.body_quat[self.workpiece_body].copy())
        self.tip_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, TOOL_TIP_GEOM)
        sensor_adr = {
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i): int(m.sensor_adr[i]) for i in range(m.nsensor)
        }
        self._ft_adr = sensor_adr["ft_force"]  # ft_force (3) then ft_torque (3)
        self._tcp_adr = sensor_adr["tcp_pos"]
        self._contact_adr = sensor_adr["tool_contact"]  # force (3), pos (3)
        if sensor_adr["ft_torque"] != self._ft_adr + 3:
            raise ValueError("the scene must declare ft_torque right after ft_force")
        period = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "tool_contact_period")
        self.period_samples = int(m.sensor_history[period][0])
        adr = int(m.sensor_historyadr[period]) + 2  # the block: 2 header values, n sample times, n × 3 samples
        n = self.period_samples
        self._period_times = self.data.history[adr : adr + n]
        self._period_force = self.data.history[adr + n : adr + 4 * n].reshape(n, 3)
        self._period_out = np.zeros(4)  # the period's mean force (3) and its normal component, written in place
        # views into mjData, made once (MuJoCo never moves its buffers): a view costs as much as the arithmetic
        d, sd = self.data, self.data.sensordata
        self._tcp_view = sd[self._tcp_adr : self._tcp_adr + 3]
        self._contact_view = sd[self._contact_adr : self._contact_adr + 3]
        self._wp_pos = d.site_xpos[self.workpiece_site]
        self._wp_axis = d.site_xmat[self.workpiece_site].reshape(3, 3)[:, 2]
        self._qpos_view = d.qpos[: self.dof]
        self._contact_pos_view = sd[self._contact_adr + 3 : self._contact_adr + 6]
        self._warn_counts = d.warning.number  # a view: MuJoCo's warning counters
        self.views = PlantViews(
            self._period_force,
            self._wp_axis,
            self._contact_view,
            self._contact_pos_view,
            self._tcp_view,
            d.xaxis,
            d.xanchor,
            d.qpos,
            d.qvel,
            d.act,
            self._period_out,
        )
        self._warn0 = np.zeros(len(_WARNINGS), dtype=np.int64)
        self._warn_bytes = b""
        self._t_expected = 0.0
        self._step_s = float(step_s)

    def mark_healthy(self) -> None:
        """Takes the current warning counts and time as the baseline of :meth:`divergence`."""
        counts = self._warn_counts
        self._warn0[:] = [counts[int(w)] for w in _WARNINGS]
        self._warn_bytes = counts.tobytes()
        self._t_expected = float(self.data.time)

    @property
    def time_s(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    @property
    def q(self) -> np.ndarray:
        """Encoder: joint angles α [rad] (a view)."""
        return self._qpos_view

    def tcp_position(self) -> np.ndarray:
        """TCP position in the world [m] (``framepos`` sensor, the start of the last physics step; a view)."""
        return self._tcp_view

    # --------------------------------------------------------------- contact
    def contact_force(self) -> tuple[np.ndarray, float, np.ndarray]:
        """Ground-truth tool–workpiece interaction (for scoring only; the instant of MuJoCo's last ``mj_step``
        computation: the start of the last physics step).

        From MuJoCo's ``contact`` sensor (``reduce="netforce"``): the net force exerted BY the tool tip ON the
        workpiece in world axes and the point it acts at, computed inside ``mj_step``.

        Returns:
            ``(f_world, normal_n, tau_ext)``: that force [N], its component along the workpiece's inward normal
            (−z: the top face is horizontal) [N], and the joint torques it loads the joints with, ``J_cᵀ f`` at
            the contact point [N·m].
        """
        sd = self.data.sensordata
        a = self._contact_adr
        tau = np.zeros(self.model.nv)
        f = sd[a : a + 3].copy()
        if sd[a + 2] == 0.0 and sd[a] == 0.0 and sd[a + 1] == 0.0:  # in contact, the first test decides
            return f, 0.0, tau[: self.dof]
        mujoco.mj_applyFT(self.model, self.data, f, _ZERO3, sd[a + 3 : a + 6], self.tool_body, tau)
        return f, -float(f[2]), tau[: self.dof]

    def period_force(self) -> tuple[np.ndarray, float, int]:
        """The net force exerted by the tool on the workpiece (world) at every physics step of the last control
        period, averaged (a view, overwritten next period: copy to keep), its component along the workpiece's
        inward normal [N], and the number of those steps in contact (``(zeros, 0, 0)`` after a reset). MuJoCo
        records the ``tool_contact_period`` sensor's samples itself (``mjData.history``), so this is one compiled
        pass over them (:func:`fpgym.plant.kernels.period_mean`)."""
        out = self._period_out
        steps = period_mean(self._period_force, self._wp_axis, out)
        return out[:3], float(out[3]), steps

    def period_force_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The samples behind :meth:`period_force`, in time order: the instants (the start of each physics step
        of the last control period) [s] and the net contact force at each, world [N] (copies)."""
        order = np.argsort(self._period_times)
        return self._period_times[order].copy(), self._period_force[order].copy()

    def place_workpiece_top(self, offset_m: float, tilt_rad: float = 0.0, pivot: np.ndarray | None = None) -> None:
        """The workpiece body's pose for an episode, from its compiled one: raised by ``offset_m`` [m], then
        turned by ``tilt_rad`` about the world x axis through ``pivot`` (raised with it; default: the body's
        origin) — a surface through the pivot rising ``tan θ`` per metre along +y. Call before the reset's
        ``mj_forward``."""
        m, body = self.model, self.workpiece_body
        pos0, quat0 = self._wp_pose0
        pos = pos0 + np.array([0.0, 0.0, offset_m])
        if tilt_rad == 0.0:
            m.body_pos[body], m.body_quat[body] = pos, quat0
            return
        c, s = math.cos(tilt_rad), math.sin(tilt_rad)
        rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        p = pos if pivot is None else np.asarray(pivot, dtype=float) + np.array([0.0, 0.0, offset_m])
        m.body_pos[body] = p + rot @ (pos - p)
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, np.array([math.cos(tilt_rad / 2), math.sin(tilt_rad / 2), 0.0, 0.0]), quat0)
        m.body_quat[body] = quat

    def shape_workpiece(self, size: tuple[float, ...], pos: tuple[float, ...], site_pos: tuple[float, ...]) -> None:
        """The ``workpiece_top`` geom's size and position in its body and the ``workpiece_top`` site's position, for
        an episode (:meth:`fpgym.tasks.base.Task.shape`), with the bounding sphere and box that MuJoCo's collision
        test reads, as its compiler computes them (primitive geoms); the geom's and the site's poses are then computed
        from their own positions (the compiler's shortcut of placing them at their body's frame or centre of mass is
        turned off). Call before the reset's ``mj_forward``."""
        m = self.model
        geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "workpiece_top")
        a, b, c = (float(x) for x in size)
        g = mujoco.mjtGeom
        half, bound = {
            int(g.mjGEOM_SPHERE): ((a, a, a), a),
            int(g.mjGEOM_CAPSULE): ((a, a, a + b), a + b),
            int(g.mjGEOM_CYLINDER): ((a, a, b), math.hypot(a, b)),
            int(g.mjGEOM_ELLIPSOID): ((a, b, c), max(a, b, c)),
            int(g.mjGEOM_BOX): ((a, b, c), math.sqrt(a * a + b * b + c * c)),
        }[int(m.geom_type[geom])]
        m.geom_size[geom], m.geom_pos[geom], m.site_pos[self.workpiece_site] = (a, b, c), pos, site_pos
        m.geom_aabb[geom], m.geom_rbound[geom] = (0.0, 0.0, 0.0, *half), bound
        m.geom_sameframe[geom] = m.site_sameframe[self.workpiece_site] = 0  # mjSAMEFRAME_NONE

    def workpiece_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The workpiece's reference point (centre of its top face / of the hole's mouth) and its outward normal
        (the hole's axis), world [m] (ground truth; views)."""
        return self._wp_pos, self._wp_axis

    def touching(self) -> bool:
        """The tool touches the workpiece at the last computed instant (the contact sensor's force is not zero)."""
        fx, fy, fz = self._contact_view.tolist()
        return fz != 0.0 or fx != 0.0 or fy != 0.0

    def contact_point(self) -> np.ndarray:
        """Where the net contact force acts (world) [m]; meaningful only while in contact."""
        return self._contact_pos_view.copy()

    def wrist_wrench(self) -> np.ndarray:
        """Wrist force/torque sensor (MuJoCo force + torque on the flange site, site frame) [N, N·m]."""
        return self.data.sensordata[self._ft_adr : self._ft_adr + 6].copy()

    # ------------------------------------------------------------ divergence
    def divergence(self, normal_force_n: float) -> str | None:
        """Why the simulation can no longer be trusted, or ``None``.

        MuJoCo itself checks positions, velocities and accelerations every step; on a bad (NaN, huge) value it
        warns and resets the data. So: a new MuJoCo warning (bad QPOS/QVEL/QACC, constraint or contact buffer
        full, ...), the time not where it should be (a reset), or a runaway contact force.
        """
        d = self.data
        counts = self._warn_counts
        if counts.tobytes() != self._warn_bytes:
            names = [w.name for k, w in enumerate(_WARNINGS) if counts[int(w)] > self._warn0[k]]
            return f"MuJoCo warning {', '.join(names) or 'count changed'}"
        time_s = d.time
        if not math.isfinite(time_s) or time_s < self._t_expected - 1e-9:
            return "simulation was reset by MuJoCo"
        if normal_force_n > self.max_contact_force_n:
            return f"contact force {normal_force_n:.0f} N above {self.max_contact_force_n:.0f} N"
        return None
