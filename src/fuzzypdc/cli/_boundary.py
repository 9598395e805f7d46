"""The error boundary of the ``fuzzypdc`` command: an exception becomes a message and an exit code.

`report` is used by `fuzzypdc.cli.main` for everything; `guarded` wraps each command's ``run``
so that a caller of ``args.run(args)`` gets the exit code of an expected error (bad input, failed
computation, interruption) too, while a bug still propagates to the boundary of `main` (or to
the caller, with its traceback).
"""

from __future__ import annotations

import functools
import os
import sys

from fuzzypdc import __version__
from fuzzypdc.cli._signals import EXIT_INTERRUPTED, EXIT_TERMINATED, Terminated, ignore_signals

__all__ = ["report", "guarded", "DEBUG_ENV", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT"]

#: Environment variable that, set to 1, prints the traceback after an error's message.
DEBUG_ENV = "FUZZYPDC_DEBUG"
#: Where a bug is reported (named in the message of an unexpected error).
REPORT_BUGS = "the fuzzypdc issue tracker"

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


def guarded(command: str):
    """Decorate a command's ``run(args)``: expected errors become a message and an exit code."""
    from fuzzypdc.errors import FuzzyPDCError

    def decorate(func):
        @functools.wraps(func)
        def wrapper(args):
            try:
                return func(args)
            except (FuzzyPDCError, KeyboardInterrupt) as exc:
                return report(f"fuzzypdc {command}", exc, config=getattr(args, "config", None))

        return wrapper

    return decorate


def report(command: str, exc: BaseException, *, config=None) -> int:
    """Print the message of ``exc`` (no traceback unless asked for) and return the exit code.

    A bad-input message that names neither an option nor the configuration file ``config`` (it
    came from a value read from that file) is prefixed with the file's name.
    """
    from fuzzypdc.errors import FuzzyPDCError, InvalidInputError

    if isinstance(exc, SystemExit):  # argparse (exit 2 after its usage line), --help, --version
        raise exc
    if isinstance(exc, KeyboardInterrupt):
        ignore_signals()  # a second Ctrl-C must not cut the message (cleanup has already run)
        if isinstance(exc, Terminated):
            _say(f"{command}: terminated (SIGTERM); temporary files were removed")
            return EXIT_TERMINATED
        _say(f"{command}: interrupted (Ctrl-C); temporary files were removed")
        return EXIT_INTERRUPTED
    if isinstance(exc, InvalidInputError):
        message = str(exc)
        if config is not None and not message.startswith("-") and str(config) not in message:
            message = f"{config}: {message}"
        code, text = EXIT_BAD_INPUT, f"{command}: error: {message}"
    elif isinstance(exc, FuzzyPDCError):
        code, text = EXIT_FAILED, f"{command}: failed: {exc}"
    elif isinstance(exc, MemoryError):
        code, text = (
            EXIT_FAILED,
            f"{command}: failed: out of memory; a configuration value makes the computation too "
            "large (for example [simulation] t_final or dt, or the number of initial errors); "
            "make it smaller",
        )
    elif isinstance(exc, BrokenPipeError):
        _silence_stdout()
        return EXIT_FAILED
    elif isinstance(exc, OSError):
        where = f" {exc.filename}" if exc.filename else ""
        code, text = (
            EXIT_FAILED,
            f"{command}: failed: cannot access{where}: {exc.strerror or exc}; check the path, "
            "its permissions and the free disk space",
        )
    else:
        code, text = (
            EXIT_FAILED,
            f"{command}: internal error: this is a bug in fuzzypdc {__version__}, not in your "
            f"input: {type(exc).__name__}: {exc}. Please report it on {REPORT_BUGS} with the "
            f"command, the configuration file and this message; run again with {DEBUG_ENV}=1 "
            "to add the traceback.",
        )
    _say(text)
    if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
        import traceback

        traceback.print_exception(exc, file=sys.stderr)
    return code


def _say(text: str) -> None:
    if sys.stderr is None:  # started with standard error closed: the exit code still tells
        return
    try:
        print(text, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # stderr closed: the exit code still tells
        pass


def _silence_stdout() -> None:
    """After a broken pipe on stdout, point it at /dev/null so the exit does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass
