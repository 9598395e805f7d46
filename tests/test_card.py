"""The controller card: round trip, refusal of tampered cards, schema errors, runtime, CLI."""

from __future__ import annotations

import copy
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from fuzzypdc.cli import main
from fuzzypdc.deploy.card import card_from_dict, controller_card, load_card, write_card
from fuzzypdc.deploy.runtime import CardController
from fuzzypdc.errors import CertificationError, InvalidInputError

SRC = Path(__file__).resolve().parents[1] / "src"


@pytest.fixture(scope="module")
def study(default_study):
    return default_study


@pytest.fixture(scope="module")
def type1(default_type1_design, tmp_path_factory):
    rd = default_type1_design
    card = controller_card(rd, name="type1")
    path = write_card(card, tmp_path_factory.mktemp("cards") / "type1.json")
    return rd.controller(), card, path


@pytest.fixture(scope="module")
def it2(study, default_family_design, tmp_path_factory):
    _, setup, box, _ = study
    fd = default_family_design
    d2, model = fd.designs["type2"], fd.models["type2"]
    card = controller_card(d2, name="type2", model=model, box=box, e0=setup.e0)
    path = write_card(card, tmp_path_factory.mktemp("cards") / "type2.json")
    return fd.controller("type2", label="type2"), card, path


def _states(box, n=4000, seed=0):
    """Errors and references inside and (a quarter of them) outside the model's bounds."""
    rng = np.random.default_rng(seed)
    e = rng.uniform(-1.3, 1.3, (n, 3)) * box
    return e, rng.uniform(0.0, 1.6, n), rng.uniform(-3.0, 3.0, n)


def _python_command(controller, e, v, w):
    return controller.command(0.0, e, SimpleNamespace(v_R=v, omega_R=w), np.zeros((len(e), 0)))


@pytest.mark.parametrize("which", ["type1", "it2"])
def test_round_trip_gives_the_original_commands(which, request):
    original, card, path = request.getfixturevalue(which)
    loaded = load_card(path)
    assert loaded.kind == card["kind"] and loaded.sha256 == card["sha256"]
    assert loaded.certificate.passed
    box = np.asarray(card["certified_region"]["box"])
    e, v, w = _states(box)
    u0 = _python_command(original, e, v, w)
    scale = max(1.0, float(np.abs(u0).max()))
    u1 = _python_command(loaded.controller(monitor=False), e, v, w)
    u2, inside = CardController(loaded).command(e, v, w)
    np.testing.assert_allclose(u1, u0, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(u2, u0, rtol=0, atol=1e-12 * scale)
    # the flag is the model's own region check
    z = np.column_stack([w, v * np.sinc(e[:, 2] / np.pi), e[:, 1], e[:, 0]])
    model = loaded.model.outer if which == "it2" else loaded.model
    expected = np.all([p.contains(z[:, j]) for j, p in enumerate(model.premises)], axis=0)
    np.testing.assert_array_equal(inside, expected)
    assert 0 < inside.sum() < len(inside)
    # one state at a time gives the same command
    u_one, in_one = CardController(loaded).command(e[7], v[7], w[7])
    np.testing.assert_allclose(u_one, u0[7], rtol=0, atol=1e-12 * scale)
    assert in_one == bool(expected[7])


def test_card_holds_what_the_issue_lists(type1):
    _, card, _ = type1
    assert card["format"] == "fuzzypdc-controller-card" and card["format_version"] == 1
    assert card["units"]["states"] == {"e_x": "m", "e_y": "m", "e_theta": "rad"}
    assert card["units"]["inputs"] == {"v": "m/s", "omega": "rad/s"}
    assert [p["name"] for p in card["premises"]] == ["omega_R", "v_R sinc(e_theta)", "e_y", "e_x"]
    bits = np.array(card["rule_order"]["bits"])
    # z_1 the most significant bit: rule i is the binary number of its bits
    assert list(bits @ (2 ** np.arange(3, -1, -1))) == list(range(16))
    assert card["certificate"]["passed"] and card["certificate"]["relative_margin"] > 0
    assert len(card["sha256"]) == 64


def _tampered(card, edit):
    doc = copy.deepcopy(card)
    edit(doc)
    return doc


def test_edited_gain_is_refused_naming_the_failing_block(type1):
    from fuzzypdc.synthesis.certificate import check
    from fuzzypdc.synthesis.conditions import Conditions
    from fuzzypdc.synthesis.options import SynthesisOptions

    _, card, _ = type1

    def edit(doc):
        # the gain of rule 5 with its sign flipped: the rule's own loop is unstable
        doc["gains"]["F"][5] = (-np.asarray(doc["gains"]["F"][5])).tolist()

    doc = _tampered(card, edit)
    with pytest.raises(CertificationError) as info:
        card_from_dict(doc, source="edited.json")
    msg = str(info.value)
    # the failing families, found independently, are named with their worst rule indices
    opts = dict(doc["conditions"]["options"], pole_region=None)
    cert = check(
        Conditions(SynthesisOptions.create(16, 3, 2, **opts)),
        np.asarray(doc["model"]["A"]),
        np.asarray(doc["model"]["B"]),
        np.asarray(doc["gains"]["F"]),
        np.asarray(doc["gains"]["P"]),
    )
    failed = [b for b in cert.blocks if not b.passed]
    assert failed
    for b in failed:
        assert f"{b.family} at rules {list(b.indices[b.worst])}" in msg
    assert "edited.json" in msg and "refused" in msg


def test_edited_it2_slack_is_refused(it2):
    _, card, _ = it2

    def edit(doc):
        doc["gains"]["Y"][3] = (-np.asarray(doc["gains"]["Y"][3])).tolist()

    with pytest.raises(CertificationError, match="fails in block"):
        card_from_dict(_tampered(card, edit))


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d["model"]["A"][3][0].__setitem__(1, 2.0), "$.model.A"),
        (
            lambda d: d["premises"][0].__setitem__("high", d["premises"][0]["high"] * 1.5),
            "$.model.A",
        ),
        (lambda d: d["premises"][3].__setitem__("low", -0.5), "$.model.B"),
        (lambda d: d["premises"][1].__setitem__("low", 5.0), "$.premises"),
    ],
    ids=["A", "omega-bound", "e_x-bound", "empty-bound"],
)
def test_edited_model_or_bounds_are_refused(type1, edit, field):
    _, card, _ = type1
    with pytest.raises(InvalidInputError) as info:
        card_from_dict(_tampered(card, edit), source="card.json")
    assert f"card.json {field}" in str(info.value)


def test_edit_that_keeps_the_certificate_fails_the_sha256(type1):
    _, card, _ = type1

    def edit(doc):
        doc["gains"]["F"][0][0][0] *= 1 + 1e-13

    with pytest.raises(InvalidInputError, match=r"\$\.sha256: expected"):
        card_from_dict(_tampered(card, edit))


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: d["certified_region"].__setitem__("level", d["certified_region"]["level"] * 1e6),
        lambda d: d["certificate"].__setitem__("relative_margin", 0.5),
    ],
    ids=["region-level", "certificate-margin"],
)
def test_edited_region_or_certificate_summary_fails_the_sha256(type1, edit):
    """What the card claims besides the gains (region, margins) cannot be inflated by hand."""
    _, card, _ = type1
    with pytest.raises(InvalidInputError, match=r"\$\.sha256: expected"):
        card_from_dict(_tampered(card, edit))


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d["gains"].pop("P"), "$.gains: 'P' is a required property"),
        (lambda d: d.__setitem__("kind", "type3"), "$.kind"),
        (lambda d: d["gains"]["F"].pop(), "$.gains.F"),
        (lambda d: d["premises"][2].__setitem__("low", "x"), "$.premises[2].low"),
        (lambda d: d["certificate"].__setitem__("passed", False), "$.certificate.passed"),
        (lambda d: d.__setitem__("format_version", 2), "$.format_version"),
    ],
    ids=["missing-P", "kind", "F-rules", "bound-type", "not-passed", "version"],
)
def test_schema_errors_name_the_field(type1, edit, field):
    _, card, _ = type1
    with pytest.raises(InvalidInputError) as info:
        card_from_dict(_tampered(card, edit), source="card.json")
    assert f"card.json {field}" in str(info.value)


def test_not_json_is_refused(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InvalidInputError, match="invalid JSON at line 1"):
        load_card(bad)


def test_runtime_imports_neither_numba_nor_cvxpy(type1):
    original, _, path = type1
    code = (
        "import sys, json, numpy as np\n"
        "from fuzzypdc.deploy.runtime import CardController\n"
        f"u, inside = CardController({str(path)!r}).command([0.1, -0.05, 0.2], 0.5, 0.3)\n"
        "print(json.dumps({'u': u.tolist(), 'mods': [m for m in ('numba', 'cvxpy') "
        "if m in sys.modules]}))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(SRC))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    got = json.loads(out.stdout)
    assert got["mods"] == []
    e = np.array([[0.1, -0.05, 0.2]])
    np.testing.assert_allclose(got["u"], _python_command(original, e, 0.5, 0.3)[0], atol=1e-12)


def test_cli_export_writes_a_card_that_loads(tmp_path, capsys):
    out = tmp_path / "card.json"
    assert main(["export", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    card = load_card(out)
    assert summary["written"] == [str(out)] and summary["sha256"] == card.sha256
    assert card.kind == "type1" and card.name == "type1"
    # an existing card is not replaced without --force, and the check comes before the work
    assert main(["export", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err


@pytest.mark.skipif(
    importlib.util.find_spec("fuzzypdc.deploy.codegen") is not None,
    reason="the C generator is part of this build (its end-to-end test is in test_codegen)",
)
def test_cli_export_c_without_the_generator_says_so(tmp_path, capsys):
    assert main(["export", "--format", "c", "--out", str(tmp_path / "c")]) == 1
    err = capsys.readouterr().err
    assert "fuzzypdc.deploy.codegen" in err and "--format card" in err
    assert not (tmp_path / "c").exists()


def test_edited_it2_rho_is_refused(it2):
    _, card, _ = it2

    def edit(doc):
        doc["gains"]["rho"] = [1.0] * 16  # claims perfect matching, which the footprint denies

    with pytest.raises(CertificationError, match="refused"):
        card_from_dict(_tampered(card, edit))


def test_cli_export_c_hands_the_card_controller_to_the_generator(tmp_path, capsys, monkeypatch):
    """The wiring of ``--format c`` with a stand-in `generate_c` (the real one: test_codegen)."""
    import types

    from fuzzypdc.robot.controllers.pdc import PDCController

    calls = []

    def generate_c(controller, *, precision="double", prefix="fuzzypdc", source=None):
        calls.append((controller, precision, prefix, source))
        return {f"{prefix}.h": f"/* {source} */\n", f"{prefix}.c": f"/* {precision} */\n"}

    stub = types.ModuleType("fuzzypdc.deploy.codegen")
    stub.generate_c = generate_c
    monkeypatch.setitem(sys.modules, "fuzzypdc.deploy.codegen", stub)
    out = tmp_path / "c"
    argv = ["export", "--format", "c", "--precision", "float", "--prefix", "ctl", "--out", str(out)]
    assert main(argv) == 0
    ((controller, precision, prefix, source),) = calls
    assert isinstance(controller, PDCController) and controller.F.shape == (16, 2, 3)
    assert (precision, prefix) == ("float", "ctl")
    assert "sha256" in source and "'type1'" in source
    assert (out / "ctl.h").read_text() == f"/* {source} */\n"
    assert (out / "ctl.c").read_text() == "/* float */\n"
    capsys.readouterr()
    # the C files are not replaced without --force; a prefix that is no C identifier is refused
    assert main(argv) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["export", "--format", "c", "--prefix", "1x", "--out", str(tmp_path / "d")]) == 2
    assert "--prefix" in capsys.readouterr().err
