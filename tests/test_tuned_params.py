"""The tuned parameters shipped in the package (produced by `fuzzypdc compare --tune`)."""

import json

import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.study.compare import BASELINES, load_tuned


def test_shipped_tuning_is_within_its_space_and_never_worse_than_the_defaults():
    data = load_tuned()
    assert data["params"], "no tuned controller shipped"
    for name, params in data["params"].items():
        space = BASELINES[name].space
        assert set(params) == set(space)
        for key, value in params.items():
            lo, hi = space[key][0], space[key][1]
            assert lo <= value <= hi, (name, key, value)
        rec = data["records"][name]
        # the harness evaluates the defaults first, so tuning can only keep or improve them
        assert rec["objective"] <= rec["objective_default"] + 1e-12
        assert rec["n_evaluations"] <= rec["budget"]


def test_a_malformed_tuning_file_is_refused(tmp_path):
    bad = tmp_path / "tuned_params.json"
    bad.write_text(json.dumps({"nonesuch": {"params": {}}}))
    with pytest.raises(InvalidInputError, match="nonesuch"):
        load_tuned(bad)
