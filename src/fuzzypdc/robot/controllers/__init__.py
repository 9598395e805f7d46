"""Tracking controllers behind one protocol (`Controller`), from the classical law to fuzzy PDC.

Import the concrete controllers from their modules, for example
``from fuzzypdc.robot.controllers.classical import ClassicalController``.
"""

from fuzzypdc.robot.controllers.base import Controller, FeedbackController

__all__ = ["Controller", "FeedbackController"]
