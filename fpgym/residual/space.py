"""Residual spaces: what correction a classical controller lets a residual policy make, in its own units
(docs/residual.md, "Residual spaces").

An expert offers its spaces (:class:`fpgym.residual.corrector.Correctable`), the first its default: the PUMA experts
:data:`PUMA_ACTION_SPACE`; the IRB140 expert :data:`SURFACE_SPACE` or :data:`INSERT_SPACE` (its own terms), then
:data:`IRB140_ACTION_SPACE`. Their authorities are the defaults table's (:data:`fpgym.residual.defaults.AUTHORITY`).
"""

from __future__ import annotations

from dataclasses import dataclass

from fpgym.residual.defaults import AUTHORITY


@dataclass(frozen=True)
class ResidualSpace:
    """A correction a classical controller lets a residual policy make (:class:`fpgym.residual.wrapper.Residual`;
    docs/residual.md, "Residual spaces").

    The policy's ``a ∈ [-1, 1]ⁿ`` becomes the correction ``c = scale · a · units`` (per dimension, in the unit its
    name carries), which the controller applies (:meth:`fpgym.residual.corrector.Correctable.act`).

    Attributes:
        name: what ``Residual(space=...)`` calls it.
        dims: one name per dimension, with its unit (``"force_setpoint_n"``, ``"axial_offset_m"``).
        units: the correction of ``a = 1`` at ``scale = 1``, per dimension [the dimension's unit].
        default_scale: the authority ``Residual`` and ``train.py`` use unless told (measured: uniform random
            residuals at it keep the expert's success on the ``train`` level; tests/residual/test_residual_space.py).
        max_scale: the largest authority accepted.
        additive: the correction is added to the env's action and clipped (``clip(expert(obs) + c, −1, 1)``): a
            correction of the controller's output, not of its terms.
    """

    name: str
    dims: tuple[str, ...]
    units: tuple[float, ...]
    default_scale: float
    max_scale: float
    additive: bool = False

    @property
    def size(self) -> int:
        """The number of dimensions."""
        return len(self.dims)


ACTION = "action"
"""The name of every expert's additive space: a correction of its normalised action."""


def action_space(n: int, default_scale: float, max_scale: float, what: str = "a") -> ResidualSpace:
    """The additive residual space over an ``n``-dimensional normalised action (the authorities of
    :data:`fpgym.residual.defaults.AUTHORITY`: at ``max_scale`` 2 ``clip(expert + 2a)`` reaches every action)."""
    return ResidualSpace(ACTION, tuple(f"{what}{i}" for i in range(n)), (1.0,) * n, default_scale, max_scale, True)


PUMA_ACTION_SPACE = action_space(6, *AUTHORITY["puma.action"], what="u")
"""The PUMA experts' residual space: ``"action"`` — the six normalised amplifier inputs (a = 1 at scale 1 is the
full ±100 V range; its authorities: :data:`~fpgym.residual.defaults.AUTHORITY` ``"puma.action"``)."""


PUMA_TASK_SPACE = ResidualSpace("task", ("force_setpoint_n", "axial_offset_m"), (5.0, 1e-3), *AUTHORITY["puma.task"])
"""The PUMA experts' residual space in their own terms, per control step: a correction of the force set point
(±5 N at scale 1; applied where the force loop runs, with the desired joint torques of the corrected force) and an
offset of the planned position along the force direction — into the workpiece, the hole's axis on the insertion —
(±1 mm at scale 1, the ``train`` level's range of the workpiece's unknown offset), sent to the joint reference by
the controller model's position Jacobian (least squares). What the base lacks on the insertion: the hole's bottom
is up to 1 mm below the plan, and the planned force ramp rises while the peg is still in the air (docs/residual.md,
"Residual spaces"). Its authorities: ``"puma.task"``."""

SURFACE_SPACE = ResidualSpace(
    "task", ("force_setpoint_n", "axial_offset_m", "axial_gain_log2"), (0.25, 1e-4, 0.5), *AUTHORITY["irb140.surface"]
)
"""The IRB140 expert's residual space on the surface tasks (polish, deburr), in its own terms, per link period:
a correction of the force set point along the tool axis (±0.25 N at scale 1, a sixth of the 1.5 N set point), a
position offset along the tool axis added to the force law's displacement (±0.1 mm: 0.36 N on the stiffest
``test`` workpiece) and the force law's axial gains multiplied by 2^(±0.5) (the schedule the privileged controller
applies from the true stiffness; ×½ helps most on the ``test`` level's stiff workpieces, measured). Its
authorities: ``"irb140.surface"`` (uniform random residuals at the default keep the expert's success on the
``train`` level; the gain is the sensitive dimension: random gains of 2^±1 alone fail a quarter of Irb140Polish's
episodes; docs/residual.md, "Residual spaces")."""
SURFACE_FEED_SPACE = ResidualSpace(
    "task-feed",
    (*SURFACE_SPACE.dims, "feed_offset_m"),
    (*SURFACE_SPACE.units, 5e-4),
    *AUTHORITY["irb140.feed"],
)
"""The IRB140 expert's surface space with a handle along the feed (``"task-feed"``): :data:`SURFACE_SPACE`'s three
dimensions and an offset of the commanded position along the path's feed direction (±0.5 mm at scale 1), from the
start of the task motion to the end of the episode — what the base lacks where it fails: on stiff, high-friction
workpieces (``ood-far``) it stalls short of the path's end and the episode times out (docs/learning.md). Its
authorities: ``"irb140.feed"``."""
INSERT_SPACE = ResidualSpace(
    "task",
    ("force_setpoint_n", "lateral_x_m", "lateral_y_m", "tilt_x_rad", "tilt_y_rad"),
    (0.25, 2.5e-4, 2.5e-4, 0.005, 0.005),
    *AUTHORITY["irb140.insert"],
)
"""The IRB140 expert's residual space on the insertion, in its own terms, per link period: a correction of the
force set point along the peg (±0.25 N at scale 1), a lateral offset of the commanded position across the peg's
axis (±0.25 mm, the clearance) and a rotation of the commanded orientation about the tool's x and y axes (±5 mrad,
beside the hole's 3–5° tilt that the moment law accommodates), both in the tool frame. Its authorities:
``"irb140.insert"``. The force set-point correction acts once the PI laws do (the peg is pressed home while the
contact machine is still in FORCE_STAB);
on the surface tasks once the machine is in TASK (it stabilises on the nominal set point: a corrected one would
hold it there)."""
IRB140_ACTION_SPACE = action_space(6, *AUTHORITY["irb140.action"], what="q")
"""The IRB140 expert's additive space: the six joint targets normalised to the joint half-ranges (≈ 3 rad):
its authorities: ``"irb140.action"`` (the default ≈ 1 mrad per joint; docs/residual.md)."""
