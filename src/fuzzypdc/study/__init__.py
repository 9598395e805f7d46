"""The study layer: what the package's default run and its variations compute.

- `fuzzypdc.study.config`: the study configuration (TOML, strict), `load_config`, and the one
  reader of its ``[type1]`` design table (`type1_options`);
- `fuzzypdc.study.scenarios`: the scenario suite; `.compare`: controllers x scenarios with ranks;
  `.tuning`: the same tuning budget for every controller;
- `fuzzypdc.study.robustness`: the type-1 / type-2 designs over a path family;
- `fuzzypdc.study.sweep`: resumable parameter sweeps; `.points`: the sweep points;
- `fuzzypdc.study.setup`: the builders from a configuration to objects (reference, robot, e0);
- `fuzzypdc.study.sections`, `.runner`: the default study's sections and `compute_study`,
  which returns every number of the run (`fuzzypdc.report.study.run_study` renders and writes it).

The study uses the robot application and the generic core, and never imports `fuzzypdc.report`:
it returns result objects that the report renders.  The names below are imported on first use.
"""

from fuzzypdc import _lazy

_EXPORTS = {
    "DEFAULT_CONFIG": "fuzzypdc.study.config",
    "load_config": "fuzzypdc.study.config",
    "type1_options": "fuzzypdc.study.config",
    "scenario_suite": "fuzzypdc.study.scenarios",
    "SCENARIO_NAMES": "fuzzypdc.study.scenarios",
    "run_comparison": "fuzzypdc.study.compare",
    "tune": "fuzzypdc.study.tuning",
    "robustness_study": "fuzzypdc.study.robustness",
    "SweepSpec": "fuzzypdc.study.sweep",
    "run_sweep": "fuzzypdc.study.sweep",
    "read_records": "fuzzypdc.study.sweep",
    "compute_study": "fuzzypdc.study.runner",
    "StudyResult": "fuzzypdc.study.runner",
    "study_setup": "fuzzypdc.study.setup",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = _lazy(__name__, _EXPORTS)
