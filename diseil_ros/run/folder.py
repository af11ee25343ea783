"""A run's folder beyond its bags, for either kind of run (the graph's coordinator, or a
recorded in-process run): the manifest, how the run ended, its summary, and what a
resume reads back."""
from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from diseil_ros.config import RunConfig
from diseil_ros.run.termination import signal_name

if TYPE_CHECKING:
    from diseil_ros.core.records import RunSummary
    from diseil_ros.recording.resume import RecordedRun
    from diseil_ros.runner.backend import Resume


class RunFailed(RuntimeError):
    """The run cannot start or go on: its folder cannot take it, a node refused a request,
    or a node did not come up in time."""


class NodeProcesses(Protocol):
    """What the manifest records of the node processes a run started (``graph.children``)."""

    forked: bool

    def pids(self) -> dict[str, int]: ...


class Manifest:
    """DIR/manifest.json: what was run, by which processes, every node restart, every
    resume, and how the run ended (read back by ``diseil replay``)."""

    def __init__(self, out: Path, cfg: RunConfig, run_id: str, started_by: str,
                 resumed_at: int | None) -> None:
        """``started_by``: how the nodes were started (fork, exec, attach) or in-process."""
        from diseil_ros.runner.loop import package_versions

        self.path = out / "manifest.json"
        earlier: dict[str, Any] = {}
        if resumed_at is not None and self.path.exists():
            earlier = json.loads(self.path.read_text())
        self.data: dict[str, Any] = {
            "run_id": run_id, "created": earlier.get("created", _now()),
            "config": cfg.model_dump(), "seed": cfg.seed, "attach": started_by == "attach",
            "ros_domain_id": os.environ.get("ROS_DOMAIN_ID") if started_by != "in-process" else None,
            "nodes": {}, "nodes_started_by": started_by, "versions": package_versions(),
            "command": sys.argv,
            "restarts": earlier.get("restarts", []), "resumes": earlier.get("resumes", []),
        }
        if resumed_at is not None:
            self.data["resumes"].append({"at": _now(), "after_round": resumed_at,
                                         "earlier_end": earlier.get("ended"),
                                         "command": sys.argv})

    def write(self, children: NodeProcesses | None = None,
              restarts: Sequence[dict[str, Any]] = ()) -> None:
        if children is not None:
            self.data["nodes"] = children.pids()
            self.data["nodes_started_by"] = "fork" if children.forked else "exec"
        known = {(r["node"], r["at"], r["pid"]) for r in self.data["restarts"]}
        self.data["restarts"] += [r for r in restarts if (r["node"], r["at"], r["pid"]) not in known]
        staged = self.path.with_name(".manifest.json.tmp")  # readers never see half a file
        staged.write_text(json.dumps(self.data, indent=2) + "\n")
        os.replace(staged, self.path)

    def end(self, status: str, round_index: int, reason: str | None) -> None:
        self.data["ended"] = {"status": status, "round": round_index, "reason": reason}
        self.write()


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


@contextmanager
def ending_recorded(manifest: Manifest, round_in_progress: Callable[[], int]) -> Iterator[None]:
    """Record in the manifest how the run inside ends, if it does not complete: interrupted
    (Ctrl-C, SIGINT) or crashed (any exception), in the round then in progress."""
    try:
        yield
    except KeyboardInterrupt as err:
        manifest.end("interrupted", round_in_progress(), f"interrupted ({signal_name(err)})")
        raise
    except BaseException as err:
        text = str(err).splitlines()[0] if str(err) else ""
        manifest.end("crashed", round_in_progress(), f"{type(err).__name__}: {text}")
        raise


def open_run_folder(out: Path, cfg: RunConfig, run_id: str | None, resume: bool
                    ) -> tuple[RunConfig, str, RecordedRun | None]:
    """The config and id of the run ``out`` is for (its own, read from its bags, to resume
    it) and the run read back, after checking the folder may take the run."""
    from diseil_ros.acquisition.registry import effective_config
    from diseil_ros.runner.loop import new_run_id

    recorded = read_to_resume(out) if resume else None
    if recorded is not None:
        cfg, run_id = RunConfig.model_validate(recorded.start.config), recorded.start.run_id
    try:
        cfg = effective_config(cfg)
    except ValueError as err:
        raise RunFailed(str(err)) from None
    out.mkdir(parents=True, exist_ok=True)
    if not resume and any(out.glob("round_*")):
        raise RunFailed(f"{out} already holds a run; choose a new output folder "
                        f"(or continue it: diseil run --resume {out})")
    return cfg, run_id or new_run_id(cfg), recorded


def read_to_resume(out: Path) -> RecordedRun:
    from diseil_ros.recording.resume import read_run

    try:
        return read_run(out)
    except (FileNotFoundError, ValueError) as err:
        raise RunFailed(f"cannot resume {out}: {err}") from None


def resumption(recorded: RecordedRun, demos: list[Any]) -> Resume[Any]:
    """What ``runner.loop.run_loop`` continues from: ``recorded``, with D as ``demos`` (the
    backend's own form of the recorded demonstrations)."""
    from diseil_ros.runner.backend import Resume

    return Resume(recorded.start, recorded.rounds, recorded.initial_success_rate,
                  recorded.initial_shared_seconds, recorded.elapsed_seconds,
                  recorded.checkpoint, demos)


def finish(out: Path, manifest: Manifest, read: Callable[[Path], Any] | None = None
           ) -> RunSummary:
    """summary.json from the run's bags (each decoded by ``read``: ``read_bag``, or a
    backend's read-ahead), and the run's end in the manifest."""
    from diseil_ros.recording.replay import read_bag, summary_from_run
    from diseil_ros.runner.summary import write_summary

    summary = summary_from_run(out, read=read or read_bag)
    ended = summary.ended
    assert ended is not None  # summary_from_run always says how the run ended
    manifest.end(ended.status, ended.round, ended.reason)
    write_summary(summary, out)
    return summary


def write_partial_summary(out: Path, manifest: Manifest) -> None:
    """summary.json of a run that did not finish, from the bags it has, saying how it
    ended: a person reading the folder sees at once that the run is incomplete."""
    from diseil_ros.recording.replay import summary_from_run
    from diseil_ros.runner.summary import write_summary

    if manifest.data.get("ended", {}).get("status") in (None, "completed", "stopped_early"):
        return
    try:
        write_summary(summary_from_run(out), out)
    except (FileNotFoundError, ValueError):
        pass  # no round finished yet


