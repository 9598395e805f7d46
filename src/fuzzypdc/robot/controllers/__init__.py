"""Tracking controllers of the robot behind one protocol (`Controller`), classical to fuzzy PDC.

`base` holds the protocol (`Controller`, `FeedbackController`: feedforward plus feedback of the
tracking error); one module per law: `classical`, `pid`, `kanayama`, `ramsete`, `lqr`, `mpc`
(needs casadi), `pdc` (type-1 PDC from a certified design), `it2pdc` (interval type-2 PDC) and
`auto_pdc` (a PDC controller that designs itself for its reference).

The concrete controllers are imported on first use, for example
``from fuzzypdc.robot.controllers import ClassicalController``.
"""

from fuzzypdc import _lazy
from fuzzypdc.robot.controllers.base import Controller, FeedbackController

_EXPORTS = {
    "ClassicalController": "fuzzypdc.robot.controllers.classical",
    "PIDController": "fuzzypdc.robot.controllers.pid",
    "KanayamaController": "fuzzypdc.robot.controllers.kanayama",
    "RamseteController": "fuzzypdc.robot.controllers.ramsete",
    "LQRController": "fuzzypdc.robot.controllers.lqr",
    "MPCController": "fuzzypdc.robot.controllers.mpc",
    "PDCController": "fuzzypdc.robot.controllers.pdc",
    "BlendedGainController": "fuzzypdc.robot.controllers.pdc",
    "IT2PDCController": "fuzzypdc.robot.controllers.it2pdc",
    "AutoPDCController": "fuzzypdc.robot.controllers.auto_pdc",
}

__all__ = ["Controller", "FeedbackController", *_EXPORTS]

__getattr__, __dir__ = _lazy(__name__, _EXPORTS)
