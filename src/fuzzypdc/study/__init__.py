"""The study layer: what the package's default run and its variations compute.

- `fuzzypdc.study.config`: the study configuration (TOML, strict), `load_config`, and the one
  reader of its ``[type1]`` design table (`type1_options`);
- `fuzzypdc.study.scenarios`: the scenario suite; `.compare`: controllers x scenarios with ranks;
  `.tuning`: the same tuning budget for every controller;
- `fuzzypdc.study.robustness`: the type-1 / type-2 designs over a path family;
- `fuzzypdc.study.sweep`: resumable parameter sweeps; `.points`: the sweep points;
- `fuzzypdc.study.runner`: the default study (`run_study`), which writes the report folder.

The study uses the robot application and the generic core, and hands figures and tables to
`fuzzypdc.report`.  The names below are imported on first use.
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
    "run_study": "fuzzypdc.study.runner",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = _lazy(__name__, _EXPORTS)
