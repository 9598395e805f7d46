"""The protocol every tracking controller follows.

A controller maps the tracking error ``e = (e_x, e_y, e_theta)`` (robot frame, SPEC section 3)
and the reference signals at the same instant to the command ``u = (v, omega)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from fuzzypdc.robot.kinematics import feedforward

__all__ = ["Controller", "FeedbackController"]


class Controller(ABC):
    """Base class of every tracking controller.

    The contract, which the simulator relies on:

    1. ``name`` is a short label used in tables and figures; ``n_states`` is the number of
       internal states (integrators) that the simulator integrates with the plant, 0 by default;
       ``sample_time`` is ``None`` for a continuous law (evaluated at every integrator stage) or a
       period [s] at which the command is computed and held (zero-order hold).
    2. ``reset(reference, n_robots)`` is called once before a simulation and returns the initial
       internal states, shape ``(n_robots, n_states)``.
    3. ``command(t, e, ref, xc)`` returns the total command ``(v, omega)``, feedforward included,
       shape ``(N, 2)``, for errors ``e`` of shape ``(N, 3)`` and a
       `~fuzzypdc.robot.paths.ReferenceSample` ``ref`` whose fields broadcast to ``(N,)``.
    4. ``state_derivative(t, e, ref, xc)`` returns ``d xc / dt``, shape ``(N, n_states)``.
    5. A controller never saturates its own command: the plant's wheel limit
       (`~fuzzypdc.robot.kinematics.DifferentialDrive.saturate`)
        does, the same for every controller.
    6. ``params()`` returns the tunable parameters as a JSON-able dict (for reports and tuning).
    """

    name: str = "controller"
    n_states: int = 0
    sample_time: float | None = None

    def reset(self, reference, n_robots: int) -> np.ndarray:
        """Initial internal states, shape ``(n_robots, n_states)`` (zeros by default)."""
        return np.zeros((n_robots, self.n_states))

    @abstractmethod
    def command(self, t, e, ref, xc) -> np.ndarray:
        """Total command ``(v, omega)``, shape ``(N, 2)``."""

    def state_derivative(self, t, e, ref, xc) -> np.ndarray:
        """Derivative of the internal states, shape ``(N, n_states)``."""
        return np.zeros((np.shape(e)[0], self.n_states))

    def params(self) -> dict:
        """Tunable parameters as a JSON-able dict."""
        return {}

    def __call__(self, t, e, ref, xc=None):
        e = np.atleast_2d(np.asarray(e, dtype=float))
        if xc is None:
            xc = np.zeros((e.shape[0], self.n_states))
        return self.command(t, e, ref, xc)


class FeedbackController(Controller):
    """A controller of the form ``u = u_F + u_B(e, ref)`` with the feedforward of SPEC section 3.

    Subclasses implement `feedback`; ``u_F = (v_R cos e_theta, omega_R)``.
    """

    @abstractmethod
    def feedback(self, t, e, ref, xc) -> np.ndarray:
        """Feedback part ``u_B``, shape ``(N, 2)``."""

    def command(self, t, e, ref, xc) -> np.ndarray:
        return feedforward(e, ref.v_R, ref.omega_R) + self.feedback(t, e, ref, xc)
