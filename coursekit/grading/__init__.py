"""Exercises and grading: tasks with visible and hidden cases, instant checks, release, the grader."""

from .task import Case, Task
from .tasks import all_tasks, get_task

__all__ = ["Case", "Task", "all_tasks", "get_task"]
