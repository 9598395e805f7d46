"""Argument types of the ``fuzzypdc`` options: numbers checked at the boundary.

Each factory returns an ``argparse`` ``type=`` callable whose error names what was expected and
what was found; argparse prefixes the option (``argument --decay-rate: ...``) and exits with 2.
"""

from __future__ import annotations

import argparse
import math

__all__ = ["real", "count", "names"]


def real(*, minimum: float | None = None, strict: bool = False, unit: str = "", key: str = ""):
    """A finite float, at least ``minimum`` (greater than it if ``strict``).

    ``key`` names the configuration key that the option overrides, in the message.
    """
    bound = "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"
    suffix = (f" {unit}" if unit else "") + (f" (for {key})" if key else "")

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is None or not math.isfinite(value):
            raise argparse.ArgumentTypeError(
                f"expected a finite number{bound}{suffix} but found {text!r}"
            )
        if minimum is not None and (value < minimum or (strict and value == minimum)):
            raise argparse.ArgumentTypeError(f"expected a number{bound}{suffix} but found {text!r}")
        return value

    parse.__name__ = "number"
    return parse


def count(*, minimum: int = 0, what: str = "a whole number"):
    """An integer (written as one: ``2.5`` and ``1e3`` are refused), at least ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text.strip(), 10)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {what} >= {minimum} (an integer) but found {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected {what} >= {minimum} but found {text!r}")
        return value

    parse.__name__ = "count"
    return parse


def names(text: str) -> list[str]:
    """A comma-separated, non-empty list of names."""
    out = [t.strip() for t in text.split(",") if t.strip()]
    if not out:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated names such as 'type1,lqr' but found {text!r}"
        )
    return out
