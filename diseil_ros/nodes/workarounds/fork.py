"""Nodes forked from the coordinator before it loads rclpy (rclpy 7.1.6, Fast DDS 2.14.5).

Starting six new interpreters made each import what the coordinator had already imported
(numpy, pydantic, the run config, the interfaces) before it could import its own: about
7 s of CPU on this two-core machine, 4.4 s of wall time before the policy node answered.
A node forked from the coordinator starts from those imports and adds only its own (torch
for the policy, scikit-learn for the clusterer). It is still a process of its own: its own
pid, rclpy context and DDS participant, its own log file, stopped with SIGINT like any
node, and its command line reads as the one a new interpreter would get.

Forking is only safe before this process loads rclpy's extension. That loads Fast DDS,
whose GUID prefix is fixed per process, and LTTng-UST, which starts listener threads: a
child forked after either would share the parent's DDS identity or inherit locks held by
threads it does not have. ``can_fork`` tells which case applies; after it (a test that
already spins a node) the nodes are started as ``python -m diseil_ros.nodes.<name>``.

Remove when six new interpreters start as fast as six forks (then ``Children`` starts them
all with ``node_command``).

A node can be forked *held*: it waits, before importing anything of its own, until the
coordinator releases it. That lets the coordinator fork every node before it starts ROS
itself and still keep the nodes needed later off the two cores while the first ones load.
"""
from __future__ import annotations

import ctypes
import importlib
import json
import os
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any, Protocol
from collections.abc import Callable

from diseil_ros.nodes.workarounds.teardown import PARENT_ENV

PR_SET_NAME = 15

# Write ends of the pipes that hold forked nodes back. A child closes the ones it inherits,
# so a held node reads end-of-file, and exits, as soon as the coordinator is gone.
_hold_pipes: set[int] = set()


def can_fork() -> bool:
    """True while this process has not loaded rclpy's extension (and can fork at all)."""
    return hasattr(os, "fork") and "rclpy._rclpy_pybind11" not in sys.modules


class NodeProcess(Protocol):
    pid: int

    def poll(self) -> int | None: ...

    def wait(self, timeout: float | None = None) -> int: ...

    def send_signal(self, sig: int) -> None: ...

    def kill(self) -> None: ...


def node_command(name: str, ros_args: list[str]) -> list[str]:
    return [sys.executable, "-m", f"diseil_ros.nodes.{name}", *ros_args]


class ForkedNode:
    """A node forked from this process, with the part of ``subprocess.Popen`` Children uses.

    ``held``: the child waits until ``release`` before it imports its node module; it
    exits quietly if this process ends first.
    """

    def __init__(self, name: str, command: list[str], log_path: Path, held: bool = False) -> None:
        """``command``: the ``node_command`` a new interpreter would be given; the child
        imports its module (``command[2]``) and calls ``main`` with the rest."""
        hold_read = None
        self._hold: int | None = None
        if held:
            hold_read, self._hold = os.pipe()
            _hold_pipes.add(self._hold)
        parent = os.getpid()
        pid = _fork(lambda: _become_node(name, command, log_path, parent, hold_read))
        if hold_read is not None:
            os.close(hold_read)
        self.pid = pid
        self.returncode: int | None = None

    def release(self, start: bool = True) -> None:
        """Let a held node start or, with ``start=False``, end before it starts; nothing
        for a node that was not held or was released already."""
        if self._hold is None:
            return
        try:
            if start:
                os.write(self._hold, b"go")
        except BrokenPipeError:
            pass  # the child is gone already; poll() reports how it ended
        os.close(self._hold)
        _hold_pipes.discard(self._hold)
        self._hold = None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:
                self.returncode = 0  # reaped elsewhere; the exit code is lost
                return self.returncode
            if pid == self.pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(f"node {self.pid}", timeout or 0.0)
            time.sleep(0.01)
        assert self.returncode is not None
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def _fork(child: Callable[[], None]) -> int:
    """Fork and return the child's pid; the child runs ``child`` and ends with its outcome
    as exit code (0; SystemExit's code; 130 on Ctrl-C; 1, with the traceback, on an
    error), without ever returning into this process's code or running its exit handlers.
    The child first closes the hold pipes it inherited (see ``_hold_pipes``)."""
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return pid
    code = 1
    try:
        for fd in _hold_pipes:
            os.close(fd)
        child()
        code = 0
    except SystemExit as stop:
        if isinstance(stop.code, int) or stop.code is None:
            code = stop.code or 0
        else:
            print(stop.code, file=sys.stderr)
    except KeyboardInterrupt:
        code = 130
    except BaseException:  # noqa: BLE001 - reported on the child's stderr, then it ends
        traceback.print_exc()
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def _become_node(name: str, command: list[str], log_path: Path, parent: int,
                 hold: int | None) -> None:
    """The child's side of ForkedNode: wait if held (a closed pipe: end without
    starting), output to the node's log, then the node's main()."""
    _set_process_title(name, command)
    if hold is not None and not os.read(hold, 2):
        return
    log = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(log, 1)
    os.dup2(log, 2)
    os.close(log)
    # whatever the parent had made of sys.stdout/stderr, the node writes to its log
    sys.stdout = open(1, "w", buffering=1, closefd=False)
    sys.stderr = open(2, "w", buffering=1, closefd=False)
    os.environ[PARENT_ENV] = str(parent)
    sys.argv = command[2:]
    module = (_import_beside(command[2]) if hold is not None
              else importlib.import_module(command[2]))
    module.main(sys.argv)


def _import_beside(module_name: str):
    """Import a released node's module on every core but the first: the nodes released
    together load there, and a node still loading from before (the policy and its torch)
    keeps a core to itself. The full set of cores is back before main(). On this two-core
    machine that made the policy node answer 0.2-0.5 s sooner."""
    allowed = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()
    confine = len(allowed) > 1
    if confine:
        os.sched_setaffinity(0, sorted(allowed)[1:])
    try:
        return importlib.import_module(module_name)
    finally:
        if confine:
            os.sched_setaffinity(0, allowed)


def _set_process_title(name: str, command: list[str]) -> None:
    """Make ps and /proc show the node, not the coordinator it was forked from.

    setproctitle rewrites the command line, from the interpreter's short name on so the
    node's module comes early (SPT_NOENV keeps the environment block readable in /proc; a
    title longer than the coordinator's own command line is cut there); prctl names the
    process for ps -e, top and pgrep.
    """
    os.environ.setdefault("SPT_NOENV", "1")
    import setproctitle

    setproctitle.setproctitle(" ".join([Path(command[0]).name, *command[1:]]))
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_NAME, name.encode()[:15], 0, 0, 0)
    except (OSError, AttributeError):
        pass


def read_in_child(produce: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """``produce()`` run in a forked child, its JSON result handed back through a pipe: for
    work that needs rclpy in a process that must stay free of it. Raises
    ChildProcessError when the child ends without a reply."""
    read_end, write_end = os.pipe()

    def child() -> None:
        os.close(read_end)
        payload = json.dumps(produce()).encode()
        with os.fdopen(write_end, "wb") as pipe:
            pipe.write(payload)

    pid = _fork(child)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as pipe:
        payload = pipe.read()
    _, status = os.waitpid(pid, 0)
    if not payload:
        raise ChildProcessError(f"the child process ended with code "
                                f"{os.waitstatus_to_exitcode(status)} and no reply")
    return json.loads(payload)
