"""The tasks, by name: each builds itself from its own kwargs (:meth:`fpgym.tasks.base.Task.from_kwargs`).

A new task is a module here with a :class:`~fpgym.tasks.base.Task` subclass, an entry in :data:`TASKS`, its
spec files in ``envs/`` (one per robot it runs on) and its scene templates in ``envs/scenes``; no robot's code
changes.
"""

from __future__ import annotations

from fpgym.tasks.base import Task
from fpgym.tasks.curved import CurvedTask
from fpgym.tasks.deburr import DeburrTask
from fpgym.tasks.insert import InsertTask
from fpgym.tasks.polish import PolishTask
from fpgym.validation import unknown_choice

TASKS: dict[str, type[Task]] = {cls.name: cls for cls in (PolishTask, DeburrTask, InsertTask, CurvedTask)}
"""Task name → class."""


def task_class(name: str) -> type[Task]:
    """The task class of a name.

    Raises:
        ValueError: an unknown name (one line, naming the known ones).
    """
    try:
        return TASKS[name]
    except (KeyError, TypeError):
        raise ValueError(unknown_choice("task", name, tuple(TASKS))) from None
