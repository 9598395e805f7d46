"""The classical controller (SPEC section 4): gains against the closed-form poles."""

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.controllers.classical import ClassicalController, classical_gains
from fuzzypdc.robot.kinematics import error_matrices

POLE_TOL = 1e-8


@pytest.mark.parametrize(
    "v_R, omega_R, zeta, g",
    [(1.0, 0.5, 0.6, 0.1), (3.0, -12.0, 0.6, 0.1), (0.2, 4.0, 0.9, 2.0), (-1.5, 1.0, 0.4, 0.5)],
)
def test_linearised_poles_equal_closed_form(v_R, omega_R, zeta, g):
    ctrl = ClassicalController(zeta=zeta, g=g)
    A, B = error_matrices(np.zeros(3), v_R, omega_R)
    K = ctrl.linearised_gain(v_R, omega_R)
    poles = np.sort_complex(np.linalg.eigvals(A + B @ K))
    wn = np.sqrt(omega_R**2 + g * v_R**2)
    expected = np.roots(np.polymul([1, 2 * zeta * wn], [1, 2 * zeta * wn, wn**2]))
    np.testing.assert_allclose(poles, np.sort_complex(expected), atol=POLE_TOL * (1 + wn))


def test_gains_formula_and_batch():
    k1, k2, k3 = classical_gains(np.array([1.0, 2.0]), np.array([0.0, 3.0]), zeta=0.5, g=0.2)
    np.testing.assert_allclose(k1, [2 * 0.5 * np.sqrt(0.2), 2 * 0.5 * np.sqrt(9 + 0.8)])
    np.testing.assert_allclose(k2, [0.2, 0.4])
    np.testing.assert_array_equal(k1, k3)


def test_invalid_parameters():
    with pytest.raises(InvalidInputError, match="zeta"):
        ClassicalController(zeta=-0.1)
