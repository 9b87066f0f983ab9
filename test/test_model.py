"""The fifteen-state NFOM: matrices, limits, spectrum of tab:modes."""
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from harvester_sim.linear import labelled_spectrum
from harvester_sim.model import BASELINE, Harvester, Section, jacobian, matrices, nfom
from harvester_sim.model.theodorsen import theodorsen_constants
from harvester_sim.paper_values import Printed, load


def match(a, b):
    """Largest distance between two spectra after optimal pairing."""
    cost = np.abs(np.subtract.outer(a, b))
    i, j = linear_sum_assignment(cost)
    return cost[i, j].max()


def test_theodorsen_constants_match_model_md():
    # doc/model.md section 1 tabulates them for c = 0.5, a = -0.5
    expected = dict(T1=-0.1259202772, T3=-0.0532025647, T4=-0.6141848493, T5=-0.9397230291,
                    T7=0.0132503263, T8=0.0905860737, T9=0.2617993878, T10=1.9132229550,
                    T11=1.2990381057, T12=0.0706684071, T13=0.0563349755)
    got = theodorsen_constants(0.5, -0.5)._asdict()
    for name, value in expected.items():
        assert got[name] == pytest.approx(value, abs=1e-10), name


def test_reference_matrices_at_u7():
    m = matrices(7.0, harvester=BASELINE)
    np.testing.assert_allclose(m.M, [[1.01, 0.255, 0.0129008167], [1.02, 1.015, 0.0764617984],
                                     [2.0618840417, 3.0551430509, 1.0086154875]], atol=1e-10)
    np.testing.assert_allclose(m.C, [[0.01, 0.02, 0.0040224945], [0, 0.04, 0.0133333333],
                                     [0.0179759755, 0.1281217397, 0.0683173604]], atol=1e-10)
    np.testing.assert_allclose(m.K, [[0.0029764765, 0.01216015, 0.0065365852],
                                     [0, 0.0204081633, 0.0165398669],
                                     [0.0038830803, 0.0218590558, 0.2998620505]], atol=1e-10)
    np.testing.assert_allclose(m.W[0, :6], [1.43318175e-4, 1.407e-3, -6.831825e-6, -6.03e-4,
                                            9.0028548e-5, 1.0994163e-3], rtol=1e-7)
    assert np.all(m.W[1] == 0.0)  # a = -1/2: the circulatory lift has no moment
    # Küssner columns: (2/mu) psi_n eps_n on the plunge row, no gust load on the flap row
    np.testing.assert_allclose(m.W[0, 6:], [0.02 * 0.5792 * 0.1393, 0.02 * 0.4208 * 1.802], rtol=1e-13)
    assert np.all(m.W[2, 6:] == 0.0)


def test_unnormalised_mass_matrix_is_symmetric():
    s = Section()
    m = matrices(7.0, s).M
    assert s.mu * s.r_alpha ** 2 * m[1, 2] == pytest.approx(s.mu * s.r_delta ** 2 * m[2, 1], rel=1e-13)


def test_tab_modes_all_fifteen_eigenvalues_and_labels():
    paper = load()["tab:modes"]
    modes = labelled_spectrum(jacobian(7.0, harvester=Harvester("plunge", 0.2, 1.0)))
    assert len(modes) == 15
    remaining = list(modes)
    for row in paper["rows"]:
        re, im = Printed(row["re"]), Printed(row["im"]) if row.get("im") else None
        for _ in range(row.get("multiplicity", 1) * (2 if im else 1)):
            hit = next(m for m in remaining if re.agrees(m.eigenvalue.real)
                       and (im.agrees(abs(m.eigenvalue.imag)) if im else m.eigenvalue.imag == 0))
            assert hit.type == row["type"], (row, hit.type)
            remaining.remove(hit)
    assert remaining == []


def test_baseline_is_the_fourteen_state_system():
    u, x = 7.3, np.random.default_rng(0).normal(size=(5, 15)) * 0.05
    a14, a15 = jacobian(u, harvester=BASELINE), jacobian(u, harvester=Harvester("pitch", 0.0, 1.0))
    assert a14.shape == (14, 14)
    assert np.array_equal(a15[:14, :14], a14) and np.all(a15[:14, 14] == 0.0)
    f14, f15 = nfom(u, harvester=BASELINE).rhs(x[:, :14]), nfom(u, harvester=Harvester("pitch", 0.0)).rhs(x)
    assert np.array_equal(f15[:, :14], f14)


@pytest.mark.parametrize("mounting", ["plunge", "pitch", "flap"])
def test_chi_zero_adds_the_circuit_pole_only(mounting):
    worst = 0.0
    for u in np.linspace(5.0, 10.0, 11):
        base = np.linalg.eigvals(jacobian(u, harvester=BASELINE))
        for r in (0.1, 1.0, 10.0):
            lam = np.linalg.eigvals(jacobian(u, harvester=Harvester(mounting, 0.0, r)))
            worst = max(worst, match(lam, np.append(base, -1.0 / (u * r))))
    assert worst < 1e-12


def test_residual_is_batched_and_jacobian_is_analytic():
    sys_ = nfom(7.0)
    x = np.random.default_rng(1).normal(size=(4, 15)) * 0.05
    batch = sys_.rhs(x)
    np.testing.assert_allclose(batch[2], sys_.rhs(x[2]), rtol=1e-14, atol=1e-17)
    h, j = 1e-6, sys_.jacobian(x[0])
    fd = np.column_stack([(sys_.rhs(x[0] + h * e) - sys_.rhs(x[0] - h * e)) / (2 * h) for e in np.eye(15)])
    np.testing.assert_allclose(j, fd, atol=1e-8)
    np.testing.assert_array_equal(sys_.jacobian(np.zeros(15)), jacobian(7.0))


def test_cubic_pitch_spring_enters_through_the_pitch_row():
    # f = [0; -M^-1 f_nl(q); 0], f_nl = (1/U*)^2 beta_alpha alpha^3 on the pitch row
    u, alpha = 6.8, 0.03
    x = np.zeros(15)
    x[1] = alpha
    f = nfom(u).nonlinear(x)
    f_nl = np.array([0.0, 100.0 * alpha ** 3 / u ** 2, 0.0])
    np.testing.assert_allclose(f[3:6], -np.linalg.solve(matrices(u).M, f_nl), rtol=1e-13)
    assert np.all(f[:3] == 0) and np.all(f[6:] == 0)


@pytest.mark.parametrize("bad, match_", [
    (dict(u_star=0.0), "u_star"), (dict(u_star=-1.0), "u_star"), (dict(u_star=float("nan")), "u_star"),
    (dict(harvester=dict(r=0.0)), "r must"), (dict(harvester=dict(chi=-0.1)), "chi"),
    (dict(harvester=dict(mounting="wing")), "mounting"), (dict(harvester=dict(r=float("inf"))), "r must"),
])
def test_bad_input_raises_value_error(bad, match_):
    with pytest.raises(ValueError, match=match_):
        h = Harvester(**bad.get("harvester", {}))
        jacobian(bad.get("u_star", 7.0), harvester=h)
