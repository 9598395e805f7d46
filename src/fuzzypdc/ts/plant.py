"""A nonlinear plant stated once, and its exact T-S model by sector nonlinearity.

The user writes the plant ``x' = f(x, u, p)`` and its factorisation
``f(x, u, p) = A(z) x + B(z) u`` with premises ``z = premises(x, p)``, ``A`` and ``B``
multi-affine in ``z`` (SPEC section 5, theory section 2).  `NonlinearPlant` checks the
factorisation at random points of the box (`NonlinearPlant.check_factorisation`, the most
common mistake), bounds the premises rigorously over the state box (and the parameter box) with
`fuzzypdc.ts.bounds.premise_bounds`, and builds the T-S model with
`fuzzypdc.ts.model.TSModel.from_functions` (`NonlinearPlant.ts_model`); the bounds and the
method that produced them stay with the plant (`NonlinearPlant.bounds`, `summary`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import KW_ONLY, dataclass, field

import numpy as np

from fuzzypdc._validation import check_count, check_positive, check_seed
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.ts.bounds import DEFAULT_MAX_BOXES, PremiseBounds, _as_box, premise_bounds
from fuzzypdc.ts.model import TSModel

__all__ = ["NonlinearPlant", "FactorisationCheck", "FACTORISATION_RTOL"]

#: Default relative tolerance of `NonlinearPlant.check_factorisation`.
FACTORISATION_RTOL = 1e-8


@dataclass(frozen=True)
class FactorisationCheck:
    """Result of `NonlinearPlant.check_factorisation` (raised on a mismatch, else returned).

    Attributes
    ----------
    n_points : int
        Points of the box at which ``f`` and ``A(z) x + B(z) u`` were compared.
    max_error : float
        Largest relative difference found (relative to ``max(1, |f|)`` per point).
    rtol : float
        The tolerance it was held to.
    """

    n_points: int
    max_error: float
    rtol: float


@dataclass(frozen=True, eq=False)
class NonlinearPlant:
    """A nonlinear plant ``x' = f(x, u, p)`` with a sector-nonlinearity factorisation.

    Parameters
    ----------
    f : callable
        ``f(x, u, p) -> x'`` with ``x (N, n)``, ``u (N, m)``, ``p (k,)`` (None without
        parameters); returns ``(N, n)``.
    premises : callable
        ``premises(x, p) -> z (N, q)``.  Written with numpy so that it also evaluates on
        `fuzzypdc.ts.bounds.Interval` boxes (``p`` is then ``(N, k)``: index it as
        ``p[..., 0]``); use `fuzzypdc.ts.bounds.sinc` for ``sin(x)/x``.
    A, B : callable
        ``A(z) -> (n, n)`` and ``B(z) -> (n, m)`` for one premise vector ``z (q,)``, affine in
        each premise separately, such that ``f(x, u, p) = A(z) x + B(z) u`` with
        ``z = premises(x, p)``.
    state_box : array_like, shape (n, 2)
        ``(low, high)`` per state: the region where the T-S model is to be exact.
    param_box : array_like, shape (k, 2), optional
        ``(low, high)`` per uncertain parameter; the premise bounds then hold for all of it.
    nominal : array_like, shape (k,), optional
        The parameter used by `rhs` and `premises_of` when none is given (default: the centre of
        ``param_box``).  Without ``param_box`` it is a known, fixed parameter.
    state_names, input_names, premise_names : sequence of str, optional
        Labels (default ``x1..``, ``u1..``, ``z1..``).

    Raises
    ------
    InvalidInputError
        A bad box, a nominal outside the parameter box, or functions that fail or return the
        wrong shape at the centre of the box (the message names the function).

    Examples
    --------
    >>> from fuzzypdc.ts.bounds import sinc
    >>> plant = NonlinearPlant(
    ...     lambda x, u, p: np.stack([x[:, 1], -np.sin(x[:, 0]) + u[:, 0]], axis=-1),
    ...     lambda x, p: sinc(x[..., :1]),
    ...     lambda z: np.array([[0.0, 1.0], [-z[0], 0.0]]),
    ...     lambda z: np.array([[0.0], [1.0]]),
    ...     state_box=[(-1.0, 1.0), (-2.0, 2.0)],
    ... )
    >>> model = plant.ts_model()
    >>> model.n_rules, round(model.premises[0].low, 6)
    (2, 0.841471)
    """

    f: Callable
    premises: Callable
    A: Callable
    B: Callable
    _: KW_ONLY
    state_box: np.ndarray
    param_box: np.ndarray | None = None
    nominal: np.ndarray | None = None
    state_names: tuple[str, ...] | None = None
    input_names: tuple[str, ...] | None = None
    premise_names: tuple[str, ...] | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ("f", "premises", "A", "B"):
            if not callable(getattr(self, name)):
                raise InvalidInputError(
                    f"{name}: expected a callable but found {type(getattr(self, name)).__name__}"
                )
        sbox = _as_box("state_box", self.state_box)
        pbox = None if self.param_box is None else _as_box("param_box", self.param_box)
        nominal = _nominal(self.nominal, pbox)
        for name, arr in (("state_box", sbox), ("param_box", pbox), ("nominal", nominal)):
            if arr is not None:
                arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        n = sbox.shape[0]
        x0 = 0.5 * (sbox[:, 0] + sbox[:, 1])
        z0 = self._premises(x0[None, :], nominal)[0]
        _matrix("A", self.A, z0, (n, n))
        B0 = _matrix("B", self.B, z0, (n, None))
        m = B0.shape[1]
        object.__setattr__(self, "_cache", {"n_inputs": m, "n_premises": z0.shape[0]})
        self._rhs_raw(x0[None, :], np.zeros((1, m)), nominal)
        for attr, count, stem in (
            ("state_names", n, "x"),
            ("input_names", m, "u"),
            ("premise_names", z0.shape[0], "z"),
        ):
            object.__setattr__(self, attr, _names(attr, getattr(self, attr), count, stem))

    # -- sizes -------------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        """Number of states ``n``."""
        return self.state_box.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return self._cache["n_inputs"]

    @property
    def n_params(self) -> int:
        """Number of parameters ``k`` (0 without parameters)."""
        if self.nominal is None:
            return 0
        return self.nominal.shape[0]

    @property
    def n_premises(self) -> int:
        """Number of premises ``q``."""
        return self._cache["n_premises"]

    # -- evaluation --------------------------------------------------------------------------
    def rhs(self, x, u, p=None) -> np.ndarray:
        """``x' = f(x, u, p)``, batched.

        Parameters
        ----------
        x : array_like, shape (n,) or (N, n)
        u : float or array_like, shape (m,), (N, m) (or (N,) when m = 1)
            A scalar is applied to every input and every state of the batch.
        p : array_like, shape (k,), optional
            Parameter; the nominal one when None.

        Returns
        -------
        numpy.ndarray, shape of ``x``
        """
        x2, lead = self._states(x)
        u2 = self._inputs(u, x2.shape[0], lead)
        return self._rhs_raw(x2, u2, self._param(p)).reshape(lead + (self.n_states,))

    def premises_of(self, x, p=None) -> np.ndarray:
        """Premise values ``z = premises(x, p)``, shape (q,) or (N, q); nominal ``p`` if None."""
        x2, lead = self._states(x)
        return self._premises(x2, self._param(p)).reshape(lead + (self.n_premises,))

    # -- the T-S model -----------------------------------------------------------------------
    def premise_bounds(self, *, tol: float = 1e-6, max_boxes: int = DEFAULT_MAX_BOXES):
        """Rigorous premise bounds over the state box (x the parameter box), cached per tol.

        Returns
        -------
        PremiseBounds
            See `fuzzypdc.ts.bounds.premise_bounds`.
        """
        tol = check_positive("tol", tol)
        key = ("bounds", tol, int(max_boxes))
        if key not in self._cache:
            if self.param_box is not None:
                fun, pbox = self.premises, self.param_box
            else:
                nominal = self.nominal

                def fun(x):
                    return self.premises(x, nominal)

                pbox = None
            self._cache[key] = premise_bounds(
                fun,
                self.state_box,
                param_box=pbox,
                tol=tol,
                names=self.premise_names,
                max_boxes=max_boxes,
            )
        self._cache["last_bounds"] = self._cache[key]
        return self._cache[key]

    @property
    def bounds(self) -> PremiseBounds:
        """The premise bounds of the last `ts_model` (computed at ``tol=1e-6`` if none yet)."""
        if "last_bounds" not in self._cache:
            self.premise_bounds()
        return self._cache["last_bounds"]

    def ts_model(
        self, tol: float = 1e-6, *, check: bool = True, max_boxes: int = DEFAULT_MAX_BOXES
    ) -> TSModel:
        """The exact T-S model over the box, by sector nonlinearity on rigorous premise bounds.

        Parameters
        ----------
        tol : float
            Tolerance of the premise bounds (see `fuzzypdc.ts.bounds.premise_bounds`).
        check : bool
            Run `check_factorisation` first (default).
        max_boxes : int
            Budget of the premise-bound branch and bound.

        Returns
        -------
        TSModel
            ``TSModel.from_functions(A, B, bounds.premises())``; the bounds, with the sentence
            saying how they were obtained, are `bounds` (and in `summary`).

        Raises
        ------
        InvalidInputError
            The factorisation does not hold, a premise is constant or unbounded over the box,
            or ``A``, ``B`` are not affine in the premises.
        """
        if check:
            self.check_factorisation()
        bounds = self.premise_bounds(tol=tol, max_boxes=max_boxes)
        return TSModel.from_functions(self.A, self.B, bounds.premises())

    def check_factorisation(
        self, *, n: int = 200, seed: int | None = 0, rtol: float = FACTORISATION_RTOL
    ) -> FactorisationCheck:
        """Compare ``f(x, u, p)`` with ``A(z) x + B(z) u`` at points of the box.

        Parameters
        ----------
        n : int
            Random points (uniform in the state box and the parameter box; inputs standard
            normal), besides the box centre and corners (at most 64 corners).
        seed : int or None
            Seed of the random points.
        rtol : float
            Allowed difference, relative to ``max(1, |f(x, u, p)|)`` at each point.

        Returns
        -------
        FactorisationCheck

        Raises
        ------
        InvalidInputError
            At the first point where they differ, naming the point, the state component, both
            values and what to check.
        """
        n = check_count("n", n)
        rng = np.random.default_rng(check_seed("seed", seed))
        rtol = check_positive("rtol", rtol)
        box = self.state_box
        lo, hi = box[:, 0], box[:, 1]
        X = [0.5 * (lo + hi)[None, :], lo + (hi - lo) * rng.random((n, self.n_states))]
        if self.n_states <= 6:
            bits = (np.arange(2**self.n_states)[:, None] >> np.arange(self.n_states)) & 1
            X.append(np.where(bits == 1, hi, lo))
        X = np.concatenate(X)
        U = rng.standard_normal((len(X), self.n_inputs))
        if self.param_box is not None:
            plo, phi = self.param_box[:, 0], self.param_box[:, 1]
            P = [self.nominal] + [plo + (phi - plo) * rng.random(self.n_params) for _ in X[1:]]
        else:
            P = [self.nominal] * len(X)
        worst = 0.0
        for i, (x, u, p) in enumerate(zip(X, U, P)):
            want = self._rhs_raw(x[None, :], u[None, :], p)[0]
            z = self._premises(x[None, :], p)[0]
            got = (
                _matrix("A", self.A, z, (self.n_states, self.n_states)) @ x
                + _matrix("B", self.B, z, (self.n_states, self.n_inputs)) @ u
            )
            scale = max(1.0, float(np.abs(want).max()))
            err = np.abs(want - got) / scale
            j = int(np.argmax(err))
            worst = max(worst, float(err[j]))
            if err[j] > rtol:
                at_p = "" if p is None else f", p={np.round(p, 12).tolist()}"
                raise InvalidInputError(
                    f"factorisation: f(x, u, p) != A(z) x + B(z) u at x="
                    f"{np.round(x, 12).tolist()}, u={np.round(u, 12).tolist()}{at_p} (point "
                    f"{i} of {len(X)}): for state {self.state_names[j]!r} f gives "
                    f"{want[j]:.12g} but A(z) x + B(z) u gives {got[j]:.12g} (relative "
                    f"difference {err[j]:.3g} > {rtol:g}), with z = premises(x, p) = "
                    f"{np.round(z, 12).tolist()}; check that each premise is the nonlinear "
                    "factor of its matrix entry (for example sin(x1) = sinc(x1) * x1, so the "
                    "premise is sinc(x1) and the entry multiplies x1), that A and B read z and "
                    "not x, and that a parameter enters A, B only through a premise"
                )
        return FactorisationCheck(n_points=len(X), max_error=worst, rtol=rtol)

    def summary(self) -> str:
        """The plant's sizes and the premise bounds with their method, as text."""
        head = (
            f"NonlinearPlant: {self.n_states} states {list(self.state_names)}, {self.n_inputs} "
            f"inputs {list(self.input_names)}, {self.n_params} parameters, "
            f"{self.n_premises} premises {list(self.premise_names)}"
        )
        box = ", ".join(
            f"{s} in [{a:.6g}, {b:.6g}]" for s, (a, b) in zip(self.state_names, self.state_box)
        )
        lines = [head, f"state box: {box}"]
        if self.param_box is not None:
            pb = ", ".join(
                f"p{i + 1} in [{a:.6g}, {b:.6g}]" for i, (a, b) in enumerate(self.param_box)
            )
            lines.append(f"parameter box: {pb} (nominal {self.nominal.tolist()})")
        if "last_bounds" in self._cache:
            lines.append(self._cache["last_bounds"].summary())
        else:
            lines.append("premise bounds: not computed yet (ts_model() or premise_bounds())")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"NonlinearPlant(n_states={self.n_states}, n_inputs={self.n_inputs}, "
            f"n_params={self.n_params}, premises={list(self.premise_names)})"
        )

    # -- private -----------------------------------------------------------------------------
    def _param(self, p):
        if p is None:
            return self.nominal
        if self.nominal is None:
            raise InvalidInputError("p: this plant has no parameters; pass p=None")
        arr = np.asarray(p, dtype=float)
        if arr.shape != (self.n_params,) or not np.isfinite(arr).all():
            raise InvalidInputError(
                f"p: expected {self.n_params} finite numbers, shape ({self.n_params},), but "
                f"found {np.shape(p)}"
            )
        return arr

    def _states(self, x):
        arr = np.asarray(x, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.n_states:
            raise InvalidInputError(
                f"x: expected shape ({self.n_states},) or (N, {self.n_states}) but found "
                f"{arr.shape}"
            )
        return arr.reshape(-1, self.n_states), arr.shape[:-1]

    def _inputs(self, u, N, lead):
        m = self.n_inputs
        arr = np.asarray(u, dtype=float)
        if arr.ndim == 0:
            return np.full((N, m), float(arr))
        if m == 1 and arr.shape == lead and arr.ndim == 1:
            return arr.reshape(N, 1)
        if arr.shape == lead + (m,):  # one input per state: nothing to broadcast
            out = arr.reshape(N, m)
            out.flags.writeable = False  # read-only, as the broadcast view below
            return out
        try:
            return np.broadcast_to(arr, lead + (m,)).reshape(N, m)
        except ValueError:
            want = f"({m},)" if not lead else f"({m},) or {lead + (m,)}"
            raise InvalidInputError(
                f"u: expected a number or shape {want} for x of leading shape {lead} but found "
                f"{arr.shape}"
            ) from None

    def _rhs_raw(self, x, u, p):
        try:
            y = np.asarray(self.f(x, u, p), dtype=float)
        except Exception as exc:
            raise InvalidInputError(
                f"f: evaluating f(x, u, p) with x {x.shape}, u {u.shape} failed "
                f"({type(exc).__name__}: {exc}); f must accept batched x (N, n), u (N, m)"
            ) from exc
        if y.shape != x.shape:
            raise InvalidInputError(
                f"f: expected f(x, u, p) of shape {x.shape} (like x) but found {y.shape}"
            )
        return y

    def _premises(self, x, p):
        try:
            z = np.asarray(self.premises(x, p), dtype=float)
        except Exception as exc:
            raise InvalidInputError(
                f"premises: evaluating premises(x, p) with x {x.shape} failed "
                f"({type(exc).__name__}: {exc}); it must accept batched x (N, n)"
            ) from exc
        if z.ndim != 2 or z.shape[0] != x.shape[0]:
            raise InvalidInputError(
                f"premises: expected premises(x, p) of shape ({x.shape[0]}, q) but found "
                f"{z.shape}; return np.stack([z1, z2, ...], axis=-1)"
            )
        return z


def _nominal(nominal, pbox):
    if nominal is None:
        return None if pbox is None else 0.5 * (pbox[:, 0] + pbox[:, 1])
    arr = np.array(nominal, dtype=float).reshape(-1)
    if not np.isfinite(arr).all():
        raise InvalidInputError(f"nominal: expected finite numbers but found {nominal!r}")
    if pbox is not None:
        if arr.shape != (pbox.shape[0],):
            raise InvalidInputError(
                f"nominal: expected shape ({pbox.shape[0]},) (one value per parameter) but "
                f"found {np.shape(nominal)}"
            )
        outside = (arr < pbox[:, 0]) | (arr > pbox[:, 1])
        if outside.any():
            i = int(np.argmax(outside))
            raise InvalidInputError(
                f"nominal: parameter {i} = {float(arr[i])!r} is outside param_box "
                f"{pbox[i].tolist()}"
            )
    return arr


def _matrix(name, fun, z, shape):
    try:
        val = np.asarray(fun(np.array(z, dtype=float)), dtype=float)
    except Exception as exc:
        raise InvalidInputError(
            f"{name}: evaluating {name}(z) at z={np.round(z, 12).tolist()} failed "
            f"({type(exc).__name__}: {exc})"
        ) from exc
    ok = val.ndim == 2 and all(s is None or s == a for s, a in zip(shape, val.shape))
    if not ok:
        want = "(" + ", ".join("m" if s is None else str(s) for s in shape) + ")"
        raise InvalidInputError(f"{name}(z): expected shape {want} but found {val.shape}")
    return val


def _names(attr, names, count, stem):
    if names is None:
        return tuple(f"{stem}{i + 1}" for i in range(count))
    names = tuple(names)
    if len(names) != count or not all(isinstance(s, str) and s for s in names):
        raise InvalidInputError(f"{attr}: expected {count} non-empty strings but found {names!r}")
    if len(set(names)) != count:
        raise InvalidInputError(f"{attr}: expected distinct names but found {names!r}")
    return names
