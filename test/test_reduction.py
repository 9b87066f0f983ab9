"""The reduction: basis, Fréchet operators, velocity treatments, nrom().

No time marching here (test_romfom.py holds the limit-cycle comparisons)."""
import math

import numpy as np
import pytest

from harvester_sim.model import BASELINE, Harvester, jacobian, matrices, nfom
from harvester_sim.model.system import ALPHA
from harvester_sim.paper_values import Printed, load
from harvester_sim.reduction import (
    cubic_operator,
    eigenvalue_derivatives,
    expanded_operator,
    nrom,
    parse_basis,
    quadratic_operator,
    reduced_cubic,
    reduced_jacobian,
    reduction,
)
from harvester_sim.reduction.treatments import expanded_eigenvalues

CASE = Harvester("plunge", 0.2, 1.0)
PAPER_BASES = [row["basis"] for row in load()["tab:basis"]["rows"]]


def block_mask(basis):
    mask = np.zeros((basis.q, basis.q), dtype=bool)
    for mode in basis.modes:
        mask[mode.columns, mode.columns] = True
    return mask


@pytest.mark.parametrize("spec", PAPER_BASES)
def test_basis_is_biorthonormal_and_has_the_papers_size(spec):
    basis = reduction(CASE, basis=spec).basis
    assert np.abs(basis.W.T @ basis.V - np.eye(basis.q)).max() < 1e-12
    q_paper = int(next(r["q"] for r in load()["tab:basis"]["rows"] if r["basis"] == spec))
    # the paper's "full spectrum" row prints q = 14; the spectrum of the fifteen-state
    # system has fifteen eigenvalues (reported to the lead)
    assert basis.q == (15 if spec == "full" else q_paper)


def test_modes_are_chosen_by_mechanism_and_match_tab_modes():
    paper = {row["type"]: row for row in load()["tab:modes"]["rows"] if row["im"] is not None}
    basis = reduction(CASE, basis="critical,second,flap,electrical").basis
    kinds = [m.type for m in basis.modes]
    assert kinds == ["critical", "second", "flap", "transducer", "kussner"]
    for mode in basis.modes[:3]:
        assert Printed(paper[mode.type]["re"]).agrees(mode.eigenvalue.real)
        assert Printed(paper[mode.type]["im"]).agrees(mode.eigenvalue.imag)
    real = {row["re"] for row in load()["tab:modes"]["rows"] if row["im"] is None}
    for mode in basis.modes[3:]:
        assert mode.eigenvalue.imag == 0.0
        assert any(Printed(re).agrees(mode.eigenvalue.real) for re in real)
    # the two electrical modes are the real eigenvalues nearest -1/(U*_ref r)
    lam = np.linalg.eigvals(jacobian(7.0, harvester=CASE))
    real_lam = np.sort(lam[lam.imag == 0].real)
    nearest = real_lam[np.argsort(np.abs(real_lam + 1 / 7.0))[:2]]
    assert sorted(m.eigenvalue.real for m in basis.modes[3:]) == pytest.approx(sorted(nearest), abs=1e-14)


def test_the_real_pair_reproduces_the_eigenvalue_block():
    a = jacobian(7.0, harvester=CASE)
    basis = reduction(CASE, basis="critical").basis
    lam = basis.modes[0].eigenvalue
    assert basis.W.T @ a @ basis.V == pytest.approx(
        np.array([[lam.real, -lam.imag], [lam.imag, lam.real]]), abs=1e-14)
    # x = V z stays real and spans A-invariant subspace: A V = V A_r
    assert np.abs(a @ basis.V - basis.V @ (basis.W.T @ a @ basis.V)).max() < 1e-14


def test_parse_basis_is_canonical_and_validated():
    assert parse_basis("second, critical") == ("critical", "second")
    assert parse_basis(["flap", "electrical", "critical"]) == ("critical", "flap", "electrical")
    assert parse_basis("critical,full") == ("full",)
    for bad in ("", "critical,critical", "pitch", "critical,"):
        with pytest.raises(ValueError):
            parse_basis(bad)
    with pytest.raises(ValueError, match="harvester"):
        reduction(BASELINE, basis="critical,electrical")


def test_reduction_is_cached_per_case():
    assert reduction(CASE) is reduction(Harvester("plunge", 0.2, 1.0), basis="second,critical")
    assert reduction(CASE) is not reduction(CASE, u_ref=7.5)


def test_stencils_are_exact_for_a_cubic_in_u_star():
    coef = np.array([0.3 - 0.1j, -0.02 + 0.05j, 0.011 + 0.003j, -0.004 + 0.002j])

    def lam(u):
        du = u - 7.0
        return sum(c * du ** k for k, c in enumerate(coef))

    def jac(u):  # a real 2x2 block with eigenvalues lam(u), conj(lam(u))
        l = lam(u)
        return np.array([[l.real, -l.imag], [l.imag, l.real]])

    d = eigenvalue_derivatives(jac, 7.0, [lam(7.0)], order=4, step=0.05)
    exact = [c * math.factorial(k) for k, c in enumerate(coef)] + [0.0]
    assert d[:, 0] == pytest.approx(exact, abs=1e-9)
    assert expanded_eigenvalues(d, 0.8, order=3)[0] == pytest.approx(lam(7.8), abs=1e-9)


def test_first_derivative_agrees_with_perturbation_theory():
    # d lambda / dU* = psi^H (dA/dU*) phi / psi^H phi, with dA/dU* by a small central step
    import scipy.linalg
    a = jacobian(7.0, harvester=CASE)
    lam, left, right = scipy.linalg.eig(a, left=True, right=True)
    i = np.argmax(np.where(lam.imag > 0, lam.real, -np.inf))
    e = 1e-6
    da = (jacobian(7.0 + e, harvester=CASE) - jacobian(7.0 - e, harvester=CASE)) / (2 * e)
    exact = left[:, i].conj() @ da @ right[:, i] / (left[:, i].conj() @ right[:, i])
    derivs = reduction(CASE).derivatives
    assert derivs[1, 0] == pytest.approx(exact, abs=1e-7)


def test_both_treatments_coincide_at_u_ref():
    expand = reduced_jacobian(7.0, CASE, treatment="expand")
    reproject = reduced_jacobian(7.0, CASE, treatment="reproject")
    assert np.abs(expand - reproject).max() < 1e-14


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4])
def test_expansion_never_couples_the_retained_modes(order):
    for spec in ("critical,second", "critical,second,flap,electrical"):
        red = reduction(CASE, basis=spec, order=max(order, 3))
        off = ~block_mask(red.basis)
        for u in (6.2, 7.6, 8.5):
            a = reduced_jacobian(u, CASE, basis=spec, treatment="expand", order=order)
            assert np.all(a[off] == 0.0)
            assert np.abs(reduced_jacobian(u, CASE, basis=spec, treatment="reproject")[off]).max() > 1e-3
    red = reduction(CASE)
    assert np.all(expanded_operator(red.basis, red.derivatives, 0.0, order=0)
                  == expanded_operator(red.basis, red.derivatives, 1.3, order=0))


def test_quadratic_operator_vanishes():
    for spec in ("critical,second", "full"):
        basis = reduction(CASE, basis=spec).basis
        b = quadratic_operator(nfom(7.3, harvester=CASE).rhs, basis.V, basis.W)
        # zero to rounding of F (an odd function of x here); against O(1) for a real term
        assert b.shape == (basis.q,) * 3 and np.abs(b).max() < 1e-14
    # ...while the same construction finds a quadratic term when there is one
    basis = reduction(CASE).basis
    f = nfom(7.0, harvester=CASE)
    quad = lambda x: f.rhs(x) + np.einsum("...i,...i->...", x, x)[..., None] * np.ones(15)
    b = quadratic_operator(quad, basis.V, basis.W)
    expected = 2.0 * np.einsum("l,ni,nj->lij", basis.W.T @ np.ones(15), basis.V, basis.V)
    assert b == pytest.approx(expected, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("treatment", ["expand", "reproject"])
@pytest.mark.parametrize("spec", ["critical,second", "critical,second,flap,electrical", "full"])
def test_matrix_free_cubic_equals_the_structured_projection(treatment, spec):
    system = nrom(7.6, CASE, basis=spec, treatment=treatment)
    cubic = reduced_cubic(system)
    z = np.random.default_rng(1).normal(size=(6, system.n)) * 0.2
    scale = np.abs(system.nonlinear(z)).max()
    assert np.abs(cubic(z) - system.nonlinear(z)).max() < 1e-12 * max(scale, 1.0)
    # the exact cubic of this model, W^T [0; -M^-1 e_alpha k_alpha beta_alpha alpha^3; 0]
    u_c = system.case.u_cubic
    mats = matrices(u_c, harvester=CASE)
    col = np.zeros(15)
    col[3:6] = -np.linalg.inv(mats.M)[:, ALPHA] * 100.0 / u_c ** 2
    alpha = system.reconstruct(z)[:, ALPHA]
    assert system.nonlinear(z) == pytest.approx((alpha ** 3)[:, None] * (system.projector @ col),
                                                rel=1e-12, abs=1e-15)
    dense = cubic.dense()
    assert np.allclose(dense, dense.transpose(0, 2, 1, 3)) and np.allclose(dense, dense.transpose(0, 3, 2, 1))
    assert cubic.values.shape[1] == system.n * (system.n + 1) * (system.n + 2) // 6


def test_cubic_operator_recovers_a_known_trilinear_form():
    rng = np.random.default_rng(2)
    n, q = 7, 3
    V, W = rng.normal(size=(n, q)), rng.normal(size=(n, q))
    T = rng.normal(size=(n, n, n, n))
    T = sum(T.transpose(0, *p) for p in [(1, 2, 3), (1, 3, 2), (2, 1, 3), (2, 3, 1), (3, 1, 2), (3, 2, 1)]) / 6
    lin = rng.normal(size=(n, n))
    residual = lambda x: x @ lin.T + np.einsum("lijk,...i,...j,...k->...l", T, x, x, x) / 6
    dense = cubic_operator(residual, V, W).dense()
    assert dense == pytest.approx(np.einsum("nl,nijk,ia,jb,kc->labc", W, T, V, V, V), rel=1e-9, abs=1e-10)


def test_cubic_conventions():
    ref, at = nfom(7.0, harvester=CASE), nfom(7.8, harvester=CASE)
    assert np.all(nrom(7.8, CASE, treatment="expand").coeffs == ref.coeffs)
    assert np.all(nrom(7.8, CASE, treatment="reproject").coeffs == at.coeffs)
    assert np.all(nrom(7.8, CASE, treatment="expand", cubic_at="u_star").coeffs == at.coeffs)
    assert np.all(nrom(7.8, CASE, treatment="reproject", cubic_at="u_ref").coeffs == ref.coeffs)


def test_full_basis_reproduces_the_nfom():
    system = nrom(7.4, CASE, basis="full", treatment="reproject")
    full = nfom(7.4, harvester=CASE)
    x = np.random.default_rng(3).normal(size=(5, 15)) * 0.1
    z = system.project(x)
    # V W^T = I to rounding, amplified by the conditioning of the eigenvector basis
    # (cond(V) ~ 2.8e3: the transducer and Küssner eps3 eigenvectors are nearly parallel)
    tol = 4 * np.linalg.cond(system.basis) * np.finfo(float).eps * np.abs(x).max()
    assert tol < 1e-12
    assert system.reconstruct(z) == pytest.approx(x, abs=tol)
    assert system.reconstruct(system.rhs(z)) == pytest.approx(full.rhs(x), abs=tol)


def test_nrom_contract():
    system = nrom(7.5, CASE, basis="critical,second", u_ref=7.0, treatment="reproject")
    assert system.n == 4 and system.basis.shape == (15, 4) and system.projector.shape == (4, 15)
    for key, value in {"model": "nrom", "treatment": "reproject", "basis": "critical,second",
                       "u_ref": 7.0, "u_star": 7.5, "mounting": "plunge", "chi": 0.2, "r": 1.0}.items():
        assert getattr(system.case, key) == value
    # the operator is Eq. (areproj) at 7.5: its growth rate is the paper's (tab:linear)
    row = next(r for r in load()["tab:linear"]["rows"] if r["u_star"] == "7.50")
    assert Printed(row["reproject"]).agrees(np.linalg.eigvals(system.a).real.max())
    # z = W^T x is an oblique projection onto span V: a left inverse of x = V z that
    # annihilates what V z cannot reach (rounding: the entries of W^T reach 170)
    rng = np.random.default_rng(4)
    z, x = rng.normal(size=(5, 4)), rng.normal(size=(5, 15))
    assert np.abs(system.project(system.reconstruct(z)) - z).max() < 1e-13        # 3.6e-15
    assert np.abs(system.project(x - system.reconstruct(system.project(x)))).max() < 1e-11  # 3.3e-13
    # (the projected springs are checked by what they compute, against the matrix-free
    # Fréchet cubic, in test_matrix_free_cubic_equals_the_structured_projection)
    pitch = nrom(7.5, Harvester("pitch", 0.5, 10.0), basis="critical,electrical")
    assert pitch.n == 4 and pitch.case.mounting == "pitch"
    assert nrom(7.5, BASELINE, basis="critical,second").full_dim == 14


@pytest.mark.parametrize("kwargs", [
    {"treatment": "both"}, {"order": -1}, {"order": 2.5}, {"order": 9}, {"fd_step": 0.0},
    {"cubic_at": "here"}, {"u_ref": -7.0}, {"basis": "critical,pitch"}, {"harvester": "plunge"},
])
def test_bad_input_is_a_value_error(kwargs):
    with pytest.raises(ValueError):
        nrom(7.5, **kwargs)
    with pytest.raises(ValueError):
        nrom(-1.0)
