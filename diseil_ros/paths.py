"""Where the package's data lives: the checkout's config/ or, installed, share/diseil_ros/config."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Protocol


def config_dir() -> Path:
    override = os.environ.get("DISEIL_CONFIG_DIR")
    if override:
        return Path(override)
    checkout = Path(__file__).resolve().parents[1] / "config"
    if checkout.is_dir():
        return checkout
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError as err:
        raise FileNotFoundError("cannot locate diseil_ros/config") from err
    return Path(get_package_share_directory("diseil_ros")) / "config"


def interface_dir() -> Path:
    """The .msg/.srv definitions: the checkout's msg/ or, installed, share/diseil_ros/msg."""
    checkout = Path(__file__).resolve().parents[1] / "msg"
    if checkout.is_dir():
        return checkout
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("diseil_ros")) / "msg"


class NamedRun(Protocol):
    """What names a run's folder (a ``config.RunConfig``)."""

    @property
    def task(self) -> str: ...
    @property
    def obs(self) -> str: ...
    @property
    def method(self) -> str: ...
    @property
    def seed(self) -> int: ...


def default_run_dir(cfg: NamedRun) -> Path:
    """bags/<task>-<obs>-<method>-s<seed>-<time>: where a run goes when no --out is given."""
    import time

    return Path("bags") / f"{cfg.task}-{cfg.obs}-{cfg.method}-s{cfg.seed}-{time.strftime('%Y%m%d-%H%M%S')}"
