"""Generated C of `fuzzypdc.deploy.codegen` against the Python controllers (issue 17).

The C is compiled with the system compiler (``cc -std=c99 -Wall -Wextra -Werror -pedantic``)
into a shared library, called through ctypes on 100,000 random states (inside and outside the
certified box) and compared with ``controller.command`` of the type-1 and IT2 designs of the
default study: to 1e-12 in double, 1e-5 relative in float.
"""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
from types import SimpleNamespace

import numpy as np
import pytest

from fuzzypdc.deploy.codegen import generate_c
from fuzzypdc.errors import InvalidInputError

CC = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc or clang) on PATH")

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-shared", "-fPIC"]
N_STATES = 100_000


@pytest.fixture(scope="module")
def designs(default_type1_design, default_family_design):
    """The type-1 (path (a), the study's default objective) and IT2 controllers of the study."""
    rd, fd = default_type1_design, default_family_design
    assert rd.design.certified
    assert fd.certified("type2")
    return {"type1": rd.controller(), "it2": fd.controller("type2")}


def region_of(controller):
    """``(low, high)`` of the certified region's premises (the IT2 outer bounds)."""
    model = getattr(controller.model, "outer", controller.model)
    return np.asarray(model.low), np.asarray(model.high)


def random_states(controller, n, seed):
    """Errors and reference speeds inside and outside the box, over and past the premise ranges."""
    rng = np.random.default_rng(seed)
    low, high = region_of(controller)
    e = np.empty((n, 3))
    e[:, 0] = rng.uniform(1.5 * low[3], 1.5 * high[3], n)
    e[:, 1] = rng.uniform(1.5 * low[2], 1.5 * high[2], n)
    e[:, 2] = rng.uniform(-2.5, 2.5, n)
    e[: n // 50, 2] = 0.0  # sinc(0)
    w_pad, v_pad = 0.2 * (high[0] - low[0]), 0.2 * (high[1] - low[1])
    omega_R = rng.uniform(low[0] - w_pad, high[0] + w_pad, n)
    v_R = rng.uniform(low[1] - v_pad, high[1] + v_pad, n)
    # a share of the states exactly inside: the premises drawn in the box
    k = n // 2
    e[:k, 0] = rng.uniform(low[3], high[3], k)
    e[:k, 1] = rng.uniform(low[2], high[2], k)
    omega_R[:k] = rng.uniform(low[0], high[0], k)
    v_R[:k] = np.clip(v_R[:k], low[1], high[1])
    return e, v_R, omega_R


def build(controller, tmp_path, precision, name):
    files = generate_c(controller, precision=precision, prefix=name, source=f"test {name}")
    for fname, text in files.items():
        (tmp_path / fname).write_text(text)
    return files, compile_and_load(tmp_path, precision, name)


def compile_and_load(tmp_path, precision, name):
    """Compile ``<name>.c`` in ``tmp_path`` as a shared library; its batch entry as a function."""
    lib = tmp_path / f"lib{name}.so"
    cmd = [CC, *CFLAGS, "-o", str(lib), str(tmp_path / f"{name}.c"), "-lm"]
    run = subprocess.run(cmd, capture_output=True, text=True)
    assert run.returncode == 0, f"{' '.join(cmd)} failed:\n{run.stderr}"
    dll = ctypes.CDLL(str(lib))
    ctype = ctypes.c_double if precision == "double" else ctypes.c_float
    batch = getattr(dll, f"{name}_command_batch")
    ptr = ctypes.POINTER(ctype)
    batch.argtypes = [ctypes.c_long, ptr, ptr, ptr, ptr, ctypes.POINTER(ctypes.c_int)]
    batch.restype = ctypes.c_long
    dtype = np.float64 if precision == "double" else np.float32

    def run_batch(e, v_R, omega_R):
        e = np.ascontiguousarray(e, dtype=dtype)
        v = np.ascontiguousarray(v_R, dtype=dtype)
        w = np.ascontiguousarray(omega_R, dtype=dtype)
        u = np.empty((len(e), 2), dtype=dtype)
        flags = np.empty(len(e), dtype=np.intc)
        n_in = batch(
            len(e),
            e.ctypes.data_as(ptr),
            v.ctypes.data_as(ptr),
            w.ctypes.data_as(ptr),
            u.ctypes.data_as(ptr),
            flags.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
        )
        return u.astype(float), flags.astype(bool), int(n_in)

    return run_batch


def python_command(controller, e, v_R, omega_R):
    ref = SimpleNamespace(v_R=v_R, omega_R=omega_R)
    u = controller.command(0.0, e, ref, None)
    inside = ~controller.law.outside(e, ref)
    return np.asarray(u), np.asarray(inside)


@needs_cc
@pytest.mark.parametrize("kind", ["type1", "it2"])
def test_double_matches_python(designs, tmp_path, kind):
    ctrl = designs[kind]
    _, run = build(ctrl, tmp_path, "double", f"fz_{kind}_d")
    e, v_R, omega_R = random_states(ctrl, N_STATES, seed=17)
    u_c, flags, n_in = run(e, v_R, omega_R)
    u_py, inside = python_command(ctrl, e, v_R, omega_R)
    np.testing.assert_allclose(u_c, u_py, rtol=1e-12, atol=1e-12)
    # the flag is the Python "inside the bounds" predicate, state by state
    np.testing.assert_array_equal(flags, inside)
    assert n_in == int(inside.sum())
    # both kinds of states were drawn
    assert 0.3 < inside.mean() < 0.9


@needs_cc
@pytest.mark.parametrize("kind", ["type1", "it2"])
def test_float_matches_python(designs, tmp_path, kind):
    ctrl = designs[kind]
    _, run = build(ctrl, tmp_path, "float", f"fz_{kind}_f")
    e, v_R, omega_R = random_states(ctrl, N_STATES, seed=18)
    # the same float inputs on both sides: only the arithmetic differs
    e, v_R, omega_R = (np.asarray(x, dtype=np.float32).astype(float) for x in (e, v_R, omega_R))
    u_c, flags, _ = run(e, v_R, omega_R)
    u_py, inside = python_command(ctrl, e, v_R, omega_R)
    # relative to the size of the terms summed: |u_F| + sum_c |K_c e_c|
    ref = SimpleNamespace(v_R=v_R, omega_R=omega_R)
    K = ctrl.gains(ctrl.premises(e, ref))
    scale = np.abs(np.stack([v_R * np.cos(e[:, 2]), omega_R], axis=1))
    scale += np.abs(K * e[:, None, :]).sum(axis=2)
    err = np.abs(u_c - u_py) / scale
    assert err.max() <= 1e-5, f"float: relative error {err.max():.3g} > 1e-5"
    # flags agree wherever no premise is within float rounding of a bound
    low, high = region_of(ctrl)
    z = ctrl.premises(e, ref)
    tol = 1e-6 * np.maximum(1.0, np.maximum(np.abs(low), np.abs(high)))
    clear = ((np.abs(z - low) > tol) & (np.abs(z - high) > tol)).all(axis=1)
    assert clear.mean() > 0.99
    np.testing.assert_array_equal(flags[clear], inside[clear])


@needs_cc
def test_one_state_entry_point(designs, tmp_path):
    """``<prefix>_command`` of one state is the batch's row (and the Python command)."""
    ctrl = designs["type1"]
    files, run = build(ctrl, tmp_path, "double", "fz_one")
    dll = ctypes.CDLL(str(tmp_path / "libfz_one.so"))
    one = dll.fz_one_command
    d3, d2 = ctypes.c_double * 3, ctypes.c_double * 2
    one.argtypes = [d3, ctypes.c_double, ctypes.c_double, d2]
    one.restype = ctypes.c_int
    e, v_R, omega_R = random_states(ctrl, 20, seed=3)
    u_b, flags, _ = run(e, v_R, omega_R)
    for i in range(len(e)):
        u = d2()
        f = one(d3(*e[i]), float(v_R[i]), float(omega_R[i]), u)
        assert list(u) == list(u_b[i])
        assert f == int(flags[i])


@pytest.mark.parametrize("precision", ["double", "float"])
def test_source_has_no_allocation_and_only_sin_cos(designs, precision):
    for kind, ctrl in designs.items():
        files = generate_c(ctrl, precision=precision, prefix="fz", source="card x sha256 abc")
        text = files["fz.c"] + files["fz.h"]
        assert "malloc" not in text and "calloc" not in text and "free(" not in text
        includes = set(re.findall(r"#include\s*([<\"][^>\"]+[>\"])", text))
        assert includes == {'"fz.h"', "<math.h>", "<stddef.h>"}
        code = re.sub(r"/\*.*?\*/", "", files["fz.c"], flags=re.S)
        called = set(re.findall(r"\b([A-Za-z_]\w*)\s*\(", code))
        defined = set(re.findall(r"\b(?:real_t|void|int|long)\s+([A-Za-z_]\w*)\s*\(", code))
        keywords = {"if", "for", "while", "return", "sizeof"}
        libm = called - defined - keywords
        allowed = {"sin", "cos", "fabs"} if precision == "double" else {"sinf", "cosf", "fabsf"}
        assert libm <= allowed and libm, (kind, libm)


def test_header_names_source_version_units_rules(designs):
    from fuzzypdc import __version__

    h = generate_c(designs["it2"], prefix="robot_pdc", source="card it2 */ sha256 0123")[
        "robot_pdc.h"
    ]
    assert "card it2 * / sha256 0123" in h  # a '*/' in the source cannot end the comment
    assert f"fuzzypdc {__version__}" in h
    assert "[m/s]" in h and "[rad/s]" in h and "[rad]" in h
    assert h.count("rule ") >= 16 and "rule 15: omega_R high" in h
    assert "int robot_pdc_command(const robot_pdc_real e[3]" in h
    assert "m = 0.5" in h


def test_constants_are_exact(designs):
    """Every gain is written with 17 digits: parsing the literals gives the doubles back."""
    ctrl = designs["type1"]
    c = generate_c(ctrl)["fuzzypdc.c"]
    table = c.split("F[16][6] = {", 1)[1].split("};", 1)[0]
    table = re.sub(r"/\*.*?\*/", "", table)
    vals = np.array([float(x) for x in re.findall(r"[-+0-9.eE]+", table)])
    np.testing.assert_array_equal(vals, np.asarray(ctrl.F).reshape(-1))


def test_bad_arguments_are_refused(designs):
    ctrl = designs["type1"]
    with pytest.raises(InvalidInputError, match="precision"):
        generate_c(ctrl, precision="half")
    with pytest.raises(InvalidInputError, match="prefix"):
        generate_c(ctrl, prefix="9lives")
    with pytest.raises(InvalidInputError, match="PDCController"):
        generate_c(object())
    from fuzzypdc.robot.controllers.pdc import PDCController
    from fuzzypdc.robot.tracking import SelectedPremises

    other = PDCController(ctrl.model, ctrl.F, premises=SelectedPremises((0, 1, 2, 3)))
    with pytest.raises(InvalidInputError, match="robot's premises"):
        generate_c(other)


@needs_cc
def test_cli_export_c_from_a_card_compiles_and_matches_the_card_runtime(tmp_path, capsys):
    """End to end: `fuzzypdc export --format card`, then `--format c` of the same design; the
    compiled code gives the card runtime's commands (and flags) on random states."""
    from fuzzypdc.cli import main
    from fuzzypdc.deploy.card import load_card
    from fuzzypdc.deploy.runtime import CardController

    card_path = tmp_path / "card.json"
    assert main(["export", "--out", str(card_path)]) == 0
    assert main(["export", "--format", "c", "--prefix", "robot", "--out", str(tmp_path / "c")]) == 0
    capsys.readouterr()
    card = load_card(card_path)
    text = (tmp_path / "c" / "robot.h").read_text()
    assert "type1" in text  # the header names the card it came from
    controller = card.controller()
    run_batch = compile_and_load(tmp_path / "c", "double", "robot")  # the files the CLI wrote
    e, v_R, omega_R = random_states(controller, 2000, seed=17)
    u_c, inside_c, _ = run_batch(e, v_R, omega_R)
    u_rt, inside_rt = CardController(card).command(e, v_R, omega_R)
    np.testing.assert_allclose(u_c, u_rt, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(inside_c, inside_rt)
