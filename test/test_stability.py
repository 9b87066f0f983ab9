"""The march inside Heun's stability region: the region itself, sub-steps where dt is
outside it (library, CLI, live march), the paper's cases unchanged at m = 1, statuses that
agree with the linear growth rate, and in-range parameter sequences that never diverge."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _cli import in_process
from harvester_sim.live.march import LiveMarch
from harvester_sim.live.parameters import BY_NAME, defaults
from harvester_sim.march import find_lco, find_lcos, integrate
from harvester_sim.march.block_march import LcoResult, _contradiction
from harvester_sim.march.stability import (
    SAFETY,
    StabilityError,
    StepGuard,
    _boundary,
    amplification,
    march_stable,
    region_steps,
    step_limits,
)
from harvester_sim.model import Harvester, nfom

STIFF = Harvester("plunge", 0.2, 1e-3)            # transducer pole -1/(U* r) = -137 at 7.3


_cli = in_process


# -- the region --------------------------------------------------------------------------
def test_region_steps_lie_on_the_boundary_of_heuns_region():
    rng = np.random.default_rng(0)
    angle = rng.uniform(0.5 * np.pi + 1e-4, np.pi, 200)
    lam = rng.uniform(0.01, 1000.0, 200) * np.exp(1j * angle)       # decaying modes
    h = region_steps(lam)
    assert np.allclose(np.abs(amplification(lam * h)), 1.0, rtol=0, atol=1e-12)
    assert np.all(np.abs(amplification(lam * h * 0.999)) < 1.0)
    assert np.all(np.abs(amplification(lam * h * 1.001)) > 1.0)
    assert region_steps([-137.0])[0] == pytest.approx(2 / 137.0, rel=1e-14)   # 2 / |lambda|
    assert step_limits([-137.0])[0] == pytest.approx(SAFETY * 2 / 137.0, rel=1e-14)


def _bisected_boundary(s: float) -> float:
    """The root of u^3/4 + s u^2 + 2 s^2 u + 2 s on (0, 3] by bisection to the last bit."""
    lo, hi = 0.0, 3.0
    while True:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            return mid
        if ((0.25 * mid + s) * mid + 2.0 * s * s) * mid + 2.0 * s < 0:
            lo = mid
        else:
            hi = mid


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.floats(-1.0, -1e-9))
def test_the_region_edge_is_the_cubics_root_to_rounding(s):
    # the closed form against a bisection run until the bracket cannot shrink
    u = float(_boundary(np.array([s]))[0])
    assert u == pytest.approx(_bisected_boundary(s), rel=2e-15, abs=0)
    z = u * complex(s, math.sqrt(1.0 - s * s))            # on the ray at cos(angle) = s
    assert abs(amplification(z)) == pytest.approx(1.0, rel=0, abs=1e-14)


def test_step_limits_for_oscillating_and_growing_modes():
    # a lightly damped oscillation: Heun's damping error |lambda|^4 h^3 / 8 is 5 % of
    # |Re lambda| at the limit, far inside the region
    lam = -0.002 + 12.0j
    h = step_limits([lam])[0]
    error = np.log(np.abs(amplification(lam * h))) / h - lam.real
    assert error == pytest.approx(0.05 * 0.002, rel=0.02)
    assert h < 0.4 * region_steps([lam])[0]
    # near neutral: an error of 1e-5 per unit tau is allowed (the paper's flap mode at
    # dtau = 0.05: 6e-6)
    assert step_limits([-1e-9 + 0.6j])[0] > 0.05
    # growing modes: |lambda| h <= 1; lambda = 0 sets no limit
    assert step_limits([0.02 + 0.01j])[0] == pytest.approx(1 / abs(0.02 + 0.01j))
    assert step_limits([0.0])[0] == np.inf


def test_every_paper_case_marches_at_dtau_0_05_without_sub_steps():
    """m = 1 at the paper's step for every case of tab:romfom (NFOM and both NROMs, from
    rest to the limit cycle) and the power-map grid: the paper's numbers are unchanged."""
    from harvester_sim.reduction import nrom
    from harvester_sim.studies.romfom import ROMFOM_SPEEDS
    plunge = Harvester("plunge", 0.2, 1.0)
    fom = [nfom(u, harvester=plunge) for u in ROMFOM_SPEEDS]
    fom += [nfom(7.0, harvester=Harvester(m, chi, 10 ** (k / 4)))
            for m in ("plunge", "pitch") for chi in (0.2, 0.5, 1.0) for k in range(-4, 9)]
    rom = [nrom(u, plunge, treatment=t) for u in ROMFOM_SPEEDS for t in ("reproject", "expand")]
    for cases in (fom, rom):
        results = find_lcos(cases)
        assert all(r.substeps == 1 for r in results)
        for system, res in zip(cases, results):
            amp = math.radians(res.alpha_deg) if res.alpha_deg else 0.0
            assert StepGuard(system, 0.05).substeps(amp) == 1


def test_strict_guard_refuses_with_the_reason():
    with pytest.raises(StabilityError, match="region.*eigenvalue -137.*sub-steps") as info:
        find_lco(nfom(7.3, harvester=STIFF), strict=True)
    assert "r = 0.001" in str(info.value) and "paper" in str(info.value)
    assert isinstance(info.value, ValueError)
    assert find_lco(nfom(7.0, harvester=Harvester("plunge", 0.2, 1.0)), strict=True,
                    max_blocks=3).status == "converged"


# -- offline: library and CLI ------------------------------------------------------------
@pytest.fixture(scope="module")
def stiff_fine():
    """r = 0.001 at U* = 7.3 with a step ten times inside the region (no sub-steps)."""
    res = find_lco(nfom(7.3, harvester=STIFF), dt=0.001, block_steps=1_000_000)
    assert res.status == "converged" and res.substeps == 1
    return res


def test_small_r_marches_to_the_fine_step_answer(stiff_fine, capsys):
    res = find_lco(nfom(7.3, harvester=STIFF))
    assert res.status == "converged" and res.substeps == 4 and res.warning is None
    assert res.growth_rate == pytest.approx(0.02516, abs=1e-5)     # past flutter: a cycle
    for key in ("alpha_deg", "xi", "v", "mean_power", "period"):
        assert getattr(res, key) == pytest.approx(getattr(stiff_fine, key), rel=5e-3), key
    code, out, _ = _cli(capsys, "lco", "--r", "0.001", "--u-star", "7.3", "--json")
    payload = json.loads(out)
    assert code == 0 and payload["status"] == "converged" and payload["substeps"] == 4
    assert payload["alpha_deg"] == pytest.approx(stiff_fine.alpha_deg, rel=5e-3)
    code, out, err = _cli(capsys, "lco", "--r", "0.001", "--u-star", "7.3", "--strict-paper")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "outside Heun's stability region" in err and "4 sub-steps" in err


def test_a_coarse_step_past_flutter_is_a_cycle_not_decayed(capsys):
    paper = find_lco(nfom(7.0, harvester=Harvester("plunge", 0.2, 1.0)))
    # the library takes any step: dt = 5 is sub-stepped, not marched to a false decay
    coarse = find_lco(nfom(7.0, harvester=Harvester("plunge", 0.2, 1.0)), dt=5.0,
                      block_steps=400)
    assert coarse.growth_rate > 0 and coarse.status == "converged" and coarse.substeps > 1
    # a stable step is not an accurate one: Heun's O(h^2) error at h = 5/17 is 0.1 %
    assert coarse.alpha_deg == pytest.approx(paper.alpha_deg, rel=5e-3)
    # the CLI takes the node's range of dt ([0.001, 0.5]); its top is sub-stepped too
    code, out, _ = _cli(capsys, "lco", "--u-star", "7", "--dt", "0.5", "--block-steps", "2000",
                        "--json")
    payload = json.loads(out)
    assert code == 0 and payload["growth_rate"] > 0
    assert payload["status"] == "converged" and payload["substeps"] > 1
    assert payload["alpha_deg"] == pytest.approx(paper.alpha_deg, rel=5e-3)


def test_statuses_agree_with_the_growth_rate_or_say_why():
    low = find_lco(nfom(7.0, harvester=Harvester("plunge", 0.2, 1.0)), floor=1.0)
    assert low.status == "decayed" and low.growth_rate > 0
    assert "grows" in low.warning
    cycle = LcoResult("converged", -0.01, 3, alpha_deg=2.0)
    assert "subcritical" in _contradiction(cycle)
    assert _contradiction(LcoResult("decayed", -0.01, 2)) is None
    assert _contradiction(LcoResult("converged", 0.02, 3, alpha_deg=3.0)) is None


def test_a_model_that_grows_without_bound_is_diverged_not_decayed():
    """The NROM built at U*_ref = 7, marched at U* = 3: its own linear part grows
    (+0.073) and its cubic does not hold it (an independent DOP853 march at rtol 1e-10
    leaves |x| <= 100 at tau = 64.12); with every step inside the region that is the
    model's answer, reported as such."""
    from harvester_sim.reduction import nrom
    res = find_lco(nrom(3.0, Harvester("plunge", 0.2, 1.0)))
    assert res.status == "diverged" and "model's own" in res.warning
    live = LiveMarch({**defaults(), "model": "nrom", "u_star": 3.0, "divergence_bound": 100.0})
    live.advance(2000)
    assert live.fault and "model's own" in live.fault and "+0.0729" in live.fault
    assert live.tau == pytest.approx(64.1, abs=0.2)
    # marching ahead in the node's pieces: the same fault, shown with its own step
    ahead = LiveMarch({**live.config})
    while ahead.fault is None:
        ahead.advance(28, ahead=280)
    assert (ahead.fault, ahead.steps, ahead.substeps) == (live.fault, live.steps, live.substeps)


# -- live --------------------------------------------------------------------------------
def test_live_small_r_settles_on_the_fine_step_answer(stiff_fine):
    live = LiveMarch({**defaults(), "u_star": 7.3, "r": 1e-3})
    live.advance(80000)                                          # 4000 tau
    assert live.fault is None and live.substeps["nfom"] == 4
    est = live.lco("nfom")
    assert est["status"] == "settled"
    for key in ("alpha_deg", "xi", "v", "mean_power", "period"):
        assert est[key] == pytest.approx(getattr(stiff_fine, key), rel=5e-3), key


@pytest.fixture(scope="module")
def jump_20_to_1():
    """The default case 3000 tau into the U* = 20 cycle (alpha 115 deg), then U* = 1, and
    the same jump marched at a step 100 times finer (dtau = 0.0005, no sub-steps): both
    land, after a chaotic transient, on a large cycle at U* = 1 (alpha 31 deg, period
    0.97 tau) beside the stable rest state."""
    live = LiveMarch({**defaults(), "u_star": 20.0})
    live.advance(60000)
    assert live.fault is None
    x = live.states["nfom"].copy()
    live.apply(*live.candidate({"u_star": 1.0}))
    for _ in range(20):                                          # 10000 tau, tick by tick
        for _ in range(10):
            live.advance(1000)
        live.lco("nfom")                                         # as the node asks
    slow = nfom(1.0, harvester=Harvester("plunge", 0.2, 1.0))
    _, fine = integrate(slow, x, 20_000_000, 0.0005, record_every=10)
    t = 0.005 * np.arange(1, fine.shape[0] + 1)
    from harvester_sim.march.measure import measure_cycle
    keep = t > t[-1] - 200.0
    reference = measure_cycle(t[keep], fine[keep], chi=0.2, r=1.0, mounting="plunge")
    return live, x, reference


def test_jump_from_20_to_1_marches_to_the_fine_step_answer(jump_20_to_1):
    live, _, reference = jump_20_to_1
    assert live.fault is None and live.substeps["nfom"] > 10     # a stiff, fast cycle
    est = live.lco("nfom")
    assert est["status"] == "settled"
    assert reference["alpha_deg"] == pytest.approx(30.9, abs=0.1)
    for key in ("alpha_deg", "xi", "v", "mean_power", "period"):
        assert est[key] == pytest.approx(reference[key], rel=5e-3), key


def test_offline_jump_from_20_to_1_marches_to_the_fine_step_answer(jump_20_to_1):
    _, x, reference = jump_20_to_1
    slow = nfom(1.0, harvester=Harvester("plunge", 0.2, 1.0))
    res = find_lco(slow, x0=x)
    assert res.status == "converged" and res.substeps > 10
    assert "subcritical" in res.warning                          # A(1) is stable
    for key in ("alpha_deg", "xi", "v", "mean_power", "period"):
        assert getattr(res, key) == pytest.approx(reference[key], rel=5e-3), key
    with pytest.raises(StabilityError, match="damping.*not sub-stepped"):
        march_stable(slow, x, 100, 0.05, StepGuard(slow, 0.05, strict=True))


# -- any in-range sequence ------------------------------------------------------------------
def _range(name):
    spec = BY_NAME[name]
    return spec.low, spec.high


def _log_range(name):
    lo, hi = _range(name)
    return st.one_of(st.sampled_from([lo, hi]),
                     st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0 ** e))


def _linear(name):
    lo, hi = _range(name)
    return st.one_of(st.sampled_from([lo, hi]), st.floats(lo, hi))


CHANGES = st.one_of(
    st.fixed_dictionaries({"u_star": _linear("u_star")}),
    st.fixed_dictionaries({"r": _log_range("r")}),
    st.fixed_dictionaries({"chi": _linear("chi")}),
    st.fixed_dictionaries({"mounting": st.sampled_from(BY_NAME["mounting"].choices)}),
    st.fixed_dictionaries({"dt": _log_range("dt")}),
    st.fixed_dictionaries({"omega_alpha": _log_range("omega_alpha")}),
    st.fixed_dictionaries({"u_star": _linear("u_star"), "r": _log_range("r"),
                           "chi": _linear("chi")}),
)
SEQUENCES = st.lists(st.tuples(CHANGES, st.integers(1, 3000)), min_size=2, max_size=6)


def _check_estimate(live, name):
    est = live.lco(name)
    if est is None:
        return
    assert not (est["settled"] and est["period_two"])
    assert est["settled"] == (est["status"] == "settled")
    if est["status"] == "decayed":              # at rest only where rest is stable
        assert live.flutter_margin(name) < 0
    if est["status"] == "settled":
        assert est["alpha_deg"] > 0 and math.isfinite(est["alpha_deg"])


@settings(max_examples=400, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(CHANGES, SEQUENCES)
def test_no_in_range_sequence_diverges_or_contradicts_itself(start, sequence):
    """At the default divergence_bound (valid states stay below it: after U* = 20, mounting
    flap, r = 1000 an aerodynamic lag state reaches 344)."""
    live = LiveMarch({**defaults(), **start})
    for changes, steps in sequence:
        live.apply(*live.candidate(changes))
        chunk = live.advance(steps)
        assert live.fault is None, (start, sequence, live.fault)
        assert len(chunk) == steps and np.all(np.isfinite(chunk.full["nfom"]))
        _check_estimate(live, "nfom")


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.sampled_from(["reproject", "expand"]), st.floats(1.0, 20.0), SEQUENCES)
def test_with_the_nrom_only_the_models_own_growth_stops_the_march(treatment, u_ref, sequence):
    """model both: the NFOM never faults; the NROM (valid near U*_ref) may grow without
    bound far from it, which is its own answer: reported so, and a march from the last
    state at a step ten times finer leaves the bound as well."""
    config = {**defaults(), "model": "both", "treatment": treatment, "u_ref": u_ref,
              "divergence_bound": BY_NAME["divergence_bound"].high}
    try:
        live = LiveMarch(config)
    except ValueError:
        return                                  # no such basis at this U*_ref: refused
    for changes, steps in sequence:
        try:
            live.apply(*live.candidate(changes))
        except ValueError:
            continue                            # refused with a reason (no basis there)
        live.advance(steps)
        if live.fault:
            assert live.fault.startswith("nrom") and "model's own" in live.fault, live.fault
            system, z = live.systems["nrom"], live.states["nrom"]
            m = max(live.substeps["nrom"], 1)
            dt = live.config["dt"] / (10 * m)
            _, fine = integrate(system, z, 10 * m * 20, dt)
            full = system.reconstruct(fine)
            assert not np.all(np.abs(full) <= live.config["divergence_bound"])
            return
        _check_estimate(live, "nfom")
        _check_estimate(live, "nrom")
