"""The registry of graded tasks: every ``chNN*.py`` module here defines ``TASKS``."""

from __future__ import annotations

import importlib
import pkgutil

from ...errors import GradingError
from ..task import Task

__all__ = ["all_tasks", "get_task"]

_cache: dict[str, Task] | None = None


def all_tasks() -> dict[str, Task]:
    """Every task, by id, in chapter order."""
    global _cache
    if _cache is None:
        found: dict[str, Task] = {}
        for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
            if not info.name.startswith("ch"):
                continue
            module = importlib.import_module(f"{__name__}.{info.name}")
            for task in getattr(module, "TASKS", []):
                if task.id in found:
                    raise GradingError(f"task id {task.id!r} is defined twice (second in {info.name})")
                found[task.id] = task
        _cache = dict(sorted(found.items()))
    return _cache


def get_task(task_id: str) -> Task:
    """The task called ``task_id``, e.g. ``"04.bind_pose_matrices"``."""
    tasks = all_tasks()
    try:
        return tasks[task_id]
    except KeyError:
        known = ", ".join(tasks) or "none"
        raise GradingError(f"unknown task {task_id!r}; known tasks: {known}") from None
