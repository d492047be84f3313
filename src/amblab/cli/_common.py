"""Shared pieces of the command line: exit codes, the one-line error, stdout on a closed pipe."""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["EXIT_OK", "EXIT_OS_ERROR", "EXIT_INPUT_ERROR", "EXIT_STOPPED", "EXIT_INTERRUPTED",
           "EXIT_TERMINATED", "Terminated", "sigterm_as_interrupt", "error", "silence_stdout",
           "examples_dir"]

EXIT_OK = 0
EXIT_OS_ERROR = 1
EXIT_INPUT_ERROR = 2
#: a block stopped the run (touchdown, divergence): the results up to the stop were written,
#: marked "stopped" (amblab.stopped)
EXIT_STOPPED = 3
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # 128 + SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: handled like Ctrl-C (temporary files removed, nothing half-written)."""


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def error(message: str, prefix: str = "amblab: error: ") -> None:
    """Print ``message`` on stderr as one line (whatever line breaks it holds)."""
    line = " ".join(message.split())
    print(f"{prefix}{line}", file=sys.stderr)


def silence_stdout() -> None:
    """Point stdout at devnull so that a closed pipe raises no more at exit."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def examples_dir() -> Path | None:
    """Directory of the built-in examples on disk (for relative paths), if it is one."""
    from importlib import resources

    folder = resources.files("amblab") / "examples"
    return folder if isinstance(folder, Path) else None
