"""The paper's study, computed: reference, designs, robustness, tracking, comparison, checks.

`compute_study` runs the sections of `fuzzypdc.study.sections` in order on one configuration
(`fuzzypdc.study.config`) and returns a `StudyResult` holding every number.  It writes nothing:
``fuzzypdc run`` renders the result with `fuzzypdc.report.study.run_study`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from fuzzypdc.study.certification import (
    CertificationResult,
    certification_section,
    study_controllers,
)
from fuzzypdc.study.premise_noise import PremiseNoiseResult, premise_noise_study
from fuzzypdc.study.robustness import Type2Result
from fuzzypdc.study.sections import (
    ChecksResult,
    ReferenceResult,
    SuiteResult,
    TrackingResult,
    Type1Result,
    checks_section,
    comparison_names,
    comparison_part,
    comparison_section,
    reference_section,
    tracking_section,
    type1_section,
    type2_section,
)
from fuzzypdc.study.setup import StudySetup, study_setup

__all__ = ["SECTIONS", "StudyResult", "compute_study"]

#: Labels of the study's sections, in the order `compute_study` computes them.
SECTIONS = (
    "reference",
    "type-1 design",
    "type-2 design and robustness",
    "premise noise",
    "tracking",
    "certification",
    "comparison",
    "checks",
)


@dataclass(frozen=True)
class StudyResult:
    """Every section of one run of the study.

    Attributes
    ----------
    config : dict
        The configuration the study ran with.
    setup : StudySetup
        Reference, robot, initial error and step shared by the sections.
    reference : ReferenceResult
    type1 : Type1Result or None
        None when neither ``type1`` nor ``type1-certified`` is configured.
    type2 : Type2Result or None
        None when ``type2`` is not configured.
    tracking : TrackingResult
    comparison : SuiteResult or None
        None without scenarios or without a comparable controller.
    checks : ChecksResult
    premise_noise : PremiseNoiseResult or None
        None when ``[premise_noise] enabled`` is off or no type-1 design was made.
    certification : CertificationResult or None
        Every simulated controller's certificate on the studied reference.
    """

    config: dict
    setup: StudySetup
    reference: ReferenceResult
    type1: Type1Result | None
    type2: Type2Result | None
    tracking: TrackingResult
    comparison: SuiteResult | None
    checks: ChecksResult
    premise_noise: PremiseNoiseResult | None = None
    certification: CertificationResult | None = None

    @property
    def designs(self) -> dict:
        """The ``designs`` block of ``results.json``: name to entry."""
        out = {} if self.type1 is None else dict(self.type1.entries)
        if self.type2 is not None:
            out["type2"] = self.type2.entry
        return out


def compute_study(
    config: dict,
    *,
    progress: Callable[[str], None] | None = None,
    background: bool = False,
    ready: Callable[[StudyResult], None] | None = None,
) -> StudyResult:
    """Compute every section of the study of ``config``.

    Parameters
    ----------
    config : dict
        From `fuzzypdc.study.config.load_config`.
    progress : callable, optional
        Called with the label of each section (`SECTIONS`) once it is done.
    background : bool, keyword-only
        Compute the parts that depend on the configuration alone -- the feasibility map of
        the type-2 section (`fuzzypdc.study.robustness.study_feasibility_map`) and the
        comparison of the controllers of `WORKER_COMPARISON` -- in one worker process while the
        other sections run here (two cores); this process compares the other controllers once
        its sections are done, and the two parts are merged.  The results are the same: each
        part is the same computation on the same configuration, and every verdict is
        history-free.  False (the default) computes everything here, in order.  ``fuzzypdc
        run`` sets it; a script that does needs the ``if __name__ == "__main__":`` guard of
        `multiprocessing` (the worker imports the main module).
    ready : callable, optional, keyword-only
        Called once with the study without its comparison (``comparison=None``) when every
        other section is computed, before this process waits for the worker's part of the
        comparison: ``fuzzypdc run`` renders those sections' figures meanwhile.  The sections
        are the same objects as in the returned study.

    Returns
    -------
    StudyResult

    Raises
    ------
    ConfigError
        For a configuration the study cannot run (checked before any design or simulation).
    """
    done = progress or (lambda label: None)
    setup = study_setup(config)
    with _Background(config, enabled=background) as jobs:
        return _compute(config, setup, done, jobs, ready)


def _compute(config: dict, setup: StudySetup, done, jobs: _Background, ready=None) -> StudyResult:
    """The sections in order; ``jobs`` holds the parts computed in a worker (or None)."""
    reference = reference_section(config, setup)
    done("reference")
    type1 = type1_section(config, setup)
    done("type-1 design")
    type2 = type2_section(config, setup, feasibility=jobs.feasibility)
    done("type-2 design and robustness")
    premise_noise = None
    if type1 is not None and config.get("premise_noise", {}).get("enabled", True):
        premise_noise = premise_noise_study(config, setup, type1_design=type1.designs["type1"])
    done("premise noise")
    tracking = tracking_section(config, setup, type1=type1, type2=type2)
    done("tracking")
    certification = certification_section(
        config, setup, study_controllers(config, type1=type1, type2=type2), type2=type2
    )
    done("certification")
    # the checks do not depend on the comparison: computed before it, so that ``ready`` can
    # render every other section while this process waits for the worker's comparison part
    checks = checks_section(
        config,
        setup,
        reference=reference,
        type1=type1,
        type2=type2,
        tracking=tracking,
        premise_noise=premise_noise,
    )
    partial = StudyResult(
        config=config,
        setup=setup,
        reference=reference,
        type1=type1,
        type2=type2,
        tracking=tracking,
        comparison=None,
        checks=checks,
        premise_noise=premise_noise,
        certification=certification,
    )
    computed = () if jobs.comparison is None else ((jobs.compared, jobs.comparison),)
    comparison = comparison_section(
        config, setup, computed=computed, waiting=None if ready is None else lambda: ready(partial)
    )
    if ready is not None and comparison is None:
        ready(partial)
    done("comparison")
    done("checks")
    return replace(partial, comparison=comparison)


# --------------------------------------------------------------------------------------------
# the parts computed in a worker process
# --------------------------------------------------------------------------------------------


def _feasibility_job(config: dict):
    """Worker: the type-2 section's feasibility map of ``config``."""
    from fuzzypdc.study.robustness import study_feasibility_map

    return study_feasibility_map(config, study_setup(config))


def _comparison_job(config: dict, names: list):
    """Worker: the comparison of ``names`` (a part of the comparison section of ``config``)."""
    return comparison_part(config, names)


#: Controllers the worker compares: every controller of the default study but the IT2 one,
#: whose comparison needs this process's type-2 design.  This process computes its own sections,
#: renders their report parts while the worker compares, then compares the others; the parts are
#: merged (the same rows and ranks).  With only the type-1 PDC and the LQR in the worker (their
#: per-scenario designs and time-varying certificates, the longest parts) this process was the
#: one the run waited for: `fuzzypdc run` took 35-37 s against 29-31 s with this split (low
#: load, `benchmarks/bench_default_run.py`).
WORKER_COMPARISON = (
    "type1",
    "lqr",
    "classical",
    "pid",
    "kanayama",
    "ramsete",
    "type1-certified",
)


class _Background:
    """The feasibility map and a part of the comparison, submitted to one worker process.

    ``feasibility`` and ``comparison`` are futures (None for a part that is not configured, or
    when disabled: the section then computes it in order); ``comparison`` compares the names of
    `WORKER_COMPARISON` among the compared ones.  One worker: this process computes
    the other sections meanwhile, so the study uses both cores of a two-core machine and no
    more.  The worker is a ``forkserver`` process (``spawn`` where there is none; never
    ``fork``: numba and BLAS threads may be running), started only when there is work for it.
    Leaving the block waits for the worker; after an error (or an interrupt) it stops it.
    """

    def __init__(self, config: dict, *, enabled: bool) -> None:
        self.config = config
        self.enabled = bool(enabled)
        self.feasibility = None
        self.comparison = None
        self.compared = []
        self._pool = None

    def __enter__(self) -> _Background:
        if not self.enabled:
            return self
        want_map = "type2" in self.config["controllers"]["names"]
        compared = [n for n in comparison_names(self.config) if n in WORKER_COMPARISON]
        if not (want_map or compared):
            return self
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=ctx)
        if want_map:
            self.feasibility = self._pool.submit(_feasibility_job, self.config)
        if compared:
            self.compared = compared
            self.comparison = self._pool.submit(_comparison_job, self.config, compared)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._pool is None:
            return
        if exc_type is None:
            self._pool.shutdown(wait=True)
            return
        # an error or an interrupt: do not wait for the worker's current job
        workers = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in workers:
            proc.terminate()
