"""One recorded run, from its folder to its summary, for either backend: the graph's
coordinator (``graph.coordinator``) and ``diseil run --in-process`` (``run.in_process``)
both call ``drive_run``; they differ only in the backend they open."""
from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from diseil_ros.config import RunConfig
from diseil_ros.run.folder import (Manifest, ending_recorded, finish, open_run_folder,
                                   resumption, write_partial_summary)
from diseil_ros.runner.backend import Backend, DemoT

if TYPE_CHECKING:
    from diseil_ros.core.records import RunSummary
    from diseil_ros.recording.resume import RecordedRun


class RecordedBackend(Backend[DemoT], Protocol):
    """A round-loop backend that writes each round's bag as it goes."""

    @property
    def read_bag(self) -> Callable[[Path], Any]:
        """How the summary decodes a bag (``recording.replay.read_bag``, or a read-ahead)."""

    @property
    def round_in_progress(self) -> int:
        """The round whose bag is not yet written (for the manifest's end record)."""

    def resume(self, run: RecordedRun) -> list[DemoT]:
        """Continue after ``run``'s last recorded round; D as this backend holds it."""

    def end_rounds(self) -> None:
        """No more is asked of the backend; what it runs may stop while the summary is
        read back."""


OpenBackend = Callable[[RunConfig, Manifest], AbstractContextManager[RecordedBackend[Any]]]
"""Opens the run's backend for ``cfg`` (``cfg`` as the folder has it: a resumed run's own)
and closes what it started when the run is over, however it ends."""


def drive_run(cfg: RunConfig, out: Path, open_backend: OpenBackend, *, started_by: str,
              run_id: str | None = None, resume: bool = False, progress: bool = False,
              manifest_fields: dict[str, Any] | None = None) -> RunSummary:
    """Run (or, with ``resume``, continue) Algorithm 1 into ``out`` and return its summary,
    read back from the bags. ``started_by``: how the manifest says the nodes were started
    (fork, exec, attach) or ``in-process``."""
    out = Path(out)
    cfg, run_id, recorded = open_run_folder(out, cfg, run_id, resume)
    manifest = Manifest(out, cfg, run_id, started_by, len(recorded.rounds) if recorded else None)
    manifest.data.update(manifest_fields or {})
    if recorded is not None and recorded.finished:
        return finish(out, manifest)
    try:
        with open_backend(cfg, manifest) as backend:
            # loaded only now: a graph forks its nodes before the loop's imports load torch
            from diseil_ros.runner.loop import run_loop

            again = None
            if recorded is not None:
                again = resumption(recorded, backend.resume(recorded))
            manifest.write()
            try:
                with ending_recorded(manifest, lambda: backend.round_in_progress):
                    run_loop(cfg, backend, run_id, progress=progress, resume=again)
            finally:
                backend.end_rounds()
            return finish(out, manifest, backend.read_bag)
    finally:
        write_partial_summary(out, manifest)
