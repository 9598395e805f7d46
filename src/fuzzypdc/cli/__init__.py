"""The CLI layer: the ``fuzzypdc`` command parses, calls the library, writes files, and maps
errors to exit codes.  One module per subcommand in `fuzzypdc.cli.commands` (``run``,
``reference``, ``design``, ``compare``, ``sweep``, ``init``), each with ``add_parser`` and ``run``.

Building the parser (``fuzzypdc --help``) loads neither cvxpy, numba nor matplotlib: every
command imports the study, and through it the solvers and the figures, inside its ``run``.

Exit codes: 0 success; 1 a computation failed (for example infeasible LMIs when a design was
required); 2 bad input (arguments, configuration, paths), with a message naming the input.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from fuzzypdc import __version__
from fuzzypdc.errors import FuzzyPDCError, InvalidInputError

__all__ = ["main", "COMMANDS"]

COMMANDS = ("run", "reference", "design", "compare", "sweep", "init")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fuzzypdc",
        description="Certified Takagi-Sugeno fuzzy PDC controllers and the differential-drive "
        "path-tracking study.",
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
    """Entry point of the ``fuzzypdc`` console script."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args.run(args) or 0)
    except InvalidInputError as exc:
        print(f"fuzzypdc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except FuzzyPDCError as exc:
        print(f"fuzzypdc {args.command}: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"fuzzypdc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
