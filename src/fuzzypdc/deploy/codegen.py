"""Generated C99 for the robot's type-1 and interval type-2 PDC laws (issue 17, SPEC 3, 6, 7).

`generate_c` turns a `fuzzypdc.robot.controllers.pdc.PDCController` or a
`fuzzypdc.robot.controllers.it2pdc.IT2PDCController` (16 rules on the robot's premises) into a
header and a source file that compute the whole command of ``command(t, e, ref, xc)``:

    ``u = u_F + u_B``,  ``u_F = (v_R cos e_theta, omega_R)``,  ``u_B = -sum_i k_i(z) F_i e``,

with the premises ``z = (omega_R, v_R sinc(e_theta), e_y, e_x)`` computed inside, the rule weights
``k_i = h_i`` (type-1 sector grades, `fuzzypdc.ts.model.TSModel.firing_strengths`) or
``k_i = (1 - m) h_i^lower + m h_i^upper`` (normalised IT2 grades, `fuzzypdc.ts.it2`), and the
rule order of `fuzzypdc.ts.model.rule_bits` (``z_1`` the most significant bit).  The C returns 1
when every premise lies inside the model's bounds (with the slack of
`fuzzypdc.ts.model.PremiseVariable.contains`): the T-S model is exact there and the design's
certificate applies; 0 otherwise (the command is still computed, with clipped grades, as the
Python controller does).

The code allocates nothing, calls no libm function but ``sin`` and ``cos`` (``sinf``, ``cosf``
for ``precision="float"``), and compiles with ``cc -std=c99 -Wall -Wextra -Werror -pedantic``.
Constants are written with 17 significant digits, so the double build holds the Python values to
the last bit; ``sinc`` is numpy's (``sin(x) / x`` at ``x = pi (a / pi)``, 1 at 0), as
`fuzzypdc.robot.kinematics.sinc` computes it.  Checked against the Python controllers on 100,000
random states in ``tests/test_codegen.py`` (the double build agrees to 1e-12, the type-1 one to
the last bit on x86-64); compile without ``-ffast-math``, which reorders the sums and may fold
``pi (a / pi)`` into ``a``.
"""

from __future__ import annotations

import re

import numpy as np

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.ts.model import BOUND_RTOL, rule_bits

__all__ = ["generate_c", "PRECISIONS"]

#: Floating-point types `generate_c` accepts for ``precision``.
PRECISIONS = ("double", "float")

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def generate_c(
    controller, *, precision: str = "double", prefix: str = "fuzzypdc", source: str | None = None
) -> dict[str, str]:
    """C99 header and source computing the robot command of a type-1 or IT2 PDC controller.

    Parameters
    ----------
    controller : PDCController or IT2PDCController
        A robot controller with the robot's premises
        ``(omega_R, v_R sinc(e_theta), e_y, e_x)`` (``premises=None`` when it was built),
        16 rules, 3 states and 2 inputs.
    precision : {"double", "float"}, keyword-only
        The C type of every input, output, constant and intermediate.
    prefix : str, keyword-only
        Name of the files (``<prefix>.h``, ``<prefix>.c``) and of every public C symbol; a C
        identifier.
    source : str, optional, keyword-only
        A short text naming where the controller came from (for example a card's name and
        sha256), written in the header comment.

    Returns
    -------
    dict of str to str
        ``{"<prefix>.h": header, "<prefix>.c": source}``.  The header declares

        - ``int <prefix>_command(const T e[3], T v_R, T omega_R, T u[2])``: ``u = (v [m/s],
          omega [rad/s])`` for ``e = (e_x [m], e_y [m], e_theta [rad])``, ``v_R`` [m/s],
          ``omega_R`` [rad/s]; returns 1 when every premise is inside the certified T-S region,
          else 0;
        - ``long <prefix>_command_batch(long n, const T *e, const T *v_R, const T *omega_R,
          T *u, int *flags)``: the same for ``n`` rows (``e`` of ``3 n``, ``u`` of ``2 n``
          values, row-major; ``flags`` may be NULL); returns the number of rows inside;

        with ``T = <prefix>_real`` (``double`` or ``float``).

    Raises
    ------
    InvalidInputError
        On another controller type, other premises or sizes, an unknown precision or a prefix
        that is not a C identifier.
    """
    from fuzzypdc import __version__
    from fuzzypdc.robot.controllers.it2pdc import IT2PDCController
    from fuzzypdc.robot.controllers.pdc import PDCController
    from fuzzypdc.robot.tracking import PREMISE_NAMES
    from fuzzypdc.robot.tracking import premises as robot_premises

    if precision not in PRECISIONS:
        raise InvalidInputError(
            f"precision: expected one of {list(PRECISIONS)} but found {precision!r}"
        )
    if not isinstance(prefix, str) or not _IDENT.match(prefix):
        raise InvalidInputError(
            f"prefix: expected a C identifier (letters, digits, '_', not starting with a digit) "
            f"but found {prefix!r}; try prefix='fuzzypdc'"
        )
    if isinstance(controller, IT2PDCController):
        kind = "it2"
        model = controller.model
        region = model.outer
    elif isinstance(controller, PDCController):
        kind = "type1"
        model = region = controller.model
    else:
        raise InvalidInputError(
            f"controller: expected a fuzzypdc.robot PDCController or IT2PDCController but found "
            f"{type(controller).__name__}; other controllers have no generated C"
        )
    sizes = (model.n_premises, model.n_states, model.n_inputs, model.n_rules)
    if controller.premises is not robot_premises or sizes != (4, 3, 2, 16):
        raise InvalidInputError(
            f"controller: expected the robot's premises {list(PREMISE_NAMES)} with 16 rules, 3 "
            f"states and 2 inputs but found premises {controller.premises!r} and (p, n, m, r) = "
            f"{sizes}; build the controller with premises=None"
        )
    F = np.asarray(controller.F, dtype=float).reshape(16, 6)
    low, high = np.asarray(region.low, dtype=float), np.asarray(region.high, dtype=float)
    # the slack of PremiseVariable.contains, as the law's region test uses it
    slack = BOUND_RTOL * np.maximum(1.0, np.maximum(np.abs(low), np.abs(high)))
    g = _Gen(precision, prefix)
    bits = rule_bits(4)
    names = tuple(model.names)
    rule_lines = [
        f" *   rule {i:2d}: "
        + ", ".join(f"{nm} {'high' if b else 'low'}" for nm, b in zip(names, row))
        for i, row in enumerate(bits)
    ]
    if kind == "it2":
        a0, a1, b0, b1 = (
            np.array([getattr(p, key) for p in model.premises], dtype=float)
            for key in ("a_min", "a_max", "b_min", "b_max")
        )
        law = (
            f"interval type-2 PDC, u_B = -sum_i ((1 - m) h_i^lower + m h_i^upper) F_i e, "
            f"m = {_num(controller.weight_m)}"
        )
        bounds_lines = [
            f" *   {nm}: a in [{_num(x0)}, {_num(x1)}], b in [{_num(y0)}, {_num(y1)}]"
            for nm, x0, x1, y0, y1 in zip(names, a0, a1, b0, b1)
        ]
    else:
        law = "type-1 PDC, u_B = -sum_i h_i(z) F_i e"
        bounds_lines = [
            f" *   {nm}: [{_num(lo)}, {_num(hi)}]" for nm, lo, hi in zip(names, low, high)
        ]
    header = _header(g, law, source, __version__, names, bounds_lines, rule_lines, kind)
    body = [
        f"/* {prefix}.c: generated by fuzzypdc {__version__} (fuzzypdc.deploy.codegen); do not",
        f" * edit. See {prefix}.h for the law, the units and the rule order. */",
        f'#include "{prefix}.h"',
        "",
        "#include <math.h>",
        "#include <stddef.h>",
        "",
        f"typedef {precision} real_t;",
        "",
        "/* premise bounds of the certified region, widened by the slack of the Python check */",
        g.array("INSIDE_LO", low - slack),
        g.array("INSIDE_HI", high + slack),
    ]
    if kind == "it2":
        body += [
            "/* footprints: upper grade of the high set on [a_min, b_min], lower on */",
            "/* [a_max, b_max] */",
            g.array("A_MIN", a0),
            g.array("UPPER_WIDTH", b0 - a0),
            g.array("A_MAX", a1),
            g.array("LOWER_WIDTH", b1 - a1),
            f"static const real_t WEIGHT_M = {g.lit(controller.weight_m)};",
            f"static const real_t WEIGHT_L = {g.lit(1.0 - controller.weight_m)};",
        ]
    else:
        body += [
            "/* sector grade of the high set: (z - LOW) / WIDTH, clipped to [0, 1] */",
            g.array("LOW", low),
            g.array("WIDTH", high - low),
        ]
    body += [
        "/* rule gains F_i, row-major (2 x 3) per rule: u_B = -sum_i k_i F_i e */",
        "static const real_t F[16][6] = {",
    ]
    for i, row in enumerate(F):
        sep = "," if i < 15 else ""
        body.append(f"    {{{', '.join(g.lit(x) for x in row)}}}{sep} /* rule {i} */")
    body += ["};", "", _helpers(g, kind), _command(g, kind, prefix), _batch(prefix)]
    return {f"{prefix}.h": header, f"{prefix}.c": "\n".join(body)}


# ------------------------------------------------------------------ text pieces


class _Gen:
    """Literals and names of one precision."""

    def __init__(self, precision: str, prefix: str):
        self.precision = precision
        self.prefix = prefix
        self.f = "f" if precision == "float" else ""

    def lit(self, x) -> str:
        """A C literal of ``x`` with 17 significant digits (the double to the last bit)."""
        x = float(x)
        if not np.isfinite(x):
            raise InvalidInputError(f"controller: expected finite constants but found {x!r}")
        s = f"{x:.17g}"
        if "e" not in s and "." not in s:
            s += ".0"
        return s + self.f

    def array(self, name: str, values) -> str:
        vals = ", ".join(self.lit(v) for v in np.asarray(values, dtype=float))
        return f"static const real_t {name}[4] = {{{vals}}};"

    def fn(self, name: str) -> str:
        return name + self.f


def _num(x) -> str:
    return f"{float(x):.17g}"


def _comment_text(text: str) -> str:
    """``text`` safe inside a C block comment, on one line."""
    return " ".join(str(text).replace("*/", "* /").split())


def _header(g: _Gen, law, source, version, names, bounds_lines, rule_lines, kind) -> str:
    p = g.prefix
    guard = p.upper() + "_H"
    src = _comment_text(source) if source is not None else "(not given)"
    lines = [
        f"/* {p}.h: generated by fuzzypdc {version} (fuzzypdc.deploy.codegen); do not edit.",
        " *",
        f" * Source: {src}",
        f" * Law: {law};",
        " *   u = u_F + u_B, u_F = (v_R cos(e_theta), omega_R), premises",
        " *   z = (omega_R, v_R sinc(e_theta), e_y, e_x), sinc(a) = sin(a) / a, sinc(0) = 1.",
        f" * Precision: {g.precision}. No allocation; libm: {g.fn('sin')}, {g.fn('cos')} only.",
        " * Units: e = (e_x [m], e_y [m], e_theta [rad]) in the robot frame, v_R [m/s],",
        " *   omega_R [rad/s]; u = (v [m/s], omega [rad/s]), not saturated (the wheel limit is",
        " *   the plant's).",
        " * The flag: 1 when every premise is inside the bounds of the certified T-S region",
        " *   (relative slack 1e-12), else 0 (outside, the certificate does not apply).",
        " * Premise bounds"
        + (" (footprints; outer bounds [a_min, b_max])" if kind == "it2" else "")
        + ":",
        *bounds_lines,
        f" * Rule order (premise {names[0]} the most significant bit, high = bit set):",
        *rule_lines,
        " */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        f"typedef {g.precision} {p}_real;",
        "",
        f"#define {p.upper()}_N_RULES 16",
        f"#define {p.upper()}_N_PREMISES 4",
        "",
        "/* u = (v, omega) for one state; returns 1 inside the certified region, else 0. */",
        f"int {p}_command(const {p}_real e[3], {p}_real v_R, {p}_real omega_R, {p}_real u[2]);",
        "",
        "/* n states, e (n x 3) and u (n x 2) row-major; flags (n) may be NULL.",
        " * Returns the number of states inside the certified region. */",
        f"long {p}_command_batch(long n, const {p}_real *e, const {p}_real *v_R,",
        f"    const {p}_real *omega_R, {p}_real *u, int *flags);",
        "",
        f"#endif /* {guard} */",
        "",
    ]
    return "\n".join(lines)


def _helpers(g: _Gen, kind: str) -> str:
    one, zero, half = g.lit(1.0), g.lit(0.0), g.lit(0.5)
    pi = g.lit(np.pi)
    out = [
        "/* clip to [0, 1] as numpy.clip does (NaN stays NaN) */",
        "static real_t clip01(real_t x)",
        "{",
        f"    return x < {zero} ? {zero} : (x > {one} ? {one} : x);",
        "}",
        "",
        "/* numpy.sinc(a / pi), as fuzzypdc.robot.kinematics.sinc computes it */",
        "static real_t sinc(real_t a)",
        "{",
        f"    const real_t x = {pi} * (a / {pi});",
        f"    return x == {zero} ? {one} : {g.fn('sin')}(x) / x;",
        "}",
        "",
    ]
    if kind == "it2":
        out += [
            "/* normalised (lower low, lower high, upper low, upper high) of premise j */",
            "static void grades(real_t z, int j, real_t gl[2], real_t gu[2])",
            "{",
            "    const real_t U = clip01((z - A_MIN[j]) / UPPER_WIDTH[j]);",
            "    real_t L = clip01((z - A_MAX[j]) / LOWER_WIDTH[j]);",
            "    real_t den_l, den_u;",
            "    if (U < L) {",
            "        L = U;",
            "    }",
            f"    den_l = {one} - U + L;",
            f"    if (den_l > {zero}) {{",
            f"        gl[0] = ({one} - U) / den_l;",
            "        gl[1] = L / den_l;",
            "    } else {",
            f"        gl[0] = {half};",
            f"        gl[1] = {half};",
            "    }",
            f"    den_u = {one} - L + U;",
            f"    gu[0] = ({one} - L) / den_u;",
            "    gu[1] = U / den_u;",
            "}",
            "",
        ]
    return "\n".join(out)


def _command(g: _Gen, kind: str, p: str) -> str:
    zero, one = g.lit(0.0), g.lit(1.0)
    out = [
        f"int {p}_command(const real_t e[3], real_t v_R, real_t omega_R, real_t u[2])",
        "{",
        "    const real_t ex = e[0], ey = e[1], et = e[2];",
        "    real_t z[4];",
        f"    real_t k[6] = {{{', '.join([zero] * 6)}}};",
        "    int inside = 1, j, r, b0, b1, b2, b3, c;",
        "    z[0] = omega_R;",
        "    z[1] = v_R * sinc(et);",
        "    z[2] = ey;",
        "    z[3] = ex;",
        "    for (j = 0; j < 4; ++j) {",
        "        if (!(z[j] >= INSIDE_LO[j] && z[j] <= INSIDE_HI[j])) {",
        "            inside = 0;",
        "        }",
        "    }",
    ]
    if kind == "it2":
        out += [
            "    {",
            "        real_t gl[4][2], gu[4][2];",
            "        for (j = 0; j < 4; ++j) {",
            "            grades(z[j], j, gl[j], gu[j]);",
            "        }",
            "        /* the Kronecker tree of the rule order; k_i = lower_i + upper_i */",
            "        r = 0;",
            "        for (b0 = 0; b0 < 2; ++b0) {",
            "            const real_t l0 = WEIGHT_L * gl[0][b0], u0 = WEIGHT_M * gu[0][b0];",
            "            for (b1 = 0; b1 < 2; ++b1) {",
            "                const real_t l1 = l0 * gl[1][b1], u1 = u0 * gu[1][b1];",
            "                for (b2 = 0; b2 < 2; ++b2) {",
            "                    const real_t l2 = l1 * gl[2][b2], u2 = u1 * gu[2][b2];",
            "                    for (b3 = 0; b3 < 2; ++b3) {",
            "                        const real_t w = l2 * gl[3][b3] + u2 * gu[3][b3];",
            "                        for (c = 0; c < 6; ++c) {",
            "                            k[c] += w * F[r][c];",
            "                        }",
            "                        ++r;",
            "                    }",
            "                }",
            "            }",
            "        }",
            "    }",
        ]
    else:
        out += [
            "    {",
            "        real_t g[4][2];",
            "        for (j = 0; j < 4; ++j) {",
            "            g[j][1] = clip01((z[j] - LOW[j]) / WIDTH[j]);",
            f"            g[j][0] = {one} - g[j][1];",
            "        }",
            "        /* the Kronecker tree of the rule order (the product order of Python's) */",
            "        r = 0;",
            "        for (b0 = 0; b0 < 2; ++b0) {",
            "            const real_t p0 = g[0][b0];",
            "            for (b1 = 0; b1 < 2; ++b1) {",
            "                const real_t p1 = p0 * g[1][b1];",
            "                for (b2 = 0; b2 < 2; ++b2) {",
            "                    const real_t p2 = p1 * g[2][b2];",
            "                    for (b3 = 0; b3 < 2; ++b3) {",
            "                        const real_t h = p2 * g[3][b3];",
            "                        for (c = 0; c < 6; ++c) {",
            "                            k[c] += h * F[r][c];",
            "                        }",
            "                        ++r;",
            "                    }",
            "                }",
            "            }",
            "        }",
            "    }",
        ]
    out += [
        "    /* u = u_F + u_B, u_B = -K(z) e */",
        f"    u[0] = v_R * {g.fn('cos')}(et) - (k[0] * ex + k[1] * ey + k[2] * et);",
        "    u[1] = omega_R - (k[3] * ex + k[4] * ey + k[5] * et);",
        "    return inside;",
        "}",
        "",
    ]
    return "\n".join(out)


def _batch(p: str) -> str:
    return "\n".join(
        [
            f"long {p}_command_batch(long n, const real_t *e, const real_t *v_R,",
            "    const real_t *omega_R, real_t *u, int *flags)",
            "{",
            "    long i, n_inside = 0;",
            "    for (i = 0; i < n; ++i) {",
            f"        const int f = {p}_command(e + 3 * i, v_R[i], omega_R[i], u + 2 * i);",
            "        n_inside += f;",
            "        if (flags != NULL) {",
            "            flags[i] = f;",
            "        }",
            "    }",
            "    return n_inside;",
            "}",
            "",
        ]
    )
