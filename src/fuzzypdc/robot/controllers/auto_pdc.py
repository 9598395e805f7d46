"""A type-1 PDC controller that designs its own gains for the reference it is asked to track.

`fuzzypdc.robot.controllers.pdc.PDCController` needs a T-S model and gains made for one reference.
For comparisons over a scenario suite, and for tuning with the same harness as every other
controller, `AutoPDCController` does the design in `reset`: it builds the 16-rule T-S model of
the reference it is given (SPEC section 5) and solves the guaranteed-cost LMIs (SPEC section 6)
with its weights.  Designs are cached per reference.  A reference whose LMIs have no certified
solution gives NaN commands, so that the run counts as failed rather than silently using gains
that nothing certifies.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fuzzypdc._validation import check_positive
from fuzzypdc.robot.controllers.base import Controller

__all__ = ["AutoPDCController"]

_E0_DESIGN = np.array([-0.1, -0.1, np.deg2rad(-6.0)])  # the paper's initial error
# designs shared by every instance with the same weights: (options, reference key) ->
# (reference, RobotDesign); the reference is kept so that a recycled id cannot match
_DESIGNS: dict = {}


@dataclass(eq=False)
class AutoPDCController(Controller):
    """Type-1 PDC with guaranteed-cost gains designed for each reference.

    Designs are cached per (weights, reference) for the whole process, so every instance
    with the same weights reuses them.

    Parameters
    ----------
    q_pos : float
        Cost weight of ``e_x`` and ``e_y``: ``Q = diag(q_pos, q_pos, q_theta)``.
    q_theta : float
        Cost weight of ``e_theta``.
    r : float
        Cost weight of the feedback commands: ``R = r I``.
    conditions : str
        ``"tanaka-wang"`` or ``"tuan"``.
    box : tuple of 3 floats  [m, m, rad]
        The error box of the T-S region.
    e0 : tuple of 3 floats
        The initial error the cost is written for (default the paper's).
    name : str
    """

    q_pos: float = 10.0
    q_theta: float = 30.0
    r: float = 0.01
    conditions: str = "tanaka-wang"
    box: tuple = (0.2, 0.2, np.pi / 2)
    e0: tuple = tuple(_E0_DESIGN)
    name: str = "type1"
    _active: object = field(default=None, repr=False)

    def __post_init__(self):
        for key in ("q_pos", "q_theta", "r"):
            check_positive(key, getattr(self, key))

    def design_for(self, reference):
        """The `RobotDesign` for ``reference`` (designed once, then cached)."""
        from fuzzypdc.robot.design import design_type1

        key = (
            self.q_pos,
            self.q_theta,
            self.r,
            self.conditions,
            tuple(self.box),
            tuple(self.e0),
            _reference_key(reference),
        )
        hit = _DESIGNS.get(key)
        if hit is None or (key[-1][0] == "id" and hit[0] is not reference):
            rd = design_type1(
                reference,
                e0=np.asarray(self.e0),
                box=self.box,
                name=self.name,
                conditions=self.conditions,
                objective="guaranteed-cost",
                Q=np.diag([self.q_pos, self.q_pos, self.q_theta]),
                R=self.r * np.eye(2),
                fallback=None,
            )
            hit = (reference, rd)
            _DESIGNS[key] = hit
        return hit[1]

    def reset(self, reference, n_robots: int) -> np.ndarray:
        rd = self.design_for(reference)
        self._active = rd.controller() if rd.certified else None
        if self._active is not None:
            self._active.reset(reference, n_robots)
        return np.zeros((n_robots, 0))

    def command(self, t, e, ref, xc):
        if self._active is None:
            return np.full((np.shape(e)[0], 2), np.nan)
        return self._active.command(t, e, ref, xc)

    def params(self):
        return {
            "q_pos": self.q_pos,
            "q_theta": self.q_theta,
            "r": self.r,
            "conditions": self.conditions,
        }


def _reference_key(reference):
    """A cache key: by value for Bezier references and hashable analytic ones, else by id."""
    from fuzzypdc.robot.paths import Reference

    if isinstance(reference, Reference):
        return ("value", reference.curve, reference.time_law)
    try:
        hash(reference)
    except TypeError:
        return ("id", id(reference))
    if type(reference).__eq__ is object.__eq__:
        return ("id", id(reference))
    return ("value", reference)
