"""Signals of the ``fuzzypdc`` command: Ctrl-C and SIGTERM end it cleanly, with the same cleanup.

SIGTERM raises `Terminated`, a `KeyboardInterrupt`, where the program is: every ``finally`` and
context manager that cleans up after Ctrl-C (temporary report folders, worker pools) runs for it
too, and the error boundary of `fuzzypdc.cli.main` turns it into a message and exit code 143.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

__all__ = ["Terminated", "EXIT_INTERRUPTED", "EXIT_TERMINATED", "handle_signals", "ignore_signals"]

#: Exit code after Ctrl-C (128 + SIGINT, the shell convention).
EXIT_INTERRUPTED = 130
#: Exit code after SIGTERM (128 + SIGTERM).
EXIT_TERMINATED = 143


#: Depth of `handle_signals` blocks: `ignore_signals` acts only inside one (the command's own
#: handlers, restored after it), never on a caller's process that ran a command's ``run``.
_depth = 0


class Terminated(KeyboardInterrupt):
    """The process received SIGTERM (a `KeyboardInterrupt`, so Ctrl-C's cleanup runs)."""


def _raise_terminated(signum, frame):
    raise Terminated(f"signal {signum}")


@contextmanager
def handle_signals(*, restore: bool = True):
    """SIGTERM raises `Terminated` and SIGINT raises `KeyboardInterrupt` while the block runs.

    A SIGINT that the parent process ignores (a job started with ``nohup`` or ``&`` in a
    non-interactive shell) stays ignored.  Outside the main thread nothing is changed.  The
    previous handlers come back after the block if ``restore`` (a caller's process); the
    console script keeps the ones it set last.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    global _depth
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGTERM, _raise_terminated)
    if previous[signal.SIGINT] is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        for s, handler in previous.items() if restore else ():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)


def ignore_signals() -> None:
    """Ignore further Ctrl-C and SIGTERM (while the message of the first one is printed).

    Only inside `handle_signals`, which restores the handlers after it (or, for the console
    script, hands over to `exit_quietly_on_signals`).
    """
    if _depth and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def exit_quietly_on_signals() -> None:
    """After the command finished: a signal during interpreter shutdown exits at once, quietly.

    Only for the console script (never in a caller's process): the command's own cleanup has run,
    so what is left (atexit hooks of libraries) may be skipped.
    """
    if threading.current_thread() is not threading.main_thread():
        return

    def _exit(signum, frame):
        try:
            sys.stderr.flush()
        finally:
            os._exit(EXIT_TERMINATED if signum == signal.SIGTERM else EXIT_INTERRUPTED)

    signal.signal(signal.SIGTERM, _exit)
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, _exit)
