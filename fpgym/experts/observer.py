"""The PUMA's sensorless normal force from a generalized-momentum observer on a calibrated friction model: what the
torque-split expert's force loop runs on with ``force_feedback="observer"`` (the ``observer`` baseline;
``docs/observer.md``).

At each episode's start :class:`ObserverForce` calibrates the joints' Coulomb and viscous friction and the links'
mass scale on a copy of the episode's plant (:func:`fpgym.experts.calibration.calibrate_episode`: a free-space
excitation through the action interface, measured signals only), then runs the momentum observer
(:class:`fpgym.controllers.momentum_observer.MomentumObserver`) on the measured angles, motor speeds and currents,
and turns its external joint torques into the normal force by the expert's own least-squares fit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from fpgym.controllers.momentum_observer import FrictionFit, MomentumObserver, moving_weights, normal_force
from fpgym.experts.calibration import calibrate_episode
from fpgym.robots.kinematics import LWA
from fpgym.robots.model import RobotParams
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio

OBSERVER_FORCE_LOOP: dict[str, Any] = {
    "observer_gain": 100.0,  # K_O [1/s]: tuned by baselines/tune_observer.py (of 25, 50, 100)
    "observer_coulomb_speed": 0.003,  # [rad/s]: between the plant's measured creep speeds (docs/observer.md)
    "observer_friction_sign": "measured",  # docs/observer.md, "Which speed gives the Coulomb sign"
    "observer_stick_speed": 0.0,  # off: it did not help (docs/observer.md)
    "force_ki": 20.0,  # [1/s]: tuned by baselines/tune_observer.py (of 20–160; the sensorless expert's own)
    "force_kp": 0.5,  # [-]: tuned by baselines/tune_observer.py (third stage)
    "contact_gate_n": 5.0,  # [N]: tuned by baselines/tune_observer.py (third stage; the insertion's e3 max 47 → 22 N)
    "force_integral_max_ns": float("inf"),  # no limit: 0.1 and 1 N·s cost the surface tasks (tune_observer.py)
}
"""The ``force_feedback="observer"`` loop (the ``observer`` baseline): the observer's gain K_O [1/s], the joint speed
over which its Coulomb model reaches ±Fc, tanh(v/this) [rad/s], the speed whose sign that model takes
(``"desired"``: the reference's, ``"measured"``), the joint speed below which a joint is left out of the force's
fit (:func:`~fpgym.controllers.momentum_observer.moving_weights`; 0: never) [rad/s], and the torque-split force
loop's gains and limits on its estimate."""
OBSERVER_OPTIONS = ("observer_gain", "observer_coulomb_speed", "observer_friction_sign", "observer_stick_speed")
"""The options of ``force_feedback="observer"`` that are the observer's (the others are the controller's)."""
FRICTION_SIGNS = ("desired", "measured")


class ObserverForce:
    """The normal force [N] from the momentum observer, per control step (module docstring).

    Args:
        env: the PUMA env (unwrapped; its episode's plant is copied for the calibration at :meth:`start`).
        nominal: the robot's nominal parameters (the model the fit scales).
        observer_gain: K_O [1/s].
        observer_coulomb_speed: tanh(v/this) of the Coulomb model [rad/s, joint side].
        observer_friction_sign: ``"desired"`` or ``"measured"`` (:data:`FRICTION_SIGNS`).
        observer_stick_speed: v_s of :func:`~fpgym.controllers.momentum_observer.moving_weights` [rad/s] (0: off).
        calibrate: ``False``: no calibration, the nominal friction and masses (the negative control of the tests).

    Raises:
        ValueError: an unknown friction sign, or a gain or speed ≤ 0.
    """

    def __init__(
        self,
        env: Any,
        nominal: RobotParams,
        observer_gain: float = OBSERVER_FORCE_LOOP["observer_gain"],
        observer_coulomb_speed: float = OBSERVER_FORCE_LOOP["observer_coulomb_speed"],
        observer_friction_sign: str = OBSERVER_FORCE_LOOP["observer_friction_sign"],
        observer_stick_speed: float = OBSERVER_FORCE_LOOP["observer_stick_speed"],
        calibrate: bool = True,
    ) -> None:
        if observer_friction_sign not in FRICTION_SIGNS:
            raise ValueError(
                f"unknown observer_friction_sign {observer_friction_sign!r}; choose one of {FRICTION_SIGNS}"
            )
        if not observer_gain > 0 or not observer_coulomb_speed > 0:
            raise ValueError(
                f"observer_gain and observer_coulomb_speed must be > 0, got {observer_gain}, {observer_coulomb_speed}"
            )
        self.env, self.nominal = env, nominal
        self.gain, self.coulomb_speed = float(observer_gain), float(observer_coulomb_speed)
        self.desired_sign = observer_friction_sign == "desired"
        self.stick_speed = float(observer_stick_speed)
        self.calibrate = bool(calibrate)
        lay = env.obs_layout
        self._q, self._speed, self._current, self._speed_d = (
            lay[k] for k in ("q", "motor_speed", "current", "motor_speed_d")
        )
        drives = nominal.drives
        self._inv_gear = 1.0 / np.array([d.gear for d in drives])
        self._torque_gain = np.array([d.gear * d.torque_const for d in drives])  # joint torque per A
        self.fit: FrictionFit | None = None
        self.force_n = 0.0

    def nominal_fit(self) -> FrictionFit:
        """The nominal friction and masses as a fit (what the observer runs on without calibration)."""
        drives = self.nominal.drives
        n = len(drives)
        return FrictionFit(
            np.array([d.joint_coulomb for d in drives]),
            np.array([d.joint_damping for d in drives]),
            1.0,
            np.zeros(n),
            0,
        )

    def true_fit(self, draws: dict[str, float]) -> FrictionFit:
        """The episode's true friction and masses as a fit, from its draws (``coulomb_scale`` × the nominal Coulomb
        friction, the nominal viscous friction — not drawn —, ``mass_scale``): what a privileged observer runs on."""
        nominal = self.nominal_fit()
        return FrictionFit(
            nominal.coulomb_nm * draws.get("coulomb_scale", 1.0),
            nominal.viscous_nms,
            float(draws.get("mass_scale", 1.0)),
            nominal.residual_rms_nm,
            0,
        )

    def start(self, obs: np.ndarray, truth: dict[str, float] | None = None) -> None:
        """A new episode at observation ``obs`` (step 0): the calibration (or, given the episode's draws ``truth``,
        its true friction and masses: the privileged observer), then a fresh observer."""
        if truth is not None:
            self.fit = self.true_fit(truth)
        else:
            self.fit = calibrate_episode(self.env, obs) if self.calibrate else self.nominal_fit()
        model = build_pinocchio(self.nominal)
        for i in range(1, model.njoints):  # the links' and tool's inertial parameters × the identified scale
            body = model.inertias[i]
            model.inertias[i] = pin.Inertia(
                body.mass * self.fit.mass_scale, body.lever, body.inertia * self.fit.mass_scale
            )
        self._model, self._data = model, model.createData()
        self._tool = model.getFrameId(TOOL_FRAME)
        self.observer = MomentumObserver(model, self.env.control_dt, self.gain, self.fit, self.coulomb_speed)

    def __call__(self, obs: np.ndarray, force_unit: np.ndarray) -> float:
        """One control step: the observer's update on ``obs`` and the normal force of its estimate along the tool
        force per newton ``force_unit`` (world axes) [N]."""
        q = obs[self._q]
        qd = obs[self._speed] * self._inv_gear
        sign = obs[self._speed_d] * self._inv_gear if self.desired_sign else qd
        r = self.observer.update(q, qd, self._torque_gain * obs[self._current], sign)
        jac = pin.computeFrameJacobian(self._model, self._data, q, self._tool, LWA)
        weights = moving_weights(qd, self.stick_speed) if self.stick_speed > 0.0 else None
        self.force_n = normal_force(r, jac[:3], force_unit, weights)
        return self.force_n


__all__ = ["FRICTION_SIGNS", "OBSERVER_FORCE_LOOP", "OBSERVER_OPTIONS", "ObserverForce"]
