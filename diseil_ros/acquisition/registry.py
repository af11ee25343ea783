"""Method names -> constructors; a new method is one file and one line here."""
from __future__ import annotations

from typing import Callable

from diseil_ros.acquisition.base import AcquisitionMethod
from diseil_ros.config import RunConfig


def _diseil(cfg: RunConfig) -> AcquisitionMethod:
    from diseil_ros.acquisition.diseil import Diseil

    return Diseil(cfg)


_METHODS: dict[str, Callable[[RunConfig], AcquisitionMethod]] = {"diseil": _diseil}


def method_names() -> list[str]:
    return sorted(_METHODS)


def make_method(cfg: RunConfig) -> AcquisitionMethod:
    try:
        factory = _METHODS[cfg.method]
    except KeyError:
        raise ValueError(f"unknown method {cfg.method!r}; known methods: {method_names()}") from None
    return factory(cfg)
