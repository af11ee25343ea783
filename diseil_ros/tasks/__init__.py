"""Tasks: env wrapper, observations, privileged state, descriptor, resets, expert, held-out set."""
from diseil_ros.tasks.base import InvalidConfiguration, Task, TaskState
from diseil_ros.tasks.registry import make_task, task_names

__all__ = ["InvalidConfiguration", "Task", "TaskState", "make_task", "task_names"]
