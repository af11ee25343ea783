"""The coordinator's own log, ``DIR/logs/coordinator.log``, beside its nodes' logs.

What the coordinator says goes to its stderr from Python (progress, errors) and from rcl's
logger (its node's messages), which writes to file descriptor 2 directly. So file
descriptor 2 itself is pointed at a pipe, and a thread copies what comes through to the
terminal's stderr and to the log file; on the way out, fd 2 is put back and the copy
drained. Nodes started before this keep their own logs (``graph.children``).
"""
from __future__ import annotations

import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def stderr_copied_to(path: Path) -> Iterator[None]:
    path.parent.mkdir(parents=True, exist_ok=True)
    sys.stderr.flush()
    terminal = os.dup(2)
    read_end, write_end = os.pipe()
    os.dup2(write_end, 2)
    os.close(write_end)
    log = open(path, "ab", buffering=0)

    def copy() -> None:
        while chunk := os.read(read_end, 65536):
            os.write(terminal, chunk)
            log.write(chunk)

    copier = threading.Thread(target=copy, name="coordinator-log", daemon=True)
    copier.start()
    try:
        yield
    finally:
        sys.stderr.flush()
        os.dup2(terminal, 2)  # the pipe's last write end closes: the copier sees its end
        copier.join(timeout=5)
        os.close(read_end)
        os.close(terminal)
        log.close()
