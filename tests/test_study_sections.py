"""The study's sections refuse what they cannot compute, with a message that says why."""

import copy

import pytest

from fuzzypdc.errors import CertificationError
from fuzzypdc.study.config import DEFAULT_CONFIG
from fuzzypdc.study.sections import tracking_section
from fuzzypdc.study.setup import study_setup


def test_a_study_with_no_controller_to_simulate_says_so():
    """Only uncertified designs (or no controller at all): a clear error, not min() of nothing."""
    config = copy.deepcopy(DEFAULT_CONFIG)
    config["controllers"]["names"] = ["type1"]
    setup = study_setup(config)
    with pytest.raises(CertificationError, match=r"\[controllers\] names.*no controller"):
        tracking_section(config, setup, type1=None, type2=None)
