"""Fuzzy Lyapunov certificates of given PDC gains (fuzzypdc.synthesis.fuzzy_lyapunov).

Sources: K. Tanaka, T. Hori and H. O. Wang, "A multiple Lyapunov function approach to
stabilization of fuzzy control systems", IEEE TFS 11(4), 2003 (the function
``V = e' sum_k h_k P_k e`` and the bound ``|h_k'| <= phi_k``); L. A. Mozelli, R. M. Palhares and
G. S. C. Avellar, Information Sciences 179(8), 2009 (the slack ``X0`` with ``P_k + X0 >= 0``).
The published examples' numbers could not be recovered here, so the test system is a
constructed pair of stable loops with no common quadratic Lyapunov function (proved by
Clarabel below), stable under slow switching: a fuzzy Lyapunov function with small ``phi``
certifies it.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.design import design_type1
from fuzzypdc.robot.membership_rates import (
    membership_rate_bounds,
    reference_rate_bounds,
    sinc_slope_bound,
)
from fuzzypdc.robot.paths import FastestTimeLaw, Reference, paper_path
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.robot.tracking import ERROR_BOX, premises
from fuzzypdc.synthesis.fuzzy_lyapunov import (
    FLFProblem,
    certify_fuzzy_lyapunov,
    lyapunov_derivative_matrix,
    synthesize_fuzzy_lyapunov,
)
from fuzzypdc.ts.model import TSModel

#: Negative definiteness of the sampled derivative matrices, relative to their norm.
NEG_DEF_RTOL = 1e-9
N_SAMPLES = 400
BACKENDS = ("conic", "cvxpy")


def switched_pair(k: float = 10.0, eps: float = 0.1) -> TSModel:
    """Two stable loops whose ellipses are elongated along perpendicular axes."""
    A1 = np.array([[-eps, 1.0], [-k, -eps]])
    A2 = np.array([[-eps, k], [-1.0, -eps]])
    return TSModel(np.stack([A1, A2]), np.zeros((2, 2, 1)), [("z", 0.0, 1.0)])


def four_rule_loop(seed: int, spread: float = 0.4) -> tuple[TSModel, np.ndarray]:
    """A random 2-premise model near one loop, with gains placing that loop's poles at -2."""
    rng = np.random.default_rng(seed)
    A0 = np.array([[0.0, 1.0], [1.0, 0.0]])
    B0 = np.array([[0.0], [1.0]])
    A = A0 + spread * rng.normal(size=(4, 2, 2))
    B = B0 + 0.1 * rng.normal(size=(4, 2, 1))
    K = np.array([[5.0, 4.0]])  # A0 - B0 K has the double pole -2
    F = K + 0.1 * rng.normal(size=(4, 1, 2))
    return TSModel(A, B, [("z1", -1.0, 1.0), ("z2", 0.0, 2.0)]), F


def assert_decreasing(res, model, F, *, phi=None, beta=None, seed=0):
    """For random h and admissible rates, V' + 2 alpha V = e' S e with S negative definite."""
    rng = np.random.default_rng(seed)
    pb = FLFProblem(model.A, model.B, F)
    r = model.n_rules
    p = model.n_premises
    for _ in range(N_SAMPLES):
        if beta is None:
            h = rng.dirichlet(np.ones(r) * 0.5)
            hdot = rng.uniform(-1, 1, r) * phi
            hdot -= hdot.mean()  # sum hdot = 0 ...
            scale = np.max(np.abs(hdot) / np.maximum(phi, 1e-300))
            hdot = hdot / max(scale, 1.0)  # ... and |hdot_k| <= phi_k
        else:
            z = model.low + rng.uniform(size=p) * (model.high - model.low)
            zdot = rng.uniform(-1, 1, p) * beta
            h = model.firing_strengths(z)
            # chain rule through the sector grades: dh/dt = J(z) zdot
            J = np.zeros((r, p))
            step = 1e-7 * (model.high - model.low)
            for q in range(p):
                dz = np.zeros(p)
                dz[q] = step[q]
                zp = np.clip(z + dz, model.low, model.high)
                zm = np.clip(z - dz, model.low, model.high)
                J[:, q] = (model.firing_strengths(zp) - model.firing_strengths(zm)) / (zp - zm)[q]
            hdot = J @ zdot
        S = lyapunov_derivative_matrix(pb, res.P, h, hdot, res.decay_rate)
        lam = np.linalg.eigvalsh(0.5 * (S + S.T))
        assert lam[-1] < -NEG_DEF_RTOL * np.abs(lam).max()


# ------------------------------------------------------------------------ constructed example


@pytest.mark.parametrize("backend", BACKENDS)
def test_common_p_proved_infeasible_and_flf_certifies(backend):
    model = switched_pair()
    F = np.zeros((2, 1, 2))
    common = certify_fuzzy_lyapunov(model, F, common=True, backend=backend)
    assert common.status == "infeasible"  # a Clarabel proof, whichever back end
    flf = certify_fuzzy_lyapunov(model, F, phi=0.01, backend=backend)
    assert flf.status == "certified"
    assert not np.allclose(flf.P[0], flf.P[1])
    assert_decreasing(flf, model, F, phi=np.full(2, 0.01))
    # the premise-rate form with |z'| <= 0.01 on a unit range is the same bound here
    rates = certify_fuzzy_lyapunov(model, F, premise_rates=[0.01], backend=backend)
    assert rates.status == "certified"
    assert_decreasing(rates, model, F, beta=np.array([0.01]))
    # fast switching destroys it (the rate bound matters): proved infeasible
    assert certify_fuzzy_lyapunov(model, F, phi=0.5, backend=backend).status == "infeasible"


def test_per_rule_relaxation_needs_a_common_p():
    """THW/Mozelli's per-rule blocks ``k, i = i`` make each ``P_k`` a Lyapunov matrix of every
    local loop, so on this pair they are infeasible like the common P."""
    model = switched_pair()
    F = np.zeros((2, 1, 2))
    res = certify_fuzzy_lyapunov(model, F, phi=0.01, relaxation="per-rule")
    assert res.status == "infeasible"


@pytest.mark.parametrize("seed", [1, 4])
def test_flf_certifies_what_common_p_certifies_and_backends_agree(seed):
    model, F = four_rule_loop(seed)
    common = certify_fuzzy_lyapunov(model, F, common=True, objective="max-decay", tol=2e-2)
    assert common.status == "certified", common.message
    alpha = common.decay_rate
    for backend in BACKENDS:
        verdict = certify_fuzzy_lyapunov(model, F, common=True, decay_rate=alpha, backend=backend)
        assert verdict.certified
        # P_k = P, X0 = -P, Phi = 0 (W = 0) is feasible for the phi (premise-rate) form
        for kw in (dict(phi=np.zeros(4)), dict(phi=np.full(4, 5.0)), dict(premise_rates=[5, 5])):
            flf = certify_fuzzy_lyapunov(model, F, decay_rate=alpha, backend=backend, **kw)
            assert flf.status == "certified", (kw, flf.message)
        per_rule = certify_fuzzy_lyapunov(
            model, F, decay_rate=alpha, phi=0.5, backend=backend, relaxation="per-rule"
        )
        sym = certify_fuzzy_lyapunov(model, F, decay_rate=alpha, phi=0.5, backend=backend)
        assert per_rule.certified and sym.certified  # per-rule implies symmetric
        assert_decreasing(sym, model, F, phi=np.full(4, 0.5), seed=seed)


def test_phi_zero_with_equal_p_is_the_common_condition():
    """The common form is the phi form's P_k = P, X0 = -P limit: both give one decay rate."""
    model, F = four_rule_loop(0)
    common = certify_fuzzy_lyapunov(model, F, common=True, objective="max-decay", tol=1e-3)
    assert common.certified
    assert np.allclose(common.P[0], common.P[1:])
    flf0 = certify_fuzzy_lyapunov(model, F, phi=0.0, objective="max-decay", tol=1e-3)
    assert flf0.certified
    assert flf0.decay_rate >= common.decay_rate - 1e-3


def test_cover_e0_gives_a_level_set_in_the_box_through_e0():
    model, F = four_rule_loop(1)
    box = np.array([1.0, 0.5])
    e0 = np.array([0.3, -0.2])
    res = certify_fuzzy_lyapunov(model, F, phi=0.2, box=box, e0=e0, cover_e0=True)
    assert res.certified
    assert res.e0_covered and res.level >= 1.0 - 1e-9 and res.V0_max <= 1.0 + 1e-9
    # every {e' P_k e <= c} lies inside the box
    for Pk in res.P:
        assert np.all(np.sqrt(res.level * np.diag(np.linalg.inv(Pk))) <= box * (1 + 1e-9))


# --------------------------------------------------------------------------------- the robot


@pytest.fixture(scope="module")
def robot_design():
    from fuzzypdc.study.scenarios import E0_PAPER

    ref = Reference(paper_path("a"))
    rd = design_type1(ref, e0=E0_PAPER, box=ERROR_BOX)
    assert rd.certified
    return ref, rd


def test_reference_rate_bounds_contain_and_are_close_to_the_sampled_rates(robot_design):
    ref, _ = robot_design
    b = reference_rate_bounds(ref)
    t = np.linspace(0.0, ref.duration, 200_001)
    s = ref.sample(t)
    dt = t[1] - t[0]
    for bound, sig in ((b.v_R_dot_max, s.v_R), (b.omega_R_dot_max, s.omega_R)):
        fd = np.abs(np.diff(sig)) / dt  # = |derivative| at an intermediate point
        assert fd.max() <= bound
        assert fd.max() >= 0.99 * bound  # the enclosure is tight
    assert np.abs(s.v_R).max() <= b.v_R_max and np.abs(s.omega_R).max() <= b.omega_R_max


def test_sinc_slope_bound():
    x = np.linspace(-np.pi, np.pi, 100_001)
    ds = np.gradient(np.sinc(x / np.pi), x)
    for b in (0.3, np.pi / 2, 2.5, np.pi):
        inside = np.abs(x) <= b
        assert np.abs(ds[inside]).max() <= sinc_slope_bound(b) * (1 + 1e-6)


def test_robot_rate_bounds_contain_finite_differences_on_closed_loop_runs(robot_design):
    ref, rd = robot_design
    rates = membership_rate_bounds(ref, rd.design.F, box=ERROR_BOX, model=rd.model)
    e0 = np.array([[-0.1, -0.1, np.deg2rad(-6.0)], [0.15, -0.1, 0.5], [-0.05, 0.18, -1.0]])
    sim = simulate(ref, rd.controller(), e0, t_final=ref.duration)
    box = np.asarray(ERROR_BOX)
    assert np.all(np.abs(sim.e) <= box)  # the runs stay in the box where the bounds hold
    ref_t = ref.sample(sim.t)
    z = np.stack([premises(sim.e[:, n], ref_t) for n in range(e0.shape[0])], axis=1)  # (K, N, 4)
    h = rd.model.firing_strengths(z)  # (K, N, 16)
    dt = np.diff(sim.t)[:, None, None]
    # mean value theorem: a forward difference is the derivative at an intermediate time
    zd = np.abs(np.diff(z, axis=0)) / dt
    hd = np.abs(np.diff(h, axis=0)) / dt
    assert np.all(zd.max(axis=(0, 1)) <= rates.beta)
    assert np.all(hd.max(axis=(0, 1)) <= rates.phi)
    assert np.all(np.abs(np.diff(sim.e, axis=0)) / dt <= rates.e_dot_max)


def test_robot_type1_gains_certified_by_premise_rates(robot_design):
    """The default type-1 design's gains: a fuzzy Lyapunov function at a decay rate above the
    largest one a common P certifies for the same gains (0.385 1/s when measured)."""
    ref, rd = robot_design
    rates = membership_rate_bounds(ref, rd.design.F, box=ERROR_BOX, model=rd.model)
    alpha = 0.42
    common = certify_fuzzy_lyapunov(rd.model, rd.design.F, common=True, decay_rate=alpha)
    assert common.status == "infeasible"
    flf = certify_fuzzy_lyapunov(
        rd.model, rd.design.F, premise_rates=rates.beta, decay_rate=alpha, box=ERROR_BOX
    )
    assert flf.certified
    assert flf.level > 0
    assert_decreasing(flf, rd.model, rd.design.F, beta=rates.beta)


# --------------------------------------------------------------------------------- bad input


def test_bad_input():
    model = switched_pair()
    F = np.zeros((2, 1, 2))
    with pytest.raises(InvalidInputError, match="gains"):
        certify_fuzzy_lyapunov(model, np.zeros((3, 1, 2)), phi=0.1)
    with pytest.raises(InvalidInputError, match="exactly one"):
        certify_fuzzy_lyapunov(model, F, phi=0.1, premise_rates=[0.1])
    with pytest.raises(InvalidInputError, match="exactly one"):
        certify_fuzzy_lyapunov(model, F)
    with pytest.raises(InvalidInputError, match="phi"):
        certify_fuzzy_lyapunov(model, F, phi=-1.0)
    with pytest.raises(InvalidInputError, match="premise_rates"):
        certify_fuzzy_lyapunov(model, F, premise_rates=[0.1, 0.2])
    with pytest.raises(InvalidInputError, match="cover_e0"):
        certify_fuzzy_lyapunov(model, F, phi=0.1, cover_e0=True)
    with pytest.raises(InvalidInputError, match="relaxation"):
        certify_fuzzy_lyapunov(model, F, phi=0.1, relaxation="polya")
    with pytest.raises(InvalidInputError, match="objective"):
        certify_fuzzy_lyapunov(model, F, phi=0.1, objective="min-cost")
    with pytest.raises(InvalidInputError, match="box"):
        certify_fuzzy_lyapunov(model, F, phi=0.1, box=[1.0, -1.0])
    fast = Reference(paper_path("a"), FastestTimeLaw(v_max=1.0, omega_max=5.0, a_max=2.0))
    with pytest.raises(InvalidInputError, match="FixedDuration"):
        reference_rate_bounds(fast)
    with pytest.raises(InvalidInputError, match="gains"):
        membership_rate_bounds(Reference(paper_path("a")), np.zeros((4, 2, 3)))


def test_symmetric_blocks_count():
    """One block per multiset {a <= b <= c} of rules: C(r + 2, 3)."""
    model, F = four_rule_loop(0)
    res = certify_fuzzy_lyapunov(model, F, phi=0.1)
    fam = {b.family: b for b in res.certificate.blocks}
    assert len(fam["flf_sym_abc"].indices) == len(
        list(itertools.combinations_with_replacement(range(4), 3))
    )


def test_flf_enlarges_the_certified_decay_rate():
    """Seed 4: the common P certifies about 1.02 1/s, the phi form with phi = 0.5 about 1.23."""
    model, F = four_rule_loop(4)
    assert certify_fuzzy_lyapunov(model, F, common=True, decay_rate=1.1).status == "infeasible"
    flf = certify_fuzzy_lyapunov(model, F, phi=0.5, decay_rate=1.1)
    assert flf.certified
    assert_decreasing(flf, model, F, phi=np.full(4, 0.5), seed=4)


def test_robot_start_covered_by_flf_but_not_by_a_common_p(robot_design):
    """Path (a), the default type-1 design's gains: no common P has e0 = E0_PAPER in a level set
    inside the box (proved by Clarabel), a premise-rate fuzzy Lyapunov function does (measured:
    max_k e0' P_k e0 = 0.9999 <= c = 1.0001), and V decreases along the simulated run."""
    from fuzzypdc.study.scenarios import E0_PAPER

    ref, rd = robot_design
    F = rd.design.F
    rates = membership_rate_bounds(ref, F, box=ERROR_BOX, model=rd.model)
    kw = dict(box=ERROR_BOX, e0=E0_PAPER, cover_e0=True)
    assert certify_fuzzy_lyapunov(rd.model, F, common=True, **kw).status == "infeasible"
    flf = certify_fuzzy_lyapunov(rd.model, F, premise_rates=rates.beta, **kw)
    assert flf.certified and flf.e0_covered
    sim = simulate(ref, rd.controller(), E0_PAPER, t_final=ref.duration)
    e = sim.e[:, 0]
    h = rd.model.firing_strengths(premises(e, ref.sample(sim.t)))
    V = np.einsum("tk,ta,kab,tb->t", h, e, flf.P, e)
    assert V[0] <= flf.level and np.all(np.diff(V) < 0)


# --------------------------------------------------------------------------------- synthesis


@pytest.mark.parametrize("backend", BACKENDS)
def test_synthesis_certificate_holds_for_the_closed_loop(backend):
    """Descriptor synthesis (Mozelli, Palhares and Avellar 2009, fixed mu): the returned gains
    and P_k make V' + 2 alpha V negative for every h and every admissible premise rate."""
    model, _ = four_rule_loop(4)
    beta = np.array([0.5, 0.5])
    d = synthesize_fuzzy_lyapunov(
        model, premise_rates=beta, mu=0.1, decay_rate=1.0, gain_bound=50.0, backend=backend
    )
    assert d.certified, d.message
    assert np.linalg.norm(d.F, ord=2, axis=(1, 2)).max() <= 50.0 * (1 + 1e-6)
    assert_decreasing(d, model, d.F, beta=beta, seed=1)
    common = synthesize_fuzzy_lyapunov(
        model, premise_rates=beta, lyapunov_premises=(), mu=0.1, decay_rate=1.0, backend=backend
    )
    assert common.certified
    assert np.allclose(common.P, common.P[0])


def test_synthesis_on_the_robot_with_a_reference_scheduled_p(robot_design):
    """P scheduled on omega_R only: its rate is the reference's, whatever the gains; the
    certificate then holds for any rates of the other premises."""
    ref, rd = robot_design
    rr = reference_rate_bounds(ref)
    beta = np.array([rr.omega_R_dot_max, 0.0, 0.0, 0.0])
    d = synthesize_fuzzy_lyapunov(
        rd.model,
        premise_rates=beta,
        lyapunov_premises=(0,),
        mu=0.1,
        decay_rate=1.2,
        gain_bound=1e3,
        box=ERROR_BOX,
    )
    assert d.certified, d.message
    assert np.abs(d.F).max() <= 1e3
    true = membership_rate_bounds(ref, d.F, box=ERROR_BOX, model=rd.model)
    assert d.rates_hold(true.beta)
    fast = true.beta.copy()
    fast[0] = beta[0]
    assert_decreasing(d, rd.model, d.F, beta=fast, seed=2)


def test_synthesis_bad_input():
    model, _ = four_rule_loop(0)
    with pytest.raises(InvalidInputError, match="premise_rates"):
        synthesize_fuzzy_lyapunov(model, premise_rates=[1.0])
    with pytest.raises(InvalidInputError, match="lyapunov_premises"):
        synthesize_fuzzy_lyapunov(model, premise_rates=[1.0, 1.0], lyapunov_premises=(2,))
    with pytest.raises(InvalidInputError, match="mu"):
        synthesize_fuzzy_lyapunov(model, premise_rates=[1.0, 1.0], mu=0.0)


def test_the_tanaka_hori_wang_example_has_no_common_p_but_a_fuzzy_lyapunov_function():
    """Tanaka, Hori and Wang (IEEE TFS 11(4), 2003), the two-rule autonomous example
    ``A1 = [[-5, -4], [-1, -2]]``, ``A2 = [[-2, -4], [20, -2]]`` (both Hurwitz), as it is
    reproduced in the fuzzy-Lyapunov literature (e.g. Mozelli et al. 2009); the matrices are
    recalled, not checked against the paper here.  The literature's point, and this test's:
    no common quadratic Lyapunov function exists, a fuzzy one does for bounded ``|h'|``."""
    A1 = np.array([[-5.0, -4.0], [-1.0, -2.0]])
    A2 = np.array([[-2.0, -4.0], [20.0, -2.0]])
    assert np.all(np.linalg.eigvals(A1).real < 0) and np.all(np.linalg.eigvals(A2).real < 0)
    model = TSModel(np.stack([A1, A2]), np.zeros((2, 2, 1)), [("z", 0.0, 1.0)])
    F = np.zeros((2, 1, 2))
    assert certify_fuzzy_lyapunov(model, F, common=True).status == "infeasible"
    flf = certify_fuzzy_lyapunov(model, F, phi=0.5)
    assert flf.certified, flf.message
    # and the certified P_k make V' < 0 for every h and every |h'| <= 0.5 (numpy)
    for h1 in np.linspace(0.0, 1.0, 11):
        h = np.array([h1, 1.0 - h1])
        Acl = h[0] * A1 + h[1] * A2
        Ph = h[0] * flf.P[0] + h[1] * flf.P[1]
        for hd in (-0.5, 0.5):
            Vdot = hd * (flf.P[0] - flf.P[1]) + Acl.T @ Ph + Ph @ Acl
            assert np.linalg.eigvalsh(0.5 * (Vdot + Vdot.T)).max() < 0
    # too fast a membership: no certificate (Clarabel's proof)
    assert certify_fuzzy_lyapunov(model, F, phi=5.0).status == "infeasible"
