"""Limit cycles by shooting, continuation, Floquet multipliers and bifurcations.

Every number is checked against an independent source: the paper's tables (through
harvester_sim.paper_values), an analytic limit (Rayleigh oscillator, normal form), or
the paper's own integrator (harvester_sim.march: Heun, no shooting code) on long marches.
"""
import json

import numpy as np
import pytest

from harvester_sim.march import find_lco, integrate, measure_cycle
from harvester_sim.march.block_march import LCO_KEYS
from harvester_sim.model import Harvester, PolynomialSystem, nfom
from harvester_sim.orbits import (
    branch_from_hopf,
    crosscheck,
    hopf_point,
    lco_shooting,
    orbit_on,
    solve,
)
from harvester_sim.orbits.marches import alternation_decay, march_attractors
from harvester_sim.paper_values import load, printed

PLUNGE = Harvester("plunge", 0.2, 1.0)
# the power-map grid r = 10^(k/4) (doc/model.md section 5): the paper's "5.623" is 10^(3/4)
PITCH_CELL = Harvester("pitch", 0.2, 10 ** 0.75)


def nfom_family(harvester=PLUNGE):
    return lambda u: nfom(u, harvester=harvester)


def aexp_family():
    from harvester_sim.reduction import nrom
    return lambda u: nrom(u, PLUNGE, basis="critical,second", u_ref=7.0, treatment="expand")


# --- analytic limit --------------------------------------------------------------------

def rayleigh(u, gamma=2.0):
    """x'' + x = mu x' - gamma x'^3, mu = u - 1: Hopf at u = 1, cycle x ~ A cos t with
    A^2 = 4 mu / (3 gamma) to leading order (averaging)."""
    return PolynomialSystem(a=[[0.0, 1.0], [-1.0, u - 1.0]], g=[[0.0], [1.0]], p=[[0.0, 1.0]],
                            coeffs=[[-gamma, 0.0]])


def test_rayleigh_oscillator_normal_form_and_shooting_match_averaging():
    hopf = hopf_point(rayleigh, 0.5, 2.0, 0.01)
    assert hopf.u_star == pytest.approx(1.0, abs=1e-9)
    assert hopf.omega == pytest.approx(1.0, abs=1e-9)
    assert hopf.type == "supercritical"
    mu = 1e-3
    a2 = 4 * mu / (3 * 2.0)
    # normal form amplitude of x = 2 |q_x| |z|
    assert 4 * abs(hopf.q[0]) ** 2 * hopf.amplitude_squared(1 + mu) == pytest.approx(a2, rel=1e-6)
    x0, period = hopf.guess(1 + mu)
    orbit = solve(rayleigh(1 + mu), x0, period)
    _, xs = orbit.trajectory()
    assert np.abs(xs[:, 0]).max() ** 2 == pytest.approx(a2, rel=2e-3)
    assert orbit.period == pytest.approx(2 * np.pi, rel=1e-5)
    assert orbit.symmetric and orbit.stable
    # averaged amplitude equation A' = (mu/2) A - (3 gamma/8) A^3: multiplier exp(-mu T),
    # i.e. exp(-2 sigma T) with sigma = mu/2 the linear growth rate
    assert orbit.leading.real == pytest.approx(np.exp(-mu * orbit.period), rel=1e-4)


def test_subcritical_hopf_fold_located_where_averaging_puts_it():
    """x'' + x = mu x' + gamma x'^3 - delta x'^5: subcritical Hopf at mu = 0, unstable
    small cycles folding at mu_f = -9 gamma^2 / (40 delta) into stable large ones
    (averaging: mu + (3/4) gamma A^2 - (5/8) delta A^4 = 0)."""
    gamma, delta = 0.2, 1.0
    family = lambda u: PolynomialSystem(a=[[0.0, 1.0], [-1.0, u - 1.0]], g=[[0.0], [1.0]],
                                        p=[[0.0, 1.0]], coeffs=[[gamma, -delta]])
    hopf, branches, _ = branch_from_hopf(family, 1.02, u_min=0.5, u_max=2.0, max_dp=0.002)
    assert hopf.type == "subcritical" and hopf.lyapunov > 0
    (branch,) = branches
    (fold,) = branch.bifurcations
    assert fold.type == "fold"
    mu_f = -9 * gamma ** 2 / (40 * delta)
    assert fold.parameter - 1.0 == pytest.approx(mu_f, rel=2e-3)
    assert branch.points[-1][0] == pytest.approx(1.02, abs=1e-12)
    amp = lambda o: np.abs(o.trajectory()[1][:, 0]).max()
    a_fold = amp(fold.orbit)     # (mu is flat in A at a fold: A is not checked there)
    for _, orbit in branch.points:
        if abs(amp(orbit) - a_fold) > 0.02:
            assert orbit.stable == (amp(orbit) > a_fold)


def test_continuation_in_r_at_fixed_u_star_matches_direct_shooting():
    from harvester_sim.orbits import Continuation, find_orbit
    build = lambda r: nfom(7.0, harvester=Harvester("pitch", 0.2, r))
    start, status = find_orbit(build(1.0))
    assert status == "converged" and start.stable
    cont = Continuation(build, name="r", max_dp=0.05)
    branch = cont.run(start, 1.0, 0.6)
    r_end, orbit = branch.points[-1]
    assert r_end == pytest.approx(0.6, abs=1e-12) and len(branch.points) >= 8
    direct = lco_shooting(build(0.6))
    assert direct["alpha_deg"] == pytest.approx(orbit.measure()["alpha_deg"], rel=1e-8)


def test_bad_input_is_a_value_error():
    s = nfom(7.0, harvester=PLUNGE)
    with pytest.raises(ValueError):
        solve(s, np.zeros(15), 74.0)
    with pytest.raises(ValueError):
        solve(s, np.ones(3), 74.0)
    with pytest.raises(ValueError):
        solve(s, np.ones(15) * 1e-2, -1.0)
    with pytest.raises(ValueError):
        lco_shooting("not a system")


# --- NFOM, plunge, chi = 0.2, r = 1 ------------------------------------------------------

@pytest.fixture(scope="module")
def nfom_branch():
    build = nfom_family()
    hopf, branches, _ = branch_from_hopf(build, 8.5)
    return build, hopf, branches


def test_nfom_hopf_point_is_supercritical_at_the_printed_boundary(nfom_branch):
    _, hopf, _ = nfom_branch
    assert printed("text", "hopf_fom").agrees(hopf.u_star)
    assert hopf.type == "supercritical" and hopf.lyapunov < 0


def test_nfom_branch_is_stable_from_the_hopf_point_to_8_5(nfom_branch):
    _, hopf, branches = nfom_branch
    assert len(branches) == 1 and not branches[0].bifurcations
    points = branches[0].points
    assert points[0][0] - hopf.u_star < 0.01 and points[-1][0] == pytest.approx(8.5, abs=1e-12)
    assert len(points) >= 30
    for u, orbit in points:
        assert orbit.stable and orbit.symmetric, u
        assert abs(orbit.leading) < 0.99
    amps = [o.measure()["alpha_deg"] for _, o in points]
    assert np.all(np.diff(amps) > 0)


def test_nfom_shooting_amplitudes_round_to_tab_romfom(nfom_branch):
    build, _, branches = nfom_branch
    rows = [r for r in load()["tab:romfom"]["rows"] if r.get("alpha_nfom_deg")]
    assert len(rows) == 8
    for row in rows:
        u = float(row["u_star"])
        alpha = orbit_on(branches[0], build, u).measure()["alpha_deg"]
        assert printed("tab:romfom", "rows", load()["tab:romfom"]["rows"].index(row),
                       "alpha_nfom_deg").agrees(alpha), (u, alpha)


def test_nfom_amplitude_squared_slope_matches_the_normal_form(nfom_branch):
    build, hopf, _ = nfom_branch
    predicted = 4 * abs(hopf.q[1]) ** 2 * (-hopf.dlambda.real / hopf.c1.real)
    dev = []
    for du in (1e-3, 2e-3):
        x0, period = hopf.guess(hopf.u_star + du)
        orbit = solve(build(hopf.u_star + du), x0, period)
        slope = np.radians(orbit.measure()["alpha_deg"]) ** 2 / du
        dev.append(slope / predicted - 1)
    assert abs(dev[0]) < 1e-3
    assert dev[1] / dev[0] == pytest.approx(2.0, rel=0.1)     # O(du) correction, as expected


@pytest.mark.parametrize("u", [7.0, 8.0])
def test_march_differs_from_shooting_by_its_own_dtau_squared_error(nfom_branch, u):
    build, _, branches = nfom_branch
    orbit = orbit_on(branches[0], build, u)
    exact = orbit.measure()
    # shooting's own error: RK4 at half the step changes nothing at this level
    finer = solve(build(u), orbit.x0, orbit.period, mode="half", step=0.01).measure()
    errors = {}
    for dt in (0.05, 0.025):
        n, window = int(round(2000 / dt)), int(round(1000 / dt))
        _, xs = integrate(build(u), orbit.x0, n, dt)
        t = dt * np.arange(1, n + 1)
        m = measure_cycle(t[-window:], xs[-window:], chi=0.2, r=1.0, mounting="plunge")
        errors[dt] = {k: (m[k] - exact[k]) / exact[k] for k in ("alpha_deg", "v", "period")}
    for key in ("alpha_deg", "v", "period"):
        e1, e2 = errors[0.05][key], errors[0.025][key]
        assert 1e-8 < abs(e1) < 1e-4, key
        assert e1 / e2 == pytest.approx(4.0, rel=0.1), key
        assert abs(finer[key] - exact[key]) < 1e-3 * abs(e1) * abs(exact[key]), key


def test_lco_shooting_contract_keys_and_values(nfom_branch):
    build, _, branches = nfom_branch
    out = lco_shooting(build(7.0))
    json.dumps(out)
    assert set(LCO_KEYS) <= set(out) and {"multipliers", "stable"} <= set(out)
    assert out["status"] == "converged" and out["stable"] is True
    ref = orbit_on(branches[0], build, 7.0).measure()
    assert out["alpha_deg"] == pytest.approx(ref["alpha_deg"], rel=1e-8)
    assert abs(complex(*out["multipliers"][0]) - 1) < 1e-6          # the trivial multiplier
    assert lco_shooting(build(6.2))["status"] == "decayed"


def test_converged_orbit_is_checked_against_multiples_of_its_period(nfom_branch):
    build, _, branches = nfom_branch
    orbit = orbit_on(branches[0], build, 7.0)
    twice = solve(build(7.0), orbit.x0, 2 * orbit.period, mode="full")
    assert twice.period == pytest.approx(orbit.period, rel=1e-9)


# --- Eq. (aexp) NROM, basis critical + second at 7.0 ---------------------------------------

@pytest.fixture(scope="module")
def aexp_branches():
    build = aexp_family()
    hopf, branches, _ = branch_from_hopf(build, 8.045, max_depth=3)
    return build, hopf, branches


def _bifurcations(branches):
    return [(b.type, b.parameter, b) for br in branches for b in br.bifurcations]


def test_aexp_spurious_cycle_at_6_30_is_stable_on_its_own_hopf_branch(aexp_branches):
    build, hopf, branches = aexp_branches
    assert printed("text", "hopf_expand").agrees(hopf.u_star)
    assert hopf.type == "supercritical"
    u = float(printed("text", "expand_spurious_lco_u_star"))
    assert hopf.u_star < u < float(printed("text", "hopf_fom"))
    on_branch = [(p, o) for p, o in branches[0].points if hopf.u_star < p <= u]
    assert on_branch and all(o.stable for _, o in on_branch)
    orbit = orbit_on(branches[0], build, u)
    assert orbit.stable and orbit.symmetric
    march = find_lco(build(u))
    assert march.status == "converged"
    assert march.alpha_deg == pytest.approx(orbit.measure()["alpha_deg"], rel=1e-3)


def test_aexp_bifurcations_between_7_5_and_8_1_are_located_to_1e_3(aexp_branches):
    build, _, branches = aexp_branches
    found = _bifurcations(branches)
    kinds = [(k, round(p, 3)) for k, p, _ in found]
    assert kinds[:4] == [("symmetry-breaking", 7.8), ("period-doubling", 8.002),
                         ("period-doubling", 8.035), ("period-doubling", 8.042)], kinds
    assert all(k != "fold" for k, _ in kinds)
    # the symmetric branch has no other bifurcation and is unstable beyond the pitchfork
    assert [b.type for b in branches[0].bifurcations] == ["symmetry-breaking"]
    sb = branches[0].bifurcations[0].parameter
    assert all(o.stable == (p < sb) for p, o in branches[0].points if abs(p - sb) > 1e-4)
    # each location brackets the crossing to 1e-3: fresh solves on either side
    for kind, p, bif in found[:3]:
        branch = branches[bif.branch]
        below, above = orbit_on(branch, build, p - 1e-3), orbit_on(branch, build, p + 1e-3)
        mu = (lambda o: np.min(o.half_multipliers.real)) if kind == "symmetry-breaking" else \
             (lambda o: np.min(o.nontrivial.real))
        assert mu(below) > -1.0 > mu(above), (kind, p)


def test_aexp_marches_confirm_each_bifurcation_on_either_side(aexp_branches):
    build, _, branches = aexp_branches
    cases = [(7.78, 0, 1), (7.82, 1, 1), (7.99, 1, 1), (8.015, 2, 2), (8.03, 2, 2),
             (8.039, 3, 4)]
    marched = march_attractors([build(u) for u, _, _ in cases], settle=40000, window=3000)
    for (u, b, multiple), m in zip(cases, marched):
        assert m["period_multiple"] == multiple, (u, m["period_multiple"])
        orbit = orbit_on(branches[b], build, u)
        assert orbit.stable
        _, xs = orbit.trajectory()
        alpha = np.degrees(orbit.system.reconstruct(xs)[:, 1])
        symmetric = abs(m["alpha_max_deg"] + m["alpha_min_deg"]) < 1e-3 * m["alpha_max_deg"]
        assert symmetric == orbit.symmetric == (u < 7.8), u
        # the marched extremes are the orbit's (or its mirror image's), to Heun's error
        ext = sorted([abs(alpha.max()), abs(alpha.min())])
        assert sorted([abs(m["alpha_max_deg"]), abs(m["alpha_min_deg"])]) == \
            pytest.approx(ext, abs=2e-3), u


def test_aexp_attractor_at_8_00_is_a_period_one_asymmetric_cycle(aexp_branches):
    build, _, branches = aexp_branches
    u = float(printed("text", "expand_period_two_u_star"))
    orbit = orbit_on(branches[1], build, u)
    assert orbit.stable and not orbit.symmetric
    assert printed("text", "expand_period_u800").agrees(orbit.period)
    lead = orbit.leading
    assert abs(lead.imag) < 1e-12 and -1.0 < lead.real < -0.95         # a slow flip transient
    # the paper's block march reads it as period two ...
    march = find_lco(build(u))
    assert march.status == "period-two"
    check = crosscheck(build(u), march)
    assert check["attractor"] == "asymmetric limit cycle" and check["decay_time"] > 2000
    # ... but a long march shows the alternation decaying at the orbit's rate onto it
    (late,) = march_attractors([build(u)], settle=30000, window=3000)
    assert late["period_multiple"] == 1
    (early,) = march_attractors([build(u)], settle=0, window=16000)
    t, peaks = np.array(early["peak_times"]), np.array(early["peaks_deg"])
    keep = t > 6000
    assert alternation_decay(t[keep], peaks[keep]) == pytest.approx(orbit.decay_time, rel=0.15)


# --- the pitch-mounted cell the paper leaves unconverged ----------------------------------

def test_pitch_cell_has_a_stable_cycle_and_the_march_is_slow_because_mu_is_near_1():
    build = nfom_family(PITCH_CELL)
    assert printed("text", "power_map_unconverged_cell_r").agrees(PITCH_CELL.r)
    u = float(printed("text", "power_map_u_star"))
    system = build(u)
    growth = np.linalg.eigvals(system.a).real.max()
    assert printed("text", "power_map_unconverged_cell_growth_rate").agrees(growth)
    out = lco_shooting(system, build=build)
    assert out["status"] == "converged" and out["stable"]
    # normal form: the amplitude transient decays at twice the growth rate
    assert out["decay_time"] == pytest.approx(1 / (2 * growth), rel=0.02)
    march = find_lco(system)
    assert march.status == "unconverged" and march.blocks == 40
    check = crosscheck(system, march, build=build)
    assert check["attractor"] == "symmetric limit cycle" and check["decay_blocks"] > 5
    longer = find_lco(system, max_blocks=80)
    assert longer.status == "converged"
    # the decay time predicts when the 0.1 % block test passes
    assert abs(longer.blocks - (40 + check["more_blocks_needed"])) <= 4
    assert longer.alpha_deg == pytest.approx(out["alpha_deg"], rel=1e-2)


# --- command line --------------------------------------------------------------------------

def test_branch_lco_command_json_and_plot(tmp_path, capsys):
    from harvester_sim.cli.main import main
    png = tmp_path / "branch.png"
    assert main(["branch-lco", "--mounting", "plunge", "--chi", "0.2", "--r", "1", "--to",
                 "6.6", "--plot", str(png), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["hopf"]) >= {"u_star", "lyapunov", "type"}
    assert out["hopf"]["type"] == "supercritical"
    keys = {"u_star", "alpha_deg", "alpha_min_deg", "xi", "delta_deg", "v", "period",
            "mean_power", "stable", "symmetric", "multipliers"}
    assert out["points"] and all(keys <= set(p) for p in out["points"])
    assert out["points"][-1]["u_star"] == pytest.approx(6.6)
    assert out["bifurcations"] == []
    assert png.stat().st_size > 0
    assert main(["branch-lco", "--to", "6.0", "--json"]) == 2
    assert "below the Hopf point" in capsys.readouterr().err
