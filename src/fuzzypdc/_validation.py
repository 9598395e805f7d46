"""Input checks shared by every module (never ``assert`` on user input)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fuzzypdc.errors import InvalidInputError

__all__ = [
    "as_array",
    "check_shape",
    "check_finite",
    "check_positive",
    "check_count",
    "check_seed",
    "check_keywords",
]


def as_array(name: str, value, *, ndim: int | Sequence[int] | None = None) -> np.ndarray:
    """Convert ``value`` to a float array, with a message naming ``name`` on failure."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name}: expected an array of numbers but found {type(value).__name__} ({exc})"
        ) from exc
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            raise InvalidInputError(
                f"{name}: expected {' or '.join(f'{d}-D' for d in allowed)} input "
                f"but found shape {arr.shape}"
            )
    return arr


def check_shape(name: str, arr: np.ndarray, shape: Sequence[int | None]) -> np.ndarray:
    """Check ``arr.shape`` against ``shape``, where ``None`` matches any length.

    The message reads ``"B: expected shape (16, 3, 2) but found (16, 2, 3)"``.
    """
    ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape))
    if not ok:
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise InvalidInputError(f"{name}: expected shape {want} but found {tuple(arr.shape)}")
    return arr


def check_finite(name: str, arr: np.ndarray) -> np.ndarray:
    """Refuse NaN or infinite entries, saying where the first one is."""
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidInputError(
            f"{name}: expected finite numbers but found {arr[idx]} at index {idx}"
        )
    return arr


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Refuse a non-positive (or negative, with ``allow_zero``) scalar, or a boolean."""
    if isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(f"{name}: expected a number but found the boolean {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: expected a number but found {value!r}") from exc
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInputError(f"{name}: expected a finite number {bound} but found {value!r}")
    return v


def check_count(name: str, value, *, low: int = 1) -> int:
    """A whole number ``>= low`` (a count): refuse ``2.5``, ``True``, NaN, strings.

    A float with a whole value (``3.0``) is accepted and returned as ``int``.
    """
    ok = False
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        ok = True
    elif isinstance(value, (float, np.floating)) and np.isfinite(value):
        ok = float(value) == int(value)
    if not ok or int(value) < low:
        raise InvalidInputError(f"{name}: expected a whole number >= {low} but found {value!r}")
    return int(value)


def check_seed(name: str, value):
    """``None`` or a whole number ``>= 0`` (what `numpy.random.default_rng` accepts)."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 0:
        raise InvalidInputError(f"{name}: expected None or a whole number >= 0 but found {value!r}")
    return int(value)


def check_keywords(where: str, given: dict, allowed: Sequence[str]) -> None:
    """Refuse unknown keyword options, listing the accepted ones."""
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise InvalidInputError(
            f"{where}: unknown option(s) {', '.join(map(repr, unknown))}; "
            f"accepted: {', '.join(sorted(allowed))}"
        )
