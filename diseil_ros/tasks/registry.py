"""Task names -> task constructors."""
from __future__ import annotations

from collections.abc import Callable

from diseil_ros.constraints import load_store
from diseil_ros.paths import config_dir
from diseil_ros.tasks.base import Task


def _gridworld(cameras: bool = False) -> Task:
    from diseil_ros.tasks.gridworld import GridWorld

    return GridWorld(load_store(config_dir() / "constraints" / "gridworld.json"))


def _lift(cameras: bool = False) -> Task:
    from diseil_ros.tasks.lift import Lift

    return Lift(load_store(config_dir() / "constraints" / "lift.json"), cameras=cameras)


def _door(cameras: bool = False) -> Task:
    from diseil_ros.tasks.door import Door

    return Door(load_store(config_dir() / "constraints" / "door.json"), cameras=cameras)


def _wipe(cameras: bool = False) -> Task:
    from diseil_ros.tasks.wipe import Wipe

    return Wipe(load_store(config_dir() / "constraints" / "wipe.json"), cameras=cameras)


def _pusht(cameras: bool = False) -> Task:
    """The paper's Push-T: ManiSkill3 PushT-v1's starts in gym-pusht's pixels."""
    from diseil_ros.tasks.pusht import PushT

    return PushT(load_store(config_dir() / "constraints" / "pusht.json"), cameras=cameras)


def _pusht_full(cameras: bool = False) -> Task:
    """Push-T from anywhere on the table: gym-pusht's own sampler, narrowed off the walls."""
    from diseil_ros.tasks.pusht import PushT

    return PushT(load_store(config_dir() / "constraints" / "pusht_full.json"), cameras=cameras)


_TASKS: dict[str, Callable[..., Task]] = {"gridworld": _gridworld, "lift": _lift, "door": _door,
                                          "wipe": _wipe, "pusht": _pusht, "pusht_full": _pusht_full}


def task_names() -> list[str]:
    return sorted(_TASKS)


def make_task(name: str, cameras: bool = False) -> Task:
    """``cameras``: a simulator task renders (image observations, VLM frames); GridWorld
    always can."""
    try:
        factory = _TASKS[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}; known tasks: {task_names()}") from None
    return factory(cameras=cameras)
