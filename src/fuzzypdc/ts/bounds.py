"""Rigorous bounds of functions over boxes: interval arithmetic and a branch and bound.

A premise bound that misses an extreme makes a sector-nonlinearity model silently inexact
(SPEC section 5), so the bounds are computed by a method that cannot miss one:

- `Interval`: vectorised interval arithmetic on numpy arrays (``lo``, ``hi`` of any shape) with
  outward rounding.  It works through numpy's ufunc protocol, so a function written for batched
  arrays (``np.sin(x[..., 0]) * x[..., 1] ** 2``) evaluates unchanged on an interval box and
  returns an enclosure of its range.  It can also carry interval gradients (forward-mode
  differentiation), which the branch and bound uses for mean-value enclosures.
- `sinc`: ``sin(x) / x`` with ``sinc(0) = 1``, on arrays and (rigorously) on intervals.
- `bound_function`: branch and bound of a vector function over a box; rigorous outer bounds
  and attained inner bounds within a stated tolerance (`FunctionBounds`).
- `premise_bounds`: the same for premise functions ``z(x)`` or ``z(x, p)`` over a state box (and
  a parameter box), with the checks and messages a user needs (`PremiseBounds`, whose
  `PremiseBounds.premises` gives the `PremiseVariable` objects of a T-S model).

What is guaranteed (theory section 11): the outer bounds enclose the range of the real-valued
function defined by the same expression and the same floating-point constants, provided numpy's
transcendental functions (sin, cos, exp, tanh, ...) are accurate to `TRANSCENDENTAL_ULPS` units
in the last place; ``+ - * /`` and ``sqrt`` are correctly rounded by IEEE 754 and are widened by
one ulp.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.mixins import NDArrayOperatorsMixin

from fuzzypdc._validation import check_count, check_positive
from fuzzypdc.errors import FuzzyPDCError, InvalidInputError
from fuzzypdc.ts.model import PremiseVariable

__all__ = [
    "Interval",
    "sinc",
    "bound_function",
    "FunctionBounds",
    "premise_bounds",
    "PremiseBounds",
    "TRANSCENDENTAL_ULPS",
    "DEFAULT_MAX_BOXES",
]

#: Assumed accuracy of numpy's transcendental functions, in ulps of the result; every such
#: result is widened outward by this many ulps (numpy's libm and SIMD paths are not correctly
#: rounded, but are accurate to a few ulps; 8 leaves a margin).
TRANSCENDENTAL_ULPS = 8
#: Default budget of boxes evaluated by `bound_function`.
DEFAULT_MAX_BOXES = 400_000
#: Boxes split at most per round (the most promising first), to bound memory.
_MAX_SPLIT = 8192
#: sinc is strictly decreasing on [0, _SINC_MONO] (its first minimum is at 4.4934...).
_SINC_MONO = 4.4
#: Below this |x| the derivative of sinc is enclosed by its Taylor polynomial and remainder.
_SINC_TAYLOR = 0.5
_EPS = np.finfo(float).eps
_INF = np.inf

_SUPPORTED_HINT = (
    "supported: + - * / **, abs, sqrt, exp, expm1, log, log1p, sin, cos, tan, tanh, sinh, cosh, "
    "arctan, arcsin, arccos, cbrt, square, reciprocal, minimum, maximum, clip, sinc "
    "(fuzzypdc.ts.bounds.sinc for sin(x)/x, np.sinc for sin(pi x)/(pi x)), indexing, np.stack, "
    "np.concatenate, np.sum"
)


# --------------------------------------------------------------------------- rounding


def _dn(x, k=1):
    """``k`` times ``np.nextafter(x, -inf)``."""
    if k > 1:
        out = _ulp_steps(x, k, down=True)
        if out is not None:
            return out
    for _ in range(k):
        x = np.nextafter(x, -_INF)
    return x


def _up(x, k=1):
    """``k`` times ``np.nextafter(x, inf)``."""
    if k > 1:
        out = _ulp_steps(x, k, down=False)
        if out is not None:
            return out
    for _ in range(k):
        x = np.nextafter(x, _INF)
    return x


_SIGN_BITS = np.int64(-(2**63))  # the bits of -0.0 as int64
_INF_BITS = np.int64(0x7FF0000000000000)  # the bits of +inf


def _ulp_steps(x, k: int, *, down: bool):
    """``k`` steps of ``np.nextafter`` in one pass on the bits (None: not float64, or a NaN).

    In the int64 view a double ``x >= +0`` has bits ``b >= 0`` (``b`` ULPs above +0) and
    ``x <= -0`` has ``b = -2**63 + m`` (``m`` ULPs below -0).  Down: ``b - k`` while that stays
    ``>= 0``, else the rest below zero (``nextafter(+0, -inf)`` is ``-5e-324``, skipping -0),
    ``-2**63 + (k - b)``; ``b + k`` for a negative ``x``, at most ``-inf``.  Up mirrors it.
    The same values bit for bit as the loop (tested).
    """
    a = np.asarray(x)
    if a.dtype != np.float64 or np.isnan(a).any():
        return None
    b = a.reshape(-1).view(np.int64)  # arrays: int64 arithmetic wraps without a warning
    k = np.int64(k)
    if down:
        pos = np.where(b >= k, b - k, _SIGN_BITS + (k - b))
        neg = np.minimum(b + k, _SIGN_BITS + _INF_BITS)
        bits = np.where(b >= 0, pos, neg)
    else:
        m = b - _SIGN_BITS  # ULPs below -0 of a negative x
        neg = np.where(m >= k, b - k, k - m)
        pos = np.minimum(b + k, _INF_BITS)
        bits = np.where(b >= 0, pos, neg)
    out = bits.view(np.float64).reshape(a.shape)
    return out[()] if out.ndim == 0 else out


def _tdn(x):
    return _dn(x, TRANSCENDENTAL_ULPS)


def _tup(x):
    return _up(x, TRANSCENDENTAL_ULPS)


def _f(x):
    return np.asarray(x, dtype=float)


# --------------------------------------------------------------------------- the class


class Interval(NDArrayOperatorsMixin):
    """Arrays of closed intervals ``[lo, hi]`` with outward-rounded arithmetic.

    Parameters
    ----------
    lo : array_like, any shape
        Lower ends.
    hi : array_like, broadcastable with ``lo``, optional
        Upper ends; ``None`` gives the degenerate interval ``[lo, lo]``.

    Raises
    ------
    InvalidInputError
        If an end is NaN or ``lo > hi`` somewhere (the message gives the first index).

    Notes
    -----
    numpy ufuncs and the operators evaluate on intervals: ``np.sin(iv)``, ``2 * iv``,
    ``iv ** 2``, ``iv / other``; plain numbers and arrays mix in as degenerate intervals.  Every
    result encloses ``{f(x) : x in iv}`` (theory section 11): after each basic operation the ends
    are moved outward by one ulp (``np.nextafter``), after each transcendental function by
    `TRANSCENDENTAL_ULPS` ulps.  Division by an interval that contains 0 gives ``(-inf, inf)``;
    ``sqrt``, ``log``, ``arcsin``, ``arccos`` and non-integer powers are taken on the part of
    the interval inside their domain and raise `InvalidInputError` when there is none.
    Comparisons and ``np.where`` are refused (their answer on an interval is not one truth
    value).  Indexing (``iv[..., 0]``), ``np.stack``, ``np.concatenate``, ``np.sum`` and
    ``np.clip`` work as on arrays.

    Examples
    --------
    >>> x = Interval([-1.0], [2.0])
    >>> y = x**2 - x
    >>> bool(y.lo[0] <= -0.25 and y.hi[0] >= 2.0)
    True
    """

    __slots__ = ("lo", "hi", "d")

    def __init__(self, lo, hi=None):
        lo = _f(lo)
        hi = lo if hi is None else _f(hi)
        try:
            lo, hi = np.broadcast_arrays(lo, hi)
        except ValueError as exc:
            raise InvalidInputError(
                f"Interval: lo and hi must broadcast but found shapes {lo.shape} and {hi.shape}"
            ) from exc
        for name, arr in (("lo", lo), ("hi", hi)):
            if np.isnan(arr).any():
                idx = tuple(int(i) for i in np.argwhere(np.isnan(arr))[0])
                raise InvalidInputError(f"Interval: {name} is NaN at index {idx}")
        if (lo > hi).any():
            idx = tuple(int(i) for i in np.argwhere(lo > hi)[0])
            raise InvalidInputError(
                f"Interval: expected lo <= hi but found lo={float(lo[idx])!r} > "
                f"hi={float(hi[idx])!r} at index {idx}"
            )
        self.lo, self.hi, self.d = np.array(lo), np.array(hi), None

    @classmethod
    def _make(cls, lo, hi, d=None) -> Interval:
        """Unchecked constructor; NaN ends (``inf - inf``, ``0 * inf``) become unbounded."""
        out = object.__new__(cls)
        lo, hi = np.broadcast_arrays(_f(lo), _f(hi))
        lo = np.where(np.isnan(lo), -_INF, lo)
        hi = np.where(np.isnan(hi), _INF, hi)
        out.lo, out.hi, out.d = lo, hi, d
        return out

    @classmethod
    def _seeded(cls, lo, hi) -> Interval:
        """A box ``(..., n)`` whose gradient with respect to its own ``n`` entries is seeded."""
        lo, hi = _f(lo), _f(hi)
        n = lo.shape[-1]
        eye = np.broadcast_to(np.eye(n), lo.shape + (n,))
        return cls._make(lo, hi, cls._make(eye, eye))

    # -- array-like surface ------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the interval array."""
        return self.lo.shape

    @property
    def ndim(self) -> int:
        """Number of dimensions."""
        return self.lo.ndim

    @property
    def size(self) -> int:
        """Number of intervals."""
        return self.lo.size

    def __len__(self) -> int:
        return len(self.lo)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    @property
    def mid(self) -> np.ndarray:
        """Midpoints ``(lo + hi) / 2`` (a float array, rounded to nearest)."""
        return 0.5 * self.lo + 0.5 * self.hi

    @property
    def width(self) -> np.ndarray:
        """Widths ``hi - lo``, rounded up."""
        return _up(self.hi - self.lo)

    @property
    def T(self) -> Interval:
        """Transpose (reverses the axes, like ``ndarray.T``)."""
        if self.d is not None:
            axes = tuple(range(self.ndim))[::-1] + (self.ndim,)
            d = Interval._make(self.d.lo.transpose(axes), self.d.hi.transpose(axes))
        else:
            d = None
        return Interval._make(self.lo.T, self.hi.T, d)

    def contains(self, x) -> np.ndarray:
        """Whether ``lo <= x <= hi``, elementwise (a bool array)."""
        x = _f(x)
        return (self.lo <= x) & (x <= self.hi)

    def reshape(self, *shape) -> Interval:
        """Reshape like ``ndarray.reshape``; a gradient is reshaped with it.

        The gradient must follow: the sum and join rules read a missing gradient as the zero
        gradient of a constant, so dropping it here would make the mean-value enclosure of
        a later sum too narrow.
        """
        lo = self.lo.reshape(*shape)
        d = None
        if self.d is not None:
            g = self.d.lo.shape[-1]
            d = Interval._make(
                self.d.lo.reshape(lo.shape + (g,)), self.d.hi.reshape(lo.shape + (g,))
            )
        return Interval._make(lo, self.hi.reshape(*shape), d)

    def __getitem__(self, key) -> Interval:
        d = None
        if self.d is not None:
            k = key if isinstance(key, tuple) else (key,)
            if any(part is Ellipsis for part in k):
                dk = k + (slice(None),)
            else:
                dk = k + (Ellipsis, slice(None))
            d = Interval._make(self.d.lo[dk], self.d.hi[dk])
        return Interval._make(self.lo[key], self.hi[key], d)

    def __repr__(self) -> str:
        if self.size <= 6:
            pairs = ", ".join(f"[{a:.17g}, {b:.17g}]" for a, b in zip(self.lo.flat, self.hi.flat))
            return f"Interval(shape={self.shape}, {pairs})"
        return (
            f"Interval(shape={self.shape}, lo in [{self.lo.min():.6g}, {self.lo.max():.6g}], "
            f"hi in [{self.hi.min():.6g}, {self.hi.max():.6g}])"
        )

    def __array__(self, dtype=None, copy=None):
        raise TypeError(
            "an Interval cannot be converted to a plain array (that would drop its bounds); "
            "use .lo, .hi or .mid, or write the function with numpy ufuncs; " + _SUPPORTED_HINT
        )

    def __bool__(self):
        raise TypeError(
            "the truth value of an Interval is not defined (a comparison on an interval has no "
            "single answer); write the function without branches (np.abs, np.minimum, "
            "np.maximum and np.clip are supported)"
        )

    # -- numpy protocols ---------------------------------------------------------------------
    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        name = ufunc.__name__
        if method != "__call__" or kwargs:
            raise TypeError(
                f"numpy.{name}.{method} with {sorted(kwargs)} is not supported on an Interval "
                "(only plain calls without out=, where=, dtype=); " + _SUPPORTED_HINT
            )
        impl = _UFUNCS.get(name)
        if impl is None:
            raise TypeError(
                f"numpy.{name} is not supported on an Interval; {_SUPPORTED_HINT}. Comparisons "
                "and branches cannot be bounded: rewrite them with np.minimum/np.maximum/np.abs"
            )
        return impl(*[_as_interval(v) for v in inputs])

    def __array_function__(self, func, types, args, kwargs):
        impl = _FUNCTIONS.get(func)
        if impl is None:
            raise TypeError(
                f"numpy.{func.__name__} is not supported on an Interval; " + _SUPPORTED_HINT
            )
        return impl(*args, **kwargs)

    # -- helpers -----------------------------------------------------------------------------
    def _value(self) -> Interval:
        """The same intervals without a gradient."""
        return Interval._make(self.lo, self.hi)

    def _expand(self) -> Interval:
        """Value with a trailing axis of length 1 (to scale a gradient)."""
        return Interval._make(self.lo[..., None], self.hi[..., None])


def _as_interval(v) -> Interval:
    if isinstance(v, Interval):
        return v
    try:
        arr = _f(v)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"cannot mix an Interval with {type(v).__name__} ({exc})") from exc
    return Interval._make(arr, arr)


def _hull(a: Interval, b: Interval) -> Interval:
    return Interval._make(np.minimum(a.lo, b.lo), np.maximum(a.hi, b.hi))


def _broadcast_d(d: Interval, shape) -> Interval:
    g = d.lo.shape[-1]
    return Interval._make(
        np.broadcast_to(d.lo, tuple(shape) + (g,)), np.broadcast_to(d.hi, tuple(shape) + (g,))
    )


def _n_grad(*ivs) -> int | None:
    for iv in ivs:
        if iv.d is not None:
            return iv.d.lo.shape[-1]
    return None


def _zero_d(shape, g) -> Interval:
    z = np.zeros(tuple(shape) + (g,))
    return Interval._make(z, z)


# --------------------------------------------------------------------------- value ranges
# Each takes and returns ends (lo, hi) as float arrays; the gradients are added by the wrappers.


def _r_add(a, b, c, d):
    return _dn(a + c), _up(b + d)


def _r_sub(a, b, c, d):
    return _dn(a - d), _up(b - c)


def _r_mul(a, b, c, d):
    with np.errstate(invalid="ignore", over="ignore"):
        p = np.stack(np.broadcast_arrays(a * c, a * d, b * c, b * d))
    p = np.where(np.isnan(p), 0.0, p)  # 0 * inf = 0 in interval arithmetic
    return _dn(p.min(0)), _up(p.max(0))


def _r_div(a, b, c, d):
    zero = (c <= 0) & (d >= 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        q = np.stack(np.broadcast_arrays(a / c, a / d, b / c, b / d))
    q = np.where(np.isnan(q), 0.0, q)
    lo, hi = _dn(q.min(0)), _up(q.max(0))
    return np.where(zero, -_INF, lo), np.where(zero, _INF, hi)


def _r_sqr(a, b):
    with np.errstate(over="ignore"):
        aa, bb = a * a, b * b
    lo = np.where(a >= 0, aa, np.where(b <= 0, bb, 0.0))
    hi = np.maximum(aa, bb)
    return np.maximum(_dn(lo), 0.0), _up(hi)


def _r_powi(a, b, n: int):
    """Integer power ``n >= 3`` (np.power is not correctly rounded: transcendental widening)."""
    with np.errstate(over="ignore"):
        if n % 2 == 0:
            ma = np.where(a >= 0, a, np.where(b <= 0, -b, 0.0))
            mb = np.maximum(np.abs(a), np.abs(b))
            return np.maximum(_tdn(np.power(ma, n)), 0.0), _tup(np.power(mb, n))
        return _tdn(np.power(a, n)), _tup(np.power(b, n))


def _domain(name, a, b, low, high=None, *, open_low=False):
    """Clip the ends to a function's domain; refuse an interval entirely outside it."""
    outside = (b < low) | ((b <= low) if open_low else False)
    if high is not None:
        outside = outside | (a > high)
    if np.any(outside):
        idx = tuple(int(i) for i in np.argwhere(np.broadcast_to(outside, np.shape(a)))[0])
        dom = (
            f"[{low}, {high}]"
            if high is not None
            else (f"({low}, inf)" if open_low else f"[{low}, inf)")
        )
        raise InvalidInputError(
            f"numpy.{name}: the interval [{float(np.broadcast_to(a, np.shape(outside))[idx])!r}, "
            f"{float(np.broadcast_to(b, np.shape(outside))[idx])!r}] at index {idx} lies outside "
            f"its domain {dom}; the function is not defined (NaN) on part of the box"
        )
    clipped = np.any(a <= low) if open_low else np.any(a < low)
    if high is not None:
        clipped = clipped or np.any(b > high)
    if clipped:
        _CLIPPED.add(name)
    a = np.maximum(a, low)
    b = b if high is None else np.minimum(b, high)
    return a, b


#: Functions whose argument enclosure reached outside their domain and was clipped to it during
#: the current `bound_function` call (reset at its start, reported in its ``method``).  Clipping
#: is sound where the function is defined; it also happens where an enclosure is merely wide.
_CLIPPED: set[str] = set()


def _contains_multiple(s_lo, s_hi, offset):
    """Whether ``[s_lo, s_hi]`` (widened for rounding) contains ``offset + 2 k``, k an integer."""
    pad = 8 * _EPS * (np.maximum(np.abs(s_lo), np.abs(s_hi)) + 1.0)
    lo = (s_lo - pad - offset) / 2.0
    hi = (s_hi + pad - offset) / 2.0
    return np.ceil(lo) <= np.floor(hi)


def _r_sin(a, b):
    s_lo, s_hi = a / np.pi, b / np.pi
    ya, yb = np.sin(a), np.sin(b)
    lo, hi = _tdn(np.minimum(ya, yb)), _tup(np.maximum(ya, yb))
    hi = np.where(_contains_multiple(s_lo, s_hi, 0.5), 1.0, hi)
    lo = np.where(_contains_multiple(s_lo, s_hi, 1.5), -1.0, lo)
    return np.maximum(lo, -1.0), np.minimum(hi, 1.0)


def _r_cos(a, b):
    s_lo, s_hi = a / np.pi, b / np.pi
    ya, yb = np.cos(a), np.cos(b)
    lo, hi = _tdn(np.minimum(ya, yb)), _tup(np.maximum(ya, yb))
    hi = np.where(_contains_multiple(s_lo, s_hi, 0.0), 1.0, hi)
    lo = np.where(_contains_multiple(s_lo, s_hi, 1.0), -1.0, lo)
    return np.maximum(lo, -1.0), np.minimum(hi, 1.0)


def _r_tan(a, b):
    s_lo, s_hi = a / np.pi, b / np.pi
    pole = _contains_multiple(s_lo, s_hi, 0.5) | _contains_multiple(s_lo, s_hi, 1.5)
    lo, hi = _tdn(np.tan(a)), _tup(np.tan(b))
    return np.where(pole, -_INF, lo), np.where(pole, _INF, hi)


def _monotone(fun, clip=None):
    def rng(a, b):
        with np.errstate(over="ignore"):
            lo, hi = _tdn(fun(a)), _tup(fun(b))
        if clip is not None:
            lo, hi = np.maximum(lo, clip[0]), np.minimum(hi, clip[1])
        return lo, hi

    return rng


def _r_sqrt(a, b):
    a, b = _domain("sqrt", a, b, 0.0)
    return np.maximum(_dn(np.sqrt(a)), 0.0), _up(np.sqrt(b))


def _r_log(a, b):
    a, b = _domain("log", a, b, 0.0, open_low=True)
    with np.errstate(divide="ignore"):
        return _tdn(np.log(a)), _tup(np.log(b))


def _r_log1p(a, b):
    a, b = _domain("log1p", a, b, -1.0, open_low=True)
    with np.errstate(divide="ignore"):
        return _tdn(np.log1p(a)), _tup(np.log1p(b))


def _r_arcsin(a, b):
    a, b = _domain("arcsin", a, b, -1.0, 1.0)
    return _tdn(np.arcsin(a)), _tup(np.arcsin(b))


def _r_arccos(a, b):
    a, b = _domain("arccos", a, b, -1.0, 1.0)
    return np.maximum(_tdn(np.arccos(b)), 0.0), _tup(np.arccos(a))


def _r_cosh(a, b):
    ma = np.where(a >= 0, a, np.where(b <= 0, -b, 0.0))
    mb = np.maximum(np.abs(a), np.abs(b))
    with np.errstate(over="ignore"):
        return np.maximum(_tdn(np.cosh(ma)), 1.0), _tup(np.cosh(mb))


def _r_abs(a, b):
    lo = np.where(a >= 0, a, np.where(b <= 0, -b, 0.0))
    return lo, np.maximum(np.abs(a), np.abs(b))


#: Ulps by which the float ``sin(y)/y`` is widened on sinc's monotone piece.
_SINC_ULPS = 2 * TRANSCENDENTAL_ULPS + 2


def _sinc_point(y):
    """Float ``sin(y)/y`` with value 1 at 0 (for ``y >= 0``)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(y == 0, 1.0, np.sin(y) / np.where(y == 0, 1.0, y))


def _r_sinc(a, b):
    ya, yb = _r_abs(a, b)
    # monotone piece [0, _SINC_MONO]: sinc is decreasing there
    in1 = ya <= _SINC_MONO
    t = np.minimum(yb, _SINC_MONO)
    # sin(y) / y: an error of TRANSCENDENTAL_ULPS in sin can double in ulps of the quotient
    # across a binade change, plus the division's rounding
    lo1 = _dn(_sinc_point(t), _SINC_ULPS)
    hi1 = np.minimum(_up(_sinc_point(np.minimum(ya, _SINC_MONO)), _SINC_ULPS), 1.0)
    hi1 = np.where(ya == 0, 1.0, hi1)
    # beyond it: sin(y) / y with y > 0
    in2 = yb > _SINC_MONO
    y2a = np.maximum(ya, _SINC_MONO)
    y2b = np.maximum(yb, _SINC_MONO)
    s_lo, s_hi = _r_sin(y2a, y2b)
    lo2, hi2 = _r_div(s_lo, s_hi, y2a, y2b)
    lo = np.minimum(np.where(in1, lo1, _INF), np.where(in2, lo2, _INF))
    hi = np.maximum(np.where(in1, hi1, -_INF), np.where(in2, hi2, -_INF))
    return lo, hi


# --------------------------------------------------------------------------- ufunc wrappers


def _unary(rng, deriv=None):
    """A unary interval function from its range and its derivative ``deriv(x, y) -> f'(x)``."""

    def impl(x: Interval) -> Interval:
        lo, hi = rng(x.lo, x.hi)
        d = None
        if x.d is not None:
            y = Interval._make(lo, hi)
            fp = deriv(x._value(), y)
            d = fp._expand() * x.d
        return Interval._make(lo, hi, d)

    return impl


def _add(u: Interval, v: Interval) -> Interval:
    lo, hi = _r_add(u.lo, u.hi, v.lo, v.hi)
    return Interval._make(lo, hi, _lin_d(u, v, lo.shape, 1.0))


def _sub(u: Interval, v: Interval) -> Interval:
    lo, hi = _r_sub(u.lo, u.hi, v.lo, v.hi)
    return Interval._make(lo, hi, _lin_d(u, v, lo.shape, -1.0))


def _lin_d(u, v, shape, sign):
    g = _n_grad(u, v)
    if g is None:
        return None
    du = u.d if u.d is not None else _zero_d(u.shape, g)
    dv = v.d if v.d is not None else _zero_d(v.shape, g)
    out = du + dv if sign > 0 else du - dv
    return _broadcast_d(out, shape)


def _mul(u: Interval, v: Interval) -> Interval:
    lo, hi = _r_mul(u.lo, u.hi, v.lo, v.hi)
    d = None
    if _n_grad(u, v) is not None:
        parts = []
        if u.d is not None:
            parts.append(u.d * v._expand())
        if v.d is not None:
            parts.append(u._expand() * v.d)
        d = parts[0] if len(parts) == 1 else parts[0] + parts[1]
        d = _broadcast_d(d, lo.shape)
    return Interval._make(lo, hi, d)


def _div(u: Interval, v: Interval) -> Interval:
    lo, hi = _r_div(u.lo, u.hi, v.lo, v.hi)
    d = None
    if _n_grad(u, v) is not None:
        q = Interval._make(lo, hi)
        g = _n_grad(u, v)
        du = u.d if u.d is not None else _zero_d(u.shape, g)
        num = du - q._expand() * v.d if v.d is not None else du
        d = _broadcast_d(num / v._expand(), lo.shape)
    return Interval._make(lo, hi, d)


def _neg(x: Interval) -> Interval:
    return Interval._make(-x.hi, -x.lo, None if x.d is None else _neg(x.d))


def _pos(x: Interval) -> Interval:
    return x


def _square(x: Interval) -> Interval:
    lo, hi = _r_sqr(x.lo, x.hi)
    d = None if x.d is None else (2.0 * x._value())._expand() * x.d
    return Interval._make(lo, hi, d)


def _power(x: Interval, e: Interval) -> Interval:
    if e.d is not None or not np.all(e.lo == e.hi) or np.unique(e.lo).size != 1:
        raise TypeError(
            "x ** y on an Interval needs one constant exponent y (a number); for a varying "
            "exponent write np.exp(y * np.log(x))"
        )
    p = float(np.unique(e.lo)[0])
    if p == 0:
        one = np.ones(np.broadcast_shapes(x.shape, e.shape))
        g = _n_grad(x)
        return Interval._make(one, one, None if g is None else _zero_d(one.shape, g))
    if p == 1:
        return x
    if p == 2:
        return _square(x)
    if p == 0.5:
        return _UFUNCS["sqrt"](x)
    if p == int(p):
        n = int(p)
        if n < 0:
            return _div(_as_interval(1.0), _power(x, _as_interval(float(-n))))
        lo, hi = _r_powi(x.lo, x.hi, n)
        d = None if x.d is None else (n * _power(x._value(), _as_interval(n - 1.0)))._expand() * x.d
        return Interval._make(lo, hi, d)
    a, b = _domain("power (non-integer exponent)", x.lo, x.hi, 0.0)
    with np.errstate(divide="ignore", over="ignore"):
        pa, pb = np.power(a, p), np.power(b, p)
    if p > 0:
        lo, hi = np.maximum(_tdn(pa), 0.0), _tup(pb)
    else:
        lo, hi = np.maximum(_tdn(pb), 0.0), _tup(pa)
    d = None
    if x.d is not None:
        xv = Interval._make(a, b)
        d = (p * _power(xv, _as_interval(p - 1.0)))._expand() * x.d
    return Interval._make(lo, hi, d)


def _select(u: Interval, v: Interval, lo, hi, first_wins, second_wins) -> Interval:
    """Gradient of min/max: the winner's, or the hull of both where they overlap."""
    g = _n_grad(u, v)
    if g is None:
        return Interval._make(lo, hi)
    shape = lo.shape
    du = _broadcast_d(u.d if u.d is not None else _zero_d(u.shape, g), shape)
    dv = _broadcast_d(v.d if v.d is not None else _zero_d(v.shape, g), shape)
    fw = np.broadcast_to(first_wins, shape)[..., None]
    sw = np.broadcast_to(second_wins, shape)[..., None]
    h = _hull(du, dv)
    dlo = np.where(fw, du.lo, np.where(sw, dv.lo, h.lo))
    dhi = np.where(fw, du.hi, np.where(sw, dv.hi, h.hi))
    return Interval._make(lo, hi, Interval._make(dlo, dhi))


def _minimum(u: Interval, v: Interval) -> Interval:
    lo, hi = np.minimum(u.lo, v.lo), np.minimum(u.hi, v.hi)
    return _select(u, v, lo, hi, u.hi <= v.lo, v.hi <= u.lo)


def _maximum(u: Interval, v: Interval) -> Interval:
    lo, hi = np.maximum(u.lo, v.lo), np.maximum(u.hi, v.hi)
    return _select(u, v, lo, hi, u.lo >= v.hi, v.lo >= u.hi)


def _clip(x, a_min=None, a_max=None, **kwargs):
    if kwargs:
        raise TypeError(f"numpy.clip on an Interval: options {sorted(kwargs)} are not supported")
    x = _as_interval(x)
    if a_max is not None:
        x = _minimum(x, _as_interval(a_max))
    if a_min is not None:
        x = _maximum(x, _as_interval(a_min))
    return x


def _abs_impl(x: Interval) -> Interval:
    lo, hi = _r_abs(x.lo, x.hi)
    d = None
    if x.d is not None:
        sign = np.where(x.lo >= 0, 1.0, np.where(x.hi <= 0, -1.0, 0.0))
        s_lo = np.where(sign == 0, -1.0, sign)
        s_hi = np.where(sign == 0, 1.0, sign)
        d = Interval._make(s_lo, s_hi)._expand() * x.d
    return Interval._make(lo, hi, d)


def _sinc_deriv(x: Interval) -> Interval:
    """Enclosure of ``sinc'(x) = (x cos x - sin x) / x**2`` (0 at 0)."""
    a, b = x.lo, x.hi
    t = _SINC_TAYLOR
    lo = np.full(np.shape(a), _INF)
    hi = np.full(np.shape(a), -_INF)
    # |x| <= t: -x/3 + x^3/30 - x^5/840 + R, |R| <= |x|^7/45360 (alternating, decreasing terms)
    ma, mb = np.maximum(a, -t), np.minimum(b, t)
    has = ma <= mb
    xm = Interval._make(np.where(has, ma, 0.0), np.where(has, mb, 0.0))
    x2 = _square(xm)
    poly = xm * (-1.0 / 3.0 + x2 * (1.0 / 30.0 - x2 / 840.0))
    r = _up(np.maximum(np.abs(xm.lo), np.abs(xm.hi)) ** 7 / 45360.0, 4)
    lo = np.where(has, np.minimum(lo, _dn(poly.lo - r)), lo)
    hi = np.where(has, np.maximum(hi, _up(poly.hi + r)), hi)
    # |x| >= t: the closed form (no zero in the denominator)
    for side_has, ea, eb in (
        (a < -t, a, np.minimum(b, -t)),
        (b > t, np.maximum(a, t), b),
    ):
        xe = Interval._make(np.where(side_has, ea, 1.0), np.where(side_has, eb, 1.0))
        de = (xe * np.cos(xe) - np.sin(xe)) / _square(xe)
        lo = np.where(side_has, np.minimum(lo, de.lo), lo)
        hi = np.where(side_has, np.maximum(hi, de.hi), hi)
    return Interval._make(lo, hi)


def _sinc_interval(x: Interval) -> Interval:
    lo, hi = _r_sinc(x.lo, x.hi)
    d = None if x.d is None else _sinc_deriv(x._value())._expand() * x.d
    return Interval._make(lo, hi, d)


def sinc(x):
    """Unnormalised sinc, ``sin(x) / x`` with ``sinc(0) = 1``, on arrays and on intervals.

    Parameters
    ----------
    x : array_like or Interval, any shape  [rad]

    Returns
    -------
    numpy.ndarray or Interval, shape of ``x``
        On an `Interval`, a rigorous enclosure of the range: sinc is even and strictly
        decreasing on ``[0, 4.4]`` (its first minimum is at 4.4934), so on that piece the range
        is given by the ends of ``|x|``; beyond it ``sin(x) / x`` is evaluated in interval
        arithmetic (``x`` is then away from 0).  Note that ``np.sinc`` is the normalised
        ``sin(pi x) / (pi x)``; both work on intervals.

    Examples
    --------
    >>> float(sinc(0.0)), round(float(sinc(np.pi / 2)), 6)
    (1.0, 0.63662)
    """
    if isinstance(x, Interval):
        return _sinc_interval(x)
    x = _f(x)
    return _sinc_point(np.abs(x)) * 1.0


def _np_sinc(x):
    if isinstance(x, Interval):
        return _sinc_interval(_mul(x, Interval._make(_dn(np.pi), _up(np.pi))))
    return np.sinc(x)


_UFUNCS: dict[str, Callable] = {
    "add": _add,
    "subtract": _sub,
    "multiply": _mul,
    "true_divide": _div,
    "divide": _div,
    "negative": _neg,
    "positive": _pos,
    "power": _power,
    "float_power": _power,
    "square": _square,
    "reciprocal": lambda x: _div(_as_interval(1.0), x),
    "absolute": _abs_impl,
    "fabs": _abs_impl,
    "minimum": _minimum,
    "maximum": _maximum,
    "fmin": _minimum,
    "fmax": _maximum,
    "clip": lambda x, a, b: _clip(x, a, b),
    "sqrt": _unary(_r_sqrt, lambda x, y: 0.5 / y),
    "cbrt": _unary(_monotone(np.cbrt), lambda x, y: 1.0 / (3.0 * _square(y))),
    "exp": _unary(_monotone(np.exp, (0.0, _INF)), lambda x, y: y),
    "expm1": _unary(_monotone(np.expm1, (-1.0, _INF)), lambda x, y: y + 1.0),
    "log": _unary(_r_log, lambda x, y: 1.0 / x),
    "log1p": _unary(_r_log1p, lambda x, y: 1.0 / (1.0 + x)),
    "sin": _unary(_r_sin, lambda x, y: np.cos(x)),
    "cos": _unary(_r_cos, lambda x, y: -np.sin(x)),
    "tan": _unary(_r_tan, lambda x, y: 1.0 + _square(y)),
    "tanh": _unary(_monotone(np.tanh, (-1.0, 1.0)), lambda x, y: 1.0 - _square(y)),
    "sinh": _unary(_monotone(np.sinh), lambda x, y: np.cosh(x)),
    "cosh": _unary(_r_cosh, lambda x, y: np.sinh(x)),
    "arctan": _unary(
        _monotone(np.arctan, (_dn(-np.pi / 2), _up(np.pi / 2))),
        lambda x, y: 1.0 / (1.0 + _square(x)),
    ),
    "arcsin": _unary(_r_arcsin, lambda x, y: 1.0 / np.sqrt(1.0 - _square(x))),
    "arccos": _unary(_r_arccos, lambda x, y: -1.0 / np.sqrt(1.0 - _square(x))),
}


# --------------------------------------------------------------------------- array functions


def _stack(arrays, axis=0, **kwargs):
    if kwargs:
        raise TypeError(f"numpy.stack on an Interval: options {sorted(kwargs)} are not supported")
    ivs = [_as_interval(a) for a in arrays]
    return _join(ivs, axis, np.stack, new_axis=True)


def _concatenate(arrays, axis=0, **kwargs):
    if kwargs:
        raise TypeError(
            f"numpy.concatenate on an Interval: options {sorted(kwargs)} are not supported"
        )
    ivs = [_as_interval(a) for a in arrays]
    return _join(ivs, axis, np.concatenate, new_axis=False)


def _join(ivs, axis, fun, *, new_axis):
    lo = fun([iv.lo for iv in ivs], axis=axis)
    hi = fun([iv.hi for iv in ivs], axis=axis)
    g = _n_grad(*ivs)
    d = None
    if g is not None:
        ax = axis % lo.ndim
        ds = [iv.d if iv.d is not None else _zero_d(iv.shape, g) for iv in ivs]
        d = Interval._make(fun([x.lo for x in ds], axis=ax), fun([x.hi for x in ds], axis=ax))
    return Interval._make(lo, hi, d)


def _hstack(tup, **kwargs):
    ivs = [_as_interval(a) for a in tup]
    return _concatenate(ivs, axis=0 if ivs[0].ndim == 1 else 1, **kwargs)


def _column_stack(tup):
    ivs = [_as_interval(a) for a in tup]
    ivs = [iv[:, None] if iv.ndim == 1 else iv for iv in ivs]
    return _concatenate(ivs, axis=1)


def _expand_dims(a, axis):
    iv = _as_interval(a)
    lo = np.expand_dims(iv.lo, axis)
    d = None
    if iv.d is not None:
        ax = axis % lo.ndim
        d = Interval._make(np.expand_dims(iv.d.lo, ax), np.expand_dims(iv.d.hi, ax))
    return Interval._make(lo, np.expand_dims(iv.hi, axis), d)


def _broadcast_to(a, shape, **kwargs):
    iv = _as_interval(a)
    d = None if iv.d is None else _broadcast_d(iv.d, shape)
    return Interval._make(np.broadcast_to(iv.lo, shape), np.broadcast_to(iv.hi, shape), d)


def _sum(a, axis=None, **kwargs):
    if kwargs:
        raise TypeError(f"numpy.sum on an Interval: options {sorted(kwargs)} are not supported")
    iv = _as_interval(a)
    if axis is None:
        iv = Interval._make(
            iv.lo.reshape(-1),
            iv.hi.reshape(-1),
            None
            if iv.d is None
            else Interval._make(
                iv.d.lo.reshape(-1, iv.d.lo.shape[-1]), iv.d.hi.reshape(-1, iv.d.hi.shape[-1])
            ),
        )
        axis = 0
    ax = axis % iv.ndim
    moved = _moveaxis_first(iv, ax)
    total = moved[0]
    for k in range(1, moved.shape[0]):
        total = total + moved[k]
    return total


def _moveaxis_first(iv: Interval, ax: int) -> Interval:
    d = None
    if iv.d is not None:
        d = Interval._make(np.moveaxis(iv.d.lo, ax, 0), np.moveaxis(iv.d.hi, ax, 0))
    return Interval._make(np.moveaxis(iv.lo, ax, 0), np.moveaxis(iv.hi, ax, 0), d)


def _shape(a):
    return _as_interval(a).shape


def _ndim(a):
    return _as_interval(a).ndim


def _like(value):
    def impl(a, *args, **kwargs):
        iv = _as_interval(a)
        v = np.full(iv.shape, value, dtype=float)
        g = _n_grad(iv)
        return Interval._make(v, v, None if g is None else _zero_d(iv.shape, g))

    return impl


_FUNCTIONS: dict[Callable, Callable] = {
    np.stack: _stack,
    np.concatenate: _concatenate,
    np.hstack: _hstack,
    np.column_stack: _column_stack,
    np.expand_dims: _expand_dims,
    np.broadcast_to: _broadcast_to,
    np.clip: _clip,
    np.sum: _sum,
    np.sinc: _np_sinc,
    np.shape: _shape,
    np.ndim: _ndim,
    np.zeros_like: _like(0.0),
    np.ones_like: _like(1.0),
}


# --------------------------------------------------------------------------- branch and bound


@dataclass(frozen=True)
class FunctionBounds:
    """Bounds of a vector function over a box, from `bound_function`.

    Attributes
    ----------
    low, high : numpy.ndarray, shape (q,)
        Outer bounds: ``low <= f(x) <= high`` for every ``x`` in the box (rigorous, theory
        section 11).
    inner_low, inner_high : numpy.ndarray, shape (q,)
        Smallest and largest values of ``f`` found at sampled points (attained, up to the
        rounding of one float evaluation).
    gap : float
        ``max(inner_low - low, high - inner_high)`` over the components: the true extremes lie
        within ``gap`` of the outer bounds.
    tol : float
        The requested gap.
    method : str
        How the bounds were obtained, as a sentence.
    n_boxes : int
        Boxes evaluated.
    converged : bool
        Whether ``gap <= tol`` was reached within the box budget.
    """

    low: np.ndarray
    high: np.ndarray
    inner_low: np.ndarray
    inner_high: np.ndarray
    gap: float
    tol: float
    method: str
    n_boxes: int
    converged: bool


def bound_function(
    fun: Callable,
    box,
    *,
    tol: float = 1e-6,
    max_boxes: int = DEFAULT_MAX_BOXES,
) -> FunctionBounds:
    """Rigorous bounds of ``fun`` over a box by interval branch and bound.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> (..., q)`` (or ``(...,)`` for a scalar function) for ``x`` of shape
        ``(..., n)``, written with numpy so that it also evaluates on an `Interval` box.
    box : array_like, shape (n, 2)
        ``(low, high)`` per variable, ``low < high``, finite.
    tol : float
        Requested gap between the outer (rigorous) and inner (attained) bounds, absolute, in
        the unit of each component.
    max_boxes : int
        Budget of boxes evaluated; when it is exhausted the result has ``converged=False``
        (its outer bounds are still rigorous, only wider than ``tol``).

    Returns
    -------
    FunctionBounds

    Notes
    -----
    Each box gets two enclosures, the natural interval extension and the mean-value form
    ``f(c) + F'(X) (X - c)`` (interval gradients by forward differentiation), and keeps their
    intersection; the mean-value form's excess shrinks with the square of the box width, which
    makes ``tol = 1e-6`` reachable.  Inner bounds are float values of ``f`` at box centres and
    at the vertex that the gradient's sign points to.  A box is discarded once its enclosure
    lies within ``tol / 2`` of the inner bounds (it can no longer move the outer bound by more
    than that, or by 1000 ulps of the values when that is larger: no enclosure is tighter than
    their rounding); the others are split in half, all at once, along the side that contributes
    most to the mean-value enclosure of the component furthest from its inner bound (the widest
    side relative to the box where the gradient is unbounded), until none is left or the budget
    is spent.  See theory section 11.

    Raises
    ------
    InvalidInputError
        Bad box, tolerance or budget, a function that returns NaN or the wrong shape.
    TypeError
        ``fun`` uses a numpy function that `Interval` does not support (the message names it).
    """
    tol = check_positive("tol", tol)
    max_boxes = check_count("max_boxes", max_boxes)
    box = _as_box("box", box)
    return _branch_and_bound(fun, box, tol, max_boxes)


def _as_box(name: str, box) -> np.ndarray:
    try:
        arr = np.asarray(box, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name}: expected a sequence of (low, high) pairs or an (n, 2) array but found "
            f"{box!r} ({exc})"
        ) from exc
    if arr.ndim == 1 and arr.shape == (2,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise InvalidInputError(
            f"{name}: expected a sequence of (low, high) pairs or an (n, 2) array but found "
            f"shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        i = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise InvalidInputError(
            f"{name}: expected finite bounds but found {arr[i].tolist()} for variable {i}"
        )
    bad = arr[:, 0] >= arr[:, 1]
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidInputError(
            f"{name}: expected low < high but found {arr[i].tolist()} for variable {i}; a "
            "variable with a fixed value belongs in the function, not in the box"
        )
    return arr


def _float_eval(fun, x, q_scalar) -> np.ndarray:
    y = np.asarray(fun(x), dtype=float)
    if q_scalar:
        y = y[..., None]
    bad = ~np.isfinite(y)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0][:2]) if y.ndim == 2 else (0, 0)
        raise InvalidInputError(
            f"fun: returned {y[i, j]} at x={x[i].tolist()}: the function is not defined (or "
            "not finite) on all of the box; shrink the box or rewrite the function"
        )
    return y


def _enclose(fun, lo, hi, q_scalar):
    """Natural and mean-value enclosures of boxes ``[lo, hi] (M, n)``; returns ends and grads."""
    X = Interval._seeded(lo, hi)
    Y = _as_interval(fun(X))
    if q_scalar:
        Y = Y[..., None]
    e_lo, e_hi = Y.lo, Y.hi
    c = 0.5 * lo + 0.5 * hi
    if Y.d is None:  # constant function
        return e_lo, e_hi, None
    G = Y.d  # (M, q, n)
    Yc = _as_interval(fun(Interval._make(c, c)))
    if q_scalar:
        Yc = Yc[..., None]
    dx = Interval._make(_dn(lo - c), _up(hi - c))
    terms = G * Interval._make(dx.lo[:, None, :], dx.hi[:, None, :])
    mv = Yc
    for k in range(lo.shape[1]):
        mv = mv + terms[..., k]
    ok = np.isfinite(mv.lo) & np.isfinite(mv.hi)
    e_lo = np.where(ok, np.maximum(e_lo, mv.lo), e_lo)
    e_hi = np.where(ok, np.minimum(e_hi, mv.hi), e_hi)
    return e_lo, e_hi, G


def _inner_points(lo, hi, G):
    """Centres and, per component, the vertices the gradient points to (for min and max)."""
    c = 0.5 * lo + 0.5 * hi
    if G is None:
        return c
    glo, ghi = G.lo, G.hi  # (M, q, n)
    lo_, hi_, c_ = lo[:, None, :], hi[:, None, :], c[:, None, :]
    vmin = np.where(glo > 0, lo_, np.where(ghi < 0, hi_, c_))
    vmax = np.where(glo > 0, hi_, np.where(ghi < 0, lo_, c_))
    return c, vmin, vmax


def _branch_and_bound(fun, box, tol, max_boxes) -> FunctionBounds:
    _CLIPPED.clear()
    n = box.shape[0]
    lo0, hi0 = box[:, 0].copy(), box[:, 1].copy()
    scale = hi0 - lo0
    centre = 0.5 * (lo0 + hi0)
    y0 = np.asarray(fun(centre[None, :]), dtype=float)
    if y0.ndim == 1 and y0.shape == (1,):
        q_scalar, q = True, 1
    elif y0.ndim == 2 and y0.shape[0] == 1:
        q_scalar, q = False, y0.shape[1]
    else:
        raise InvalidInputError(
            f"fun: expected shape (N, q) (or (N,)) for x of shape (N, {n}) but found "
            f"{y0.shape} for N = 1"
        )
    # inner start: centre, corners (n <= 10) and a fixed low-discrepancy set of points
    pts = [centre[None, :]]
    if n <= 10:
        bits = (np.arange(2**n)[:, None] >> np.arange(n)[None, :]) & 1
        pts.append(np.where(bits == 1, hi0, lo0))
    frac = (np.arange(1, 257)[:, None] * (np.sqrt(np.arange(2, 2 + n) * 1.0 + 0.5) % 1.0)) % 1.0
    pts.append(lo0 + frac * scale)
    start = np.concatenate(pts)
    ys = _float_eval(fun, start, q_scalar)
    inner_lo, inner_hi = ys.min(0), ys.max(0)

    act_lo, act_hi = lo0[None, :], hi0[None, :]
    enc_lo, enc_hi, G = _enclose(fun, act_lo, act_hi, q_scalar)
    contrib = _contributions(act_lo, act_hi, G, q)
    if enc_lo.shape != (1, q):
        raise InvalidInputError(
            f"fun: on an Interval box of shape (1, {n}) it returned shape {enc_lo.shape}, "
            f"but on an array {y0.shape}; the function must treat both alike"
        )
    inner_lo, inner_hi = _update_inner(fun, act_lo, act_hi, G, inner_lo, inner_hi, q_scalar)
    done_lo, done_hi = np.full(q, _INF), np.full(q, -_INF)
    n_boxes = 1
    converged = False
    while True:
        # no enclosure can be tighter than the rounding of the values themselves
        target = np.maximum(0.5 * tol, 1e3 * _EPS * np.maximum(np.abs(inner_lo), np.abs(inner_hi)))
        need_lo = enc_lo < inner_lo - target
        need_hi = enc_hi > inner_hi + target
        need = need_lo.any(1) | need_hi.any(1)
        if (~need).any():
            done_lo = np.minimum(done_lo, enc_lo[~need].min(0))
            done_hi = np.maximum(done_hi, enc_hi[~need].max(0))
        act_lo, act_hi, enc_lo, enc_hi = act_lo[need], act_hi[need], enc_lo[need], enc_hi[need]
        contrib = contrib[need]
        if not len(act_lo):
            converged = True
            break
        m = len(act_lo)
        if n_boxes + 2 * min(m, _MAX_SPLIT) > max_boxes:
            break
        if m > _MAX_SPLIT:
            with np.errstate(invalid="ignore"):
                excess = np.maximum((inner_lo - enc_lo).max(1), (enc_hi - inner_hi).max(1))
            order = np.argsort(-excess)
            pick, rest = order[:_MAX_SPLIT], order[_MAX_SPLIT:]
        else:
            pick, rest = np.arange(m), np.arange(0)
        p_lo, p_hi = act_lo[pick], act_hi[pick]
        rows = np.arange(len(pick))
        k = _split_dimension(
            p_lo, p_hi, scale, contrib[pick], enc_lo[pick], enc_hi[pick], inner_lo, inner_hi
        )
        cut = 0.5 * p_lo[rows, k] + 0.5 * p_hi[rows, k]
        left_hi = p_hi.copy()
        left_hi[rows, k] = cut
        right_lo = p_lo.copy()
        right_lo[rows, k] = cut
        c_lo = np.concatenate([p_lo, right_lo])
        c_hi = np.concatenate([left_hi, p_hi])
        ce_lo, ce_hi, G = _enclose(fun, c_lo, c_hi, q_scalar)
        c_contrib = _contributions(c_lo, c_hi, G, q)
        # a child's range lies inside its parent's: keep the tighter of the two enclosures
        ce_lo = np.maximum(ce_lo, np.concatenate([enc_lo[pick]] * 2))
        ce_hi = np.minimum(ce_hi, np.concatenate([enc_hi[pick]] * 2))
        inner_lo, inner_hi = _update_inner(fun, c_lo, c_hi, G, inner_lo, inner_hi, q_scalar)
        n_boxes += len(c_lo)
        act_lo = np.concatenate([c_lo, act_lo[rest]])
        act_hi = np.concatenate([c_hi, act_hi[rest]])
        enc_lo = np.concatenate([ce_lo, enc_lo[rest]])
        enc_hi = np.concatenate([ce_hi, enc_hi[rest]])
        contrib = np.concatenate([c_contrib, contrib[rest]])
    low = np.minimum(done_lo, enc_lo.min(0)) if len(enc_lo) else done_lo
    high = np.maximum(done_hi, enc_hi.max(0)) if len(enc_hi) else done_hi
    if np.any(low > inner_lo) or np.any(high < inner_hi):
        # an attained value outside the enclosure: some interval rule is not an enclosure
        # for this function; never report such bounds as rigorous
        j = int(np.argmax((low > inner_lo) | (high < inner_hi)))
        raise FuzzyPDCError(
            f"internal error in fuzzypdc.ts.bounds: output {j} attains values in "
            f"[{inner_lo[j]!r}, {inner_hi[j]!r}] but its enclosure is [{low[j]!r}, "
            f"{high[j]!r}]; the interval evaluation of this function is not sound (please "
            "report it with the function); bound it on a grid only with care"
        )
    with np.errstate(invalid="ignore"):
        gap = float(np.max(np.maximum(inner_lo - low, high - inner_hi)))
    converged = converged and gap <= tol
    how = (
        f"gap {gap:.3g} <= tol {tol:g}"
        if converged
        else f"NOT converged: gap {gap:.3g} > tol {tol:g} when the budget of {max_boxes} boxes "
        "ran out (the outer bounds are still rigorous, only wider; raise max_boxes, loosen tol "
        "or shrink the box)"
    )
    method = (
        f"interval branch and bound over the box ({n_boxes} boxes; natural and mean-value "
        f"interval enclosures, outward rounding, transcendental functions widened by "
        f"{TRANSCENDENTAL_ULPS} ulps): outer bounds are rigorous, inner bounds are attained "
        f"values, {how}"
    )
    if _CLIPPED:
        method += (
            f"; note: the argument enclosures of numpy.{', numpy.'.join(sorted(_CLIPPED))} "
            "reached outside the function's domain and were clipped to it, so the bounds hold "
            "where the function is defined: make sure it is defined (not NaN) on the whole box"
        )
    return FunctionBounds(
        low=low,
        high=high,
        inner_low=inner_lo,
        inner_high=inner_hi,
        gap=gap,
        tol=tol,
        method=method,
        n_boxes=int(n_boxes),
        converged=bool(converged),
    )


def _contributions(lo, hi, G, q):
    """``|F'_jk(X)| w_k`` (M, q, n): how much side k widens the mean-value enclosure of f_j."""
    if G is None:
        return np.zeros((lo.shape[0], q, lo.shape[1]))
    mag = np.maximum(np.abs(G.lo), np.abs(G.hi))
    with np.errstate(invalid="ignore", over="ignore"):
        return mag * (hi - lo)[:, None, :]


def _split_dimension(lo, hi, scale, contrib, enc_lo, enc_hi, inner_lo, inner_hi):
    """The side to halve: the largest contribution to the worst component's enclosure.

    Where the gradient is not finite (the mean-value form is void), the widest side relative
    to the initial box.
    """
    rel = (hi - lo) / scale
    with np.errstate(invalid="ignore"):
        excess = np.maximum(inner_lo - enc_lo, enc_hi - inner_hi)  # (M, q)
    excess = np.where(np.isnan(excess), np.inf, excess)
    j = np.argmax(excess, axis=1)
    rows = np.arange(lo.shape[0])
    c = contrib[rows, j, :]
    ok = np.isfinite(c).all(axis=1) & (c.max(axis=1) > 0)
    # a tiny share of the relative width breaks ties and keeps every side shrinking
    score = np.where(ok[:, None], c / np.where(ok, c.max(axis=1), 1.0)[:, None] + 1e-3 * rel, rel)
    return np.argmax(score, axis=1)


def _update_inner(fun, lo, hi, G, inner_lo, inner_hi, q_scalar):
    pts = _inner_points(lo, hi, G)
    if G is None:
        y = _float_eval(fun, pts, q_scalar)
        return np.minimum(inner_lo, y.min(0)), np.maximum(inner_hi, y.max(0))
    c, vmin, vmax = pts
    m, q, n = vmin.shape
    yc = _float_eval(fun, c, q_scalar)
    ymin = _float_eval(fun, vmin.reshape(m * q, n), q_scalar).reshape(m, q, q)
    ymax = _float_eval(fun, vmax.reshape(m * q, n), q_scalar).reshape(m, q, q)
    diag = np.arange(q)
    lo_vals = np.minimum(yc.min(0), ymin[:, diag, diag].min(0))
    hi_vals = np.maximum(yc.max(0), ymax[:, diag, diag].max(0))
    return np.minimum(inner_lo, lo_vals), np.maximum(inner_hi, hi_vals)


# --------------------------------------------------------------------------- premise bounds


@dataclass(frozen=True)
class PremiseBounds:
    """Bounds of premise functions over a state box (and a parameter box), `premise_bounds`.

    Attributes
    ----------
    low, high : numpy.ndarray, shape (q,)
        Rigorous outer bounds of each premise.
    inner_low, inner_high : numpy.ndarray, shape (q,)
        Attained extremes (values at sampled points).
    gap, tol, method, n_boxes, converged
        As in `FunctionBounds`.
    names : tuple of str, length q
        Premise names.
    state_box : numpy.ndarray, shape (n, 2)
    param_box : numpy.ndarray, shape (k, 2), or None
    """

    low: np.ndarray
    high: np.ndarray
    inner_low: np.ndarray
    inner_high: np.ndarray
    gap: float
    tol: float
    method: str
    n_boxes: int
    converged: bool
    names: tuple[str, ...]
    state_box: np.ndarray = field(repr=False)
    param_box: np.ndarray | None = field(default=None, repr=False)

    @property
    def constant(self) -> np.ndarray:
        """Which premises do not vary over the box (attained range below ``tol``)."""
        return (self.inner_high - self.inner_low) <= self.tol

    def premises(self) -> tuple[PremiseVariable, ...]:
        """The premise variables ``[low, high]`` (outer bounds) for a sector T-S model.

        Raises
        ------
        InvalidInputError
            If a premise is constant over the box (a sector model needs ``low < high``).
        """
        out = []
        for j, name in enumerate(self.names):
            if self.constant[j]:
                raise InvalidInputError(
                    f"premise {name!r}: it is constant over the box (it varies by at most "
                    f"{self.tol:g}: [{self.inner_low[j]:.12g}, {self.inner_high[j]:.12g}]), so "
                    "it is not a premise: fold its value into the constant part of A(z), B(z) "
                    "and drop it, or check that the state box is the intended one"
                )
            out.append(PremiseVariable(name, float(self.low[j]), float(self.high[j])))
        return tuple(out)

    def summary(self) -> str:
        """Bounds per premise and the method, as text."""
        lines = [f"premise bounds ({'converged' if self.converged else 'NOT converged'}):"]
        width = max(len(s) for s in self.names)
        for j, name in enumerate(self.names):
            note = "  (constant over the box)" if self.constant[j] else ""
            lines.append(
                f"  {name:<{width}}  [{self.low[j]:.10g}, {self.high[j]:.10g}]  attained "
                f"[{self.inner_low[j]:.10g}, {self.inner_high[j]:.10g}]{note}"
            )
        lines.append(f"method: {self.method}")
        return "\n".join(lines)


def premise_bounds(
    z: Callable,
    state_box,
    *,
    param_box=None,
    tol: float = 1e-6,
    names=None,
    max_boxes: int = DEFAULT_MAX_BOXES,
) -> PremiseBounds:
    """Rigorous bounds of premise functions over a state box (and a parameter box).

    Parameters
    ----------
    z : callable
        ``z(x) -> (..., q)`` for ``x`` of shape ``(..., n)``, or ``z(x, p)`` with ``p`` of shape
        ``(..., k)`` when ``param_box`` is given.  Write it with numpy (``x[..., 0]``,
        ``np.cos``, ``np.stack([...], axis=-1)``): it is evaluated on arrays and on `Interval`
        boxes.  Use `sinc` for ``sin(x)/x``.
    state_box : array_like, shape (n, 2)
        ``(low, high)`` per state, in the states' units.
    param_box : array_like, shape (k, 2), optional
        ``(low, high)`` per uncertain parameter; the bounds then hold for every parameter in it.
    tol : float
        Requested gap between rigorous and attained bounds (absolute, per premise).
    names : sequence of str, length q, optional
        Premise names (default ``z1 .. zq``).
    max_boxes : int
        Budget of the branch and bound (see `bound_function`).

    Returns
    -------
    PremiseBounds

    Raises
    ------
    InvalidInputError
        A bad box (NaN, ``low >= high``, wrong shape), a ``z`` that fails, returns the wrong
        shape or NaN, uses a numpy function intervals do not support (named in the message),
        or a premise that is unbounded on the box.

    Examples
    --------
    >>> b = premise_bounds(lambda x: sinc(x)[..., :1], [(-np.pi / 2, np.pi / 2)])
    >>> bool(b.converged), round(float(b.low[0]), 6), round(float(b.high[0]), 6)
    (True, 0.63662, 1.0)
    """
    tol = check_positive("tol", tol)
    max_boxes = check_count("max_boxes", max_boxes)
    sbox = _as_box("state_box", state_box)
    pbox = None if param_box is None else _as_box("param_box", param_box)
    if not callable(z):
        raise InvalidInputError(f"z: expected a callable z(x) or z(x, p) but found {z!r}")
    n = sbox.shape[0]
    box = sbox if pbox is None else np.concatenate([sbox, pbox])

    def fun(y):
        if pbox is None:
            return z(y[..., :n])
        return z(y[..., :n], y[..., n:])

    centre = 0.5 * (box[:, 0] + box[:, 1])[None, :]
    where = "z(x)" if pbox is None else "z(x, p)"
    try:
        y0 = np.asarray(fun(centre), dtype=float)
    except Exception as exc:
        raise InvalidInputError(
            f"z: evaluating {where} on a batch of shape (1, {box.shape[0] if pbox is None else n})"
            f"{'' if pbox is None else f' and p of shape (1, {pbox.shape[0]})'} failed "
            f"({type(exc).__name__}: {exc}); z must accept x of shape (N, n)"
            f"{'' if pbox is None else ' and p of shape (N, k)'} and return (N, q)"
        ) from exc
    if y0.ndim != 2 or y0.shape[0] != 1:
        raise InvalidInputError(
            f"z: expected {where} to return shape (N, q) for x of shape (N, {n}) but found "
            f"{y0.shape} for N = 1; return np.stack([z1, z2, ...], axis=-1)"
        )
    q = y0.shape[1]
    if names is None:
        names = tuple(f"z{j + 1}" for j in range(q))
    else:
        names = tuple(names)
        if len(names) != q or not all(isinstance(s, str) and s for s in names):
            raise InvalidInputError(
                f"names: expected {q} non-empty strings (one per premise z returns) but found "
                f"{names!r}"
            )
        if len(set(names)) != q:
            raise InvalidInputError(f"names: expected distinct names but found {names!r}")
    try:
        res = _branch_and_bound(fun, box, tol, max_boxes)
    except InvalidInputError as exc:
        raise InvalidInputError(f"z: {exc}".replace("fun: ", "")) from exc
    except (TypeError, ValueError, AttributeError, IndexError) as exc:
        raise InvalidInputError(
            f"z: {where} could not be evaluated on an Interval box ({type(exc).__name__}: "
            f"{exc}). Write z with the numpy functions fuzzypdc.ts.bounds.Interval supports and "
            "use fuzzypdc.ts.bounds.sinc for sin(x)/x (np.sinc is sin(pi x)/(pi x))"
        ) from exc
    unbounded = ~(np.isfinite(res.low) & np.isfinite(res.high))
    if unbounded.any():
        j = int(np.argmax(unbounded))
        raise InvalidInputError(
            f"premise {names[j]!r}: unbounded over the box (enclosure [{res.low[j]}, "
            f"{res.high[j]}]): a denominator can reach 0 (or a pole of tan) inside the box; "
            "shrink the box so that the premise stays finite"
        )
    return PremiseBounds(
        low=res.low,
        high=res.high,
        inner_low=res.inner_low,
        inner_high=res.inner_high,
        gap=res.gap,
        tol=res.tol,
        method=res.method,
        n_boxes=res.n_boxes,
        converged=res.converged,
        names=names,
        state_box=sbox,
        param_box=pbox,
    )
