"""Status vocabulary of the synthesis: verdicts, normalised solver outcomes, and their groups.

Two levels, in the manner of cvxpy's ``settings.py``:

- A **solver outcome** is what one back end reported for one solve, translated once through that
  back end's map (`CVXPY_STATUS`, `CLARABEL_STATUS`).
- A **verdict** is what a design means (``Design.status``), decided by `fuzzypdc.synthesis`
  from the outcomes *and* the independent certificate:

  ``"certified"``
      a returned point passed the numpy certificate (whatever the solver said of its accuracy);
  ``"infeasible"``
      Clarabel proved the conditions infeasible (a primal infeasibility certificate at its
      tolerance), as imposed with the design's strictness margin;
  ``"undetermined"``
      neither: the solver was inaccurate, failed, or returned a point that failed the
      certificate.  Such a design carries no gains; its message lists what was tried and what to
      try next.

Only Clarabel's proven infeasibility counts as a proof: SCS (a first-order fallback used to
find points) reports infeasibility at a loose tolerance, so its "infeasible" is treated as
undetermined.
"""

from __future__ import annotations

__all__ = [
    "CERTIFIED",
    "INFEASIBLE",
    "UNDETERMINED",
    "VERDICTS",
    "SOLVED",
    "SOLVED_INACCURATE",
    "PROVEN_INFEASIBLE",
    "INFEASIBLE_INACCURATE",
    "STOPPED",
    "FAILED",
    "POINT_RETURNED",
    "INFEASIBILITY_PROVEN",
    "INACCURATE_OUTCOMES",
    "CVXPY_STATUS",
    "CLARABEL_STATUS",
    "from_cvxpy",
    "from_clarabel",
]

# -- verdicts (Design.status) ------------------------------------------------------------------
CERTIFIED = "certified"
INFEASIBLE = "infeasible"
UNDETERMINED = "undetermined"
VERDICTS = (CERTIFIED, INFEASIBLE, UNDETERMINED)

# -- solver outcomes, normalised over back ends ------------------------------------------------
SOLVED = "solved"
SOLVED_INACCURATE = "solved_inaccurate"
PROVEN_INFEASIBLE = "proven_infeasible"
INFEASIBLE_INACCURATE = "infeasible_inaccurate"
#: The solver stopped early on purpose (a feasible iterate, an iteration or time limit).
STOPPED = "stopped"
#: Numerical failure, an exception, or any status the map does not know.
FAILED = "failed"

#: Outcomes that come with a point worth certifying.
POINT_RETURNED = (SOLVED, SOLVED_INACCURATE, STOPPED)
#: Outcomes that prove infeasibility (only Clarabel's, see the module docstring).
INFEASIBILITY_PROVEN = (PROVEN_INFEASIBLE,)
#: Outcomes that are neither a clean answer nor a proof.
INACCURATE_OUTCOMES = (SOLVED_INACCURATE, INFEASIBLE_INACCURATE, STOPPED, FAILED)

#: cvxpy statuses of a solve through cvxpy (Clarabel or SCS behind it).
CVXPY_STATUS = {
    "optimal": SOLVED,
    "optimal_inaccurate": SOLVED_INACCURATE,
    "infeasible": PROVEN_INFEASIBLE,
    "infeasible_inaccurate": INFEASIBLE_INACCURATE,
    "unbounded": FAILED,
    "unbounded_inaccurate": FAILED,
    "infeasible_or_unbounded": INFEASIBLE_INACCURATE,
    "user_limit": STOPPED,
    "solver_error": FAILED,
}

#: Clarabel's own statuses (``str(solution.status)``).
CLARABEL_STATUS = {
    "Solved": SOLVED,
    "AlmostSolved": SOLVED_INACCURATE,
    "PrimalInfeasible": PROVEN_INFEASIBLE,
    "AlmostPrimalInfeasible": INFEASIBLE_INACCURATE,
    "DualInfeasible": FAILED,
    "AlmostDualInfeasible": FAILED,
    "MaxIterations": STOPPED,
    "MaxTime": STOPPED,
    "CallbackTerminated": STOPPED,
    "NumericalError": FAILED,
    "InsufficientProgress": FAILED,
    "Unsolved": FAILED,
}


def from_cvxpy(status: str, solver: str) -> str:
    """The normalised outcome of a cvxpy solve with ``solver`` (only Clarabel proves)."""
    out = CVXPY_STATUS.get(str(status), FAILED)
    if out == PROVEN_INFEASIBLE and str(solver).upper() != "CLARABEL":
        return INFEASIBLE_INACCURATE
    return out


def from_clarabel(status: str) -> str:
    """The normalised outcome of a direct Clarabel solve."""
    return CLARABEL_STATUS.get(str(status), FAILED)
