"""Compile every numba kernel of fuzzypdc once, into numba's on-disk cache, before the tests.

Run by ``tests/conftest.py`` in the pytest-xdist controller: two processes (``python
tests/_numba_warmup.py 0`` and ``... 1``), each compiling about one half of the kernels, so that
the workers, and the example and CLI scripts the tests start, load every kernel from the cache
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


def _batch(pdc, parallel: bool) -> None:
    from fuzzypdc.robot import _kernels as K

    m, one, e = pdc.model, np.ones(2), np.zeros((2, 3))
    K.pdc_feedback(e, one, one, m.low, m.high, m.bits.astype(float), pdc.F, parallel=parallel)


def closed_loop() -> None:
    """The fused RK4 loop (`_block`, one kernel for every number of threads) of the classical
    and type-1 PDC laws: about 60 % of the compile time, in one kernel."""
    from fuzzypdc.robot.controllers.classical import ClassicalController
    from fuzzypdc.robot.simulation import simulate

    e0 = np.array([[0.1, -0.1, 0.2], [0.0, 0.1, -0.3]])
    pdc = _robot_pdc()
    for ctrl in (ClassicalController(), pdc):
        simulate(_Circle(), ctrl, e0, dt=0.01)


def feedback() -> None:
    """The generic `PDCLaw` blend, two helpers that tests call on their own, the type-1 batch
    (`_pdc_range`: serial, threaded and monitored alike) and the kernels of
    `fuzzypdc.robot._kernels.warm_up`: single-state type-1, IT2 batch and single state."""
    from fuzzypdc.robot import _kernels as K

    _pdc_law()
    if not K.AVAILABLE:
        return
    K._rotate(np.cos(0.5), np.sin(0.5), np.float64(0.1))
    K._sinc_of(np.float64(0.1), np.sin(0.1))
    pdc = _robot_pdc()
    _batch(pdc, parallel=False)

    class Ref:
        v_R = np.ones(3)
        omega_R = np.ones(3)

    pdc.feedback(0.0, np.zeros((3, 3)), Ref, None)  # the controller's arguments (a monitor)
    K.warm_up()  # _pdc_single, _it2_range, it2_single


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
