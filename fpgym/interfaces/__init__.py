"""Robot interfaces: the robot side of an env (plant, actions, observations, the robot's own signals), by name.

Each builds itself and its plant from its own kwargs (``from_kwargs``) for a task, tells a task what it needs to
know before it exists (``rig``: the schedule it runs — timed or event — and the radius of its tool), names its
kwargs (``kwarg_names``) and the interface kind a policy must speak (``kind``). A new robot is ``robots/``,
``plant/`` and a module here with an entry in :data:`ROBOTS`, plus its spec files in ``envs/``.
"""

from __future__ import annotations

from fpgym.interfaces.base import RobotInterface
from fpgym.interfaces.irb140 import Irb140Link
from fpgym.interfaces.puma import PumaDrives
from fpgym.validation import unknown_choice

ROBOTS: dict[str, type[RobotInterface]] = {"puma": PumaDrives, "irb140": Irb140Link}
"""Robot name → interface class (``ContactEnv(robot=...)``)."""


def robot_class(name: str) -> type[RobotInterface]:
    """The interface class of a robot name.

    Raises:
        ValueError: an unknown name (one line, naming the known ones).
    """
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ValueError(unknown_choice("robot", name, tuple(ROBOTS))) from None
