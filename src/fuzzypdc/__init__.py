"""fuzzypdc: certified Takagi-Sugeno fuzzy controllers and a differential-drive tracking study.

The subpackages follow the data flow of the study::

    paths -> robot -> fuzzy (T-S models) -> synthesis (LMIs) -> controllers
          -> simulation -> metrics -> plots / report -> cli

Import what you need from its module, for example ``from fuzzypdc.robot.paths import BezierCurve``.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
