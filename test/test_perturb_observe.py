"""The tracker's logic without ROS: the perturb-and-observe search on unimodal curves
(property tests over random curves, ranges, starts and step rules, with and without
bounded noise), the settle criterion on random streams of estimates, and the closed loop
on the live march (harvester_sim.live.march) against the offline optimum load."""
from __future__ import annotations

import math

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from harvester_sim.control.perturb_observe import Estimate, PerturbObserve, Tracker, same_r

reals = st.floats(allow_nan=False, allow_infinity=False)


@st.composite
def searches(draw):
    """(search, curve, x*): a PerturbObserve in a random range from a random start, and a
    unimodal curve in x = ln r, asymmetric, with its maximum x* (maybe outside the range)."""
    x_low = draw(st.floats(-7.0, 2.0))
    x_high = x_low + draw(st.floats(0.05, 14.0))
    x0 = draw(st.floats(x_low, x_high))
    x_peak = draw(st.floats(x_low - 1.0, x_high + 1.0))
    step = draw(st.floats(0.01, 2.0))
    min_step = draw(st.floats(1e-3, 1.0).filter(lambda m: m <= step))
    shrink = draw(st.floats(0.1, 0.9))
    left, right, power = draw(st.floats(0.1, 10.0)), draw(st.floats(0.1, 10.0)), draw(
        st.floats(0.5, 3.0))

    def curve(x):
        return 1.0 - (left if x < x_peak else right) * abs(x - x_peak) ** power
    search = PerturbObserve(math.exp(x0), math.exp(x_low), math.exp(x_high), step=step,
                            min_step=min_step, shrink=shrink)
    assume(search.low <= math.exp(x0) <= search.high)
    return search, curve, min(max(x_peak, search.x_low), search.x_high)


def run(search, curve, noise=lambda: 0.0, limit=100000):
    """Observe until converged; the (x, true power) of every probe."""
    probes = []
    while not search.converged:
        r = search.r
        assert search.low <= r <= search.high                 # never outside the range
        x = math.log(r)
        probes.append((x, curve(x)))
        search.observe(curve(x) + noise())
        assert len(probes) < limit
    return probes


def evaluation_bound(search, x0, x_star):
    """Probes to walk to the optimum with the first step, plus the bisection of a bracket
    of a few steps down to min_step, on each side."""
    return (abs(x0 - x_star) / search.initial_step
            + 8 * math.log2(8 * search.initial_step / search.min_step) + 8)


@settings(max_examples=300, deadline=None)
@given(searches())
def test_converges_near_the_optimum_within_the_range(case):
    search, curve, x_star = case
    x0 = search.best_x
    probes = run(search, curve)
    # the optimum (clipped to the range) lies within two min_steps of where it holds
    assert abs(search.best_x - x_star) < 2 * search.min_step * (1 + 1e-9) + 1e-12
    assert search.r == search.best_r and len(probes) <= evaluation_bound(search, x0, x_star)
    # what it holds is the best it measured
    assert search.best_power == max(p for _, p in probes)
    assert search.min_step <= search.step <= search.initial_step


@settings(max_examples=300, deadline=None)
@given(searches(), st.floats(1e-6, 0.05), st.randoms(use_true_random=False))
def test_bounded_noise_costs_at_most_twice_the_noise(case, noise, rng):
    """With each measurement off by at most eps, the r it holds is, in true power, within
    2 eps of every r it tried, and it still stops."""
    search, curve, x_star = case
    probes = run(search, curve, lambda: rng.uniform(-noise, noise))
    held = curve(search.best_x)
    assert all(held >= p - 2 * noise * (1 + 1e-9) for _, p in probes)


@settings(deadline=None)
@given(searches())
def test_the_step_shrinks_only_once_bracketed(case):
    search, curve, _ = case
    while not search.converged:
        before, bracketed = search.step, None not in search.worse.values()
        search.observe(curve(math.log(search.r)))
        if search.step < before:
            assert None not in search.worse.values()
        if not bracketed and None in search.worse.values():
            assert search.step == before


def test_one_search_step_by_step():
    """-(x - ln 2)^2 from r = 0.5, step 0.5, min_step 0.05, shrink 0.5, worked by hand:
    three rises, one too far (bracketed: step 0.25), then each probe goes at most half-way
    to the nearer known worse r, the step halving at each reversal, until no probe of
    0.05 is left; it holds x = 0.682 (the peak is at 0.693)."""
    x_peak = math.log(2.0)
    search = PerturbObserve(0.5, 1e-3, 1e3, step=0.5, min_step=0.05, shrink=0.5)
    seen = []
    while not search.converged:
        seen.append(math.log(search.r) - x_peak)
        search.observe(-(math.log(search.r) - x_peak) ** 2)
    x0 = math.log(0.5) - x_peak                      # -1.386
    by_hand = [x0, x0 + 0.5, x0 + 1.0, x0 + 1.5, x0 + 2.0,     # the last one is worse
               x0 + 1.25, x0 + 1.625, x0 + 1.4375, x0 + 1.375, x0 + 1.3125]
    assert seen == pytest.approx(by_hand, abs=1e-12)
    assert search.best_x - x_peak == pytest.approx(x0 + 1.375, abs=1e-12)


def test_a_refused_r_counts_as_worse_and_a_bound_is_a_probe():
    search = PerturbObserve(1.0, 0.5, 1.2, step=0.3, min_step=0.01)
    search.observe(1.0)
    assert search.r == 1.2                          # the step is cut at the end of the range
    nxt = search.refuse()
    assert search.worse[1] == math.log(1.2) and nxt == pytest.approx(math.exp(-0.3))
    assert PerturbObserve(1000.0, 1e-3, 1000.0).r <= 1000.0


@pytest.mark.parametrize("kwargs, words", [
    ({"step": 0.0}, "step"), ({"step": math.nan}, "step"), ({"min_step": 0.5}, "exceed"),
    ({"shrink": 1.0}, "shrink"), ({"shrink": -0.5}, "shrink"), ({"step": True}, "step")])
def test_bad_step_rules_are_refused(kwargs, words):
    with pytest.raises(ValueError, match=words):
        PerturbObserve(1.0, 0.1, 10.0, **kwargs)


def test_bad_ranges_are_refused():
    for low, high, r in ((1.0, 1.0, 1.0), (2.0, 1.0, 1.5), (0.1, 10.0, 20.0), (0.0, 1.0, 0.0)):
        with pytest.raises(ValueError):
            PerturbObserve(r, low, high)
    assert PerturbObserve(1.0, 0.0, math.inf).x_low == -math.inf


# -- the settle criterion -----------------------------------------------------------
CASE = (7.0, 1.0, "plunge")


def values(tau, r, settled=True, power=1e-3, period=66.0, case=CASE):
    out = {"tau": repr(tau), "r": repr(r), "u_star": repr(case[0]), "chi": repr(case[1]),
           "mounting": case[2], "settled": "true" if settled else "false"}
    if power is not None:
        out.update(mean_power=repr(power), period=repr(period))
    return out


def test_estimates_parse_from_the_lco_status():
    e = Estimate.from_values(values(1000.0, 0.3))
    assert (e.tau, e.r, e.case, e.settled, e.mean_power, e.period) == (
        1000.0, 0.3, CASE, True, 1e-3, 66.0)
    e = Estimate.from_values({**values(10.0, 0.3, settled=False, power=None), "xi": "nan"})
    assert not e.settled and e.mean_power is None and e.period is None
    with pytest.raises(ValueError, match="not a limit-cycle estimate"):
        Estimate.from_values({"tau": "1.0"})


@st.composite
def streams(draw):
    """Random estimates in time order: r the commanded one, the one before, or another;
    settled or not; a case change now and then."""
    n = draw(st.integers(1, 60))
    gaps = draw(st.lists(st.floats(1.0, 3000.0), min_size=n, max_size=n))
    kinds = draw(st.lists(st.sampled_from(["ours", "ours", "ours", "previous", "other",
                                           "case"]), min_size=n, max_size=n))
    settled = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    powers = draw(st.lists(st.floats(1e-4, 1e-2), min_size=n, max_size=n))
    periods = draw(st.lists(st.floats(50.0, 80.0), min_size=n, max_size=n))
    return list(zip(gaps, kinds, settled, powers, periods))


@settings(max_examples=300, deadline=None)
@given(streams(), st.floats(1.0, 30.0))
def test_only_settled_estimates_of_the_commanded_r_are_compared(stream, settle_cycles):
    tracker = Tracker(0.3, 1e-3, 1e3, settle_cycles=settle_cycles)
    tau, case, commands = 0.0, CASE, 0
    for gap, kind, settled, power, period in stream:
        tau += gap
        if kind == "case":
            case = (case[0] + 0.5, case[1], case[2])
        r = {"ours": tracker.commanded, "previous": tracker.previous,
             "other": tracker.commanded * 1.7}.get(kind, tracker.commanded)
        r = min(r, 1e3)
        before = (tracker.taken, tracker.commanded, tracker.since, tracker.case)
        command = tracker.update(Estimate.from_values(values(tau, r, settled, power, period,
                                                             case)))
        if tracker.taken != before[0]:
            # taken: of the case and the r commanded, settled, settle_cycles after the command
            assert case == before[3] and same_r(r, before[1]) and settled
            assert tau >= before[2] + settle_cycles * period
            assert tracker.power == power
        if command is not None:
            commands += 1
            assert 1e-3 <= command <= 1e3 and not same_r(command, before[1])
            assert tracker.since == tau and not tracker.applied
    assert tracker.search.evaluations <= tracker.taken


def test_the_wait_counts_from_the_estimate_that_caused_the_command():
    tracker = Tracker(0.3, 1e-3, 1e3, settle_cycles=10.0)
    assert tracker.state == "waiting"
    assert tracker.update(Estimate.from_values(values(100.0, 0.3))) is None   # since = 100
    assert tracker.update(Estimate.from_values(values(700.0, 0.3))) is None   # 600 < 660
    r = tracker.update(Estimate.from_values(values(800.0, 0.3)))              # baseline
    assert r == pytest.approx(0.3 * math.exp(0.3))
    assert tracker.update(Estimate.from_values(values(900.0, 0.3))) is None   # not landed
    assert tracker.update(Estimate.from_values(values(1000.0, r, power=2e-3))) is None
    assert tracker.update(Estimate.from_values(values(1400.0, r, settled=False))) is None
    assert tracker.taken == 1
    nxt = tracker.update(Estimate.from_values(values(1461.0, r, power=2e-3)))
    assert nxt == pytest.approx(r * math.exp(0.3)) and tracker.taken == 2


def test_holding_then_retracking():
    """Converged: nothing is commanded while the power holds; a new U* or a power change
    beyond retrack_tol starts a new search from the held r."""
    tracker = Tracker(1.0, 1e-3, 1e3, step=0.04, min_step=0.02, settle_cycles=1.0)
    tau, r = 0.0, 1.0
    while tracker.state != "holding":
        tau += 100.0
        nxt = tracker.update(Estimate.from_values(values(tau, r, power=1.0 - math.log(r) ** 2)))
        r = nxt if nxt is not None else r
    held = tracker.commanded
    for k in range(5):
        tau += 100.0
        assert tracker.update(Estimate.from_values(values(tau, held, power=1.0 - 1e-4))) is None
    searches = tracker.searches
    tau += 100.0
    assert tracker.update(Estimate.from_values(values(tau, held, case=(7.5, 1.0, "plunge")))) is None
    assert tracker.state == "searching" and tracker.searches == searches + 1
    # the first settled estimate of the new case is the new baseline: a probe follows
    tau += 200.0
    assert tracker.update(Estimate.from_values(values(tau, held, case=(7.5, 1.0, "plunge")))) is not None
    # someone else sets r: a new search from there
    tracker = Tracker(1.0, 1e-3, 1e3)
    tracker.update(Estimate.from_values(values(100.0, 1.0)))
    tracker.update(Estimate.from_values(values(200.0, 2.5)))
    assert tracker.commanded == 2.5 and tracker.search.best_r == 2.5


def test_a_refused_command_is_a_worse_r():
    tracker = Tracker(1.0, 1e-3, 1e3, settle_cycles=1.0)
    tracker.update(Estimate.from_values(values(100.0, 1.0)))
    tracker.update(Estimate.from_values(values(200.0, 1.0)))
    following = tracker.refused()
    assert following == pytest.approx(math.exp(-0.3)) and tracker.commanded == following
    assert tracker.previous == 1.0 and not tracker.applied


# -- the closed loop on the live march, no ROS --------------------------------------
def test_closed_loop_on_the_live_march_reaches_the_offline_optimum(optima):
    """The tracker on LiveMarch (the sim node's march and lco estimate) with an estimate
    every 2000 tau and commands landing 200 tau late: within 0.1 % of the offline optimum
    power and holding there; then U* = 7.5 and it follows."""
    from harvester_sim.live.march import LiveMarch
    from harvester_sim.live.parameters import defaults
    from harvester_sim.march.block_march import MEASURED_KEYS

    march = LiveMarch({**defaults(), "chi": 1.0, "r": 0.3})
    tracker = Tracker(0.3, 1e-3, 1e3)

    def estimate():
        e = march.lco("nfom")
        v = {k: repr(float(march.config[k])) for k in ("u_star", "chi", "r")}
        v.update(mounting=march.config["mounting"], tau=repr(march.tau),
                 settled="true" if e and e["settled"] else "false")
        if e:
            v.update({k: repr(float(e[k])) for k in MEASURED_KEYS if e.get(k) is not None})
        return Estimate.from_values(v)

    def track(u_star, estimates):
        log = []
        for _ in range(estimates):
            march.advance(40000)                                 # 2000 tau
            e = estimate()
            r = tracker.update(e)
            log.append((e, tracker.state))
            if r is not None:
                march.advance(4000)                              # the command lands later
                march.apply(*march.candidate({"r": r}))
        best = optima[u_star]
        settled = [(e, s) for e, s in log if e.settled and e.mean_power]
        holding = [e for e, s in settled if s == "holding"]
        assert len(holding) >= 5, [s for _, s in log]
        assert all(abs(e.mean_power / best["mean_power"] - 1) < 1e-3 for e in holding)
        assert best["band"]["r_low"] <= holding[-1].r <= best["band"]["r_high"]
        return holding[0].tau

    tau = track(7.0, 30)
    assert tau / 70.0 < 1200.0                 # simulated seconds at U* = 7, omega_alpha 10
    march.apply(*march.candidate({"u_star": 7.5}))
    track(7.5, 20)
