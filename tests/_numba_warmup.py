"""Compile every numba kernel of fuzzypdc once, into numba's on-disk cache, before the tests.

Run by ``tests/conftest.py`` in the pytest-xdist controller: two processes (``python
tests/_numba_warmup.py 0`` and ``... 1``), each compiling one half of the kernels, so that the
workers, and the example and CLI scripts the tests start, load every kernel from the cache
(``cache=True``) instead of each compiling it again.  Every call goes through the code the
tests run (the simulator, the controllers, the PDC law) with the argument types they pass, so
the cached signatures are theirs.  Nothing is asserted here: a kernel that the warm-up misses is
still compiled where it is first used, only slower.
"""

from __future__ import annotations

import sys

import numpy as np


def _robot_pdc():
    from fuzzypdc.robot.controllers.pdc import PDCController
    from fuzzypdc.robot.tracking import premises_from_ranges, robot_ts_model_from_premises

    model = robot_ts_model_from_premises(premises_from_ranges(v_R=(0.8, 1.2), omega_R=(0.4, 1.6)))
    F = np.tile(np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 2.0]]), (model.n_rules, 1, 1))
    return PDCController(model, F)


class _Circle:
    duration = 0.04

    def sample(self, t):
        from types import SimpleNamespace

        t = np.asarray(t, dtype=float)
        one = np.ones_like(t)
        return SimpleNamespace(
            t=t,
            s=t / self.duration,
            x_R=np.sin(t),
            y_R=1 - np.cos(t),
            theta_R=t,
            v_R=one,
            omega_R=one,
            kappa=one,
        )


def closed_loop() -> None:
    """The fused RK4 loop (`_loop_parallel`, `_block`) of the classical and type-1 PDC laws, the
    generic `PDCLaw` blend and two helpers that tests call directly."""
    from fuzzypdc.robot import _kernels as K
    from fuzzypdc.robot.controllers.classical import ClassicalController
    from fuzzypdc.robot.simulation import simulate

    e0 = np.array([[0.1, -0.1, 0.2], [0.0, 0.1, -0.3]])
    for ctrl in (ClassicalController(), _robot_pdc()):
        simulate(_Circle(), ctrl, e0, dt=0.01)
    # helpers the tests call on their own
    if K.AVAILABLE:
        K._rotate(np.cos(0.5), np.sin(0.5), np.float64(0.1))
        K._sinc_of(np.float64(0.1), np.sin(0.1))
    _pdc_law()


def feedback() -> None:
    """Batched and single-state type-1 and IT2 PDC feedback of the robot controllers."""
    from fuzzypdc.robot import _kernels as K

    if not K.AVAILABLE:
        return
    K.warm_up()  # _pdc_single, _it2_range, _it2_batch_parallel, it2_single
    ctrl = _robot_pdc()

    class Ref:
        v_R = np.ones(3)
        omega_R = np.ones(3)

    e = np.zeros((3, 3))
    ctrl.feedback(0.0, e, Ref, None)  # _pdc_batch_counted (the controller monitors its region)
    m = ctrl.model
    for parallel in (False, True):  # _pdc_batch_serial, _pdc_batch_threads
        K.pdc_feedback(
            e, Ref.v_R, Ref.omega_R, m.low, m.high, m.bits.astype(float), ctrl.F, parallel=parallel
        )


def _pdc_law() -> None:
    from fuzzypdc.pdc import _kernels

    if not _kernels.available():
        return
    bounds = np.ascontiguousarray([[-1.0, -1.0], [-1.0, -1.0], [1.0, 1.0], [1.0, 1.0]])
    F = np.zeros((4, 1, 2))
    z = np.zeros((2, 2))
    for it2 in (False, True):
        _kernels.feedback(z, z, bounds, 0.5, it2, F)


PARTS = (closed_loop, feedback)

if __name__ == "__main__":
    PARTS[int(sys.argv[1])]()
