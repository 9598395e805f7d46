"""The CLI layer: the ``fuzzypdc`` command parses, calls the library, writes files, and maps
errors to exit codes.  One module per subcommand in `fuzzypdc.cli.commands` (``run``,
``reference``, ``design``, ``compare``, ``sweep``, ``init``), each with ``add_parser`` and ``run``.

Building the parser (``fuzzypdc --help``) loads neither cvxpy, numba nor matplotlib: every
command imports the study, and through it the solvers and the figures, inside its ``run``.

`main` is the one error boundary: no traceback reaches the user, whatever the input.

Exit codes:

- 0 success;
- 1 a computation failed or gave no certified design (infeasible LMIs, a solver failure, out of
  memory, a file that could not be written), or a bug in fuzzypdc (the message says so);
- 2 bad input (options, configuration file, output path), with a message naming the input, what
  was expected and what to try; every output path is checked before the work starts;
- 130 interrupted by Ctrl-C (SIGINT), 143 terminated by SIGTERM; both run the same cleanup (no
  temporary report folder is left).

Set the environment variable ``FUZZYPDC_DEBUG=1`` to have the traceback printed after the
message (for a bug report).
"""

from __future__ import annotations

import os
import sys

# Only the standard library and the light package root above this line: a Ctrl-C while the heavy
# modules load must reach the boundary in `main`, which installs the handlers first.
from fuzzypdc import __version__
from fuzzypdc.cli._signals import (
    EXIT_INTERRUPTED,
    EXIT_TERMINATED,
    Terminated,
    exit_quietly_on_signals,
    handle_signals,
    ignore_signals,
)

__all__ = ["main", "COMMANDS", "DEBUG_ENV"]

COMMANDS = ("run", "reference", "design", "compare", "sweep", "init")
#: Environment variable that, set to 1, prints the traceback after an error's message.
DEBUG_ENV = "FUZZYPDC_DEBUG"
#: Where a bug is reported (named in the message of an unexpected error).
REPORT_BUGS = "the fuzzypdc issue tracker"

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


def _parser():
    import argparse
    import importlib

    parser = argparse.ArgumentParser(
        prog="fuzzypdc",
        description="Certified Takagi-Sugeno fuzzy PDC controllers and the differential-drive "
        "path-tracking study.",
        epilog=f"Exit codes: 0 ok, 1 failed computation or no certified design, 2 bad input, "
        f"130 Ctrl-C, 143 SIGTERM. {DEBUG_ENV}=1 prints tracebacks.",
    )
    parser.add_argument("--version", action="version", version=f"fuzzypdc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"fuzzypdc.cli.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"fuzzypdc.cli.commands.{name}":
                continue  # a command whose module is not part of this build
            raise
        module.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``fuzzypdc`` console script; returns the exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``, and then the process is the command: a signal
        during interpreter shutdown exits at once with 130/143).
    """
    command = "fuzzypdc"
    try:
        with handle_signals():
            try:
                parser = _parser()
                args = parser.parse_args(argv)
                if args.command is None:
                    parser.print_help(sys.stderr)
                    return EXIT_BAD_INPUT
                command = f"fuzzypdc {args.command}"
                return int(args.run(args) or 0)
            except BaseException as exc:  # noqa: BLE001 - the one boundary
                return _report(command, exc)
    finally:
        if argv is None:
            exit_quietly_on_signals()


def _report(command: str, exc: BaseException) -> int:
    """Print the message of ``exc`` (no traceback unless asked for) and return the exit code."""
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
        code, text = EXIT_BAD_INPUT, f"{command}: error: {exc}"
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
