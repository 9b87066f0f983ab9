"""A run with inputs repeats exactly: the march records, the offline re-simulation of a log.

ROS-free part: ``LiveMarch`` driven in arbitrary pieces with commands, turbulence and
changes, then marched again from nothing but its records (``advance(n, substeps=...)``),
as ``harvester-sim resimulate`` does. Node part: a logged run of the ``sim`` node with
Dryden turbulence, flap and gust commands, parameter changes and a reset, re-simulated by
the command line to rounding.
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _cli import as_command
from harvester_sim.live.march import LiveMarch
from harvester_sim.live.parameters import defaults
from ros_harness import probe, start  # noqa: F401 (fixtures)

ROUNDING = 1e-9


def _drive(config, plan, ahead=0):
    """March ``plan`` [(steps, command or None, changes or None, reset)] with the guard,
    as the node does (marching ``ahead`` steps ahead); the states after every step and
    every record, in order."""
    live = LiveMarch({**defaults(), **config})
    events, states = [], []
    for n, command, changes, reset in plan:
        if changes:
            live.apply(*live.candidate(changes))
        if reset:
            live.reset()
        if command is not None:
            live.set_command(command)
        events += [("record", r) for r in live.records]
        live.records = []
        if changes:
            events.append(("changes", changes))
        chunk = live.advance(n, ahead=ahead)
        states.append(chunk.full["nfom"])
        events += [("record", r) for r in live.records]
        live.records = []
    return np.vstack(states), events, live.steps


def _repeat(config, events, steps):
    """March again from the records and changes only (resimulate's walk)."""
    live = LiveMarch({**defaults(), **config})
    states, substeps = [], None
    for kind, event in events:
        if kind == "record":
            if event.step > live.steps:
                states.append(live.advance(event.step - live.steps, substeps).full["nfom"])
            if event.reset:
                live.reset()
            live.set_command(event.command)
            substeps = event.substeps
        else:
            live.apply(*live.candidate(event))
    states.append(live.advance(steps - live.steps, substeps).full["nfom"])
    return np.vstack(states)


piece = st.tuples(st.integers(1, 400),
                  st.one_of(st.none(), st.tuples(st.floats(-0.02, 0.02), st.floats(-0.1, 0.1))),
                  st.one_of(st.none(), st.sampled_from([{"u_star": 6.5}, {"dt": 0.04},
                                                        {"dt": 0.05}, {"gust_seed": 3},
                                                        {"r": 0.001}, {"gust_intensity": 0.02}])),
                  st.booleans())


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=st.lists(piece, min_size=1, max_size=12), dryden=st.booleans(),
       ahead=st.sampled_from([0, 0, 37, 700]))
def test_the_records_repeat_a_march_in_any_pieces(plan, dryden, ahead):
    plan = [(n, c, ch, reset and i % 4 == 3) for i, (n, c, ch, reset) in enumerate(plan)]
    config = {"u_star": 7.0, "gust_model": "dryden" if dryden else "none"}
    marched, events, steps = _drive(config, plan, ahead)
    again = _repeat(config, events, steps)
    assert again.shape == marched.shape
    assert np.max(np.abs(again - marched)) <= ROUNDING


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan=st.lists(piece, min_size=1, max_size=12), dryden=st.booleans(),
       ahead=st.sampled_from([1, 37, 700]))
def test_steps_marched_ahead_are_the_steps_marched_then(plan, dryden, ahead):
    """What a march hands out while it marches ahead (and drops what it marched ahead at
    each change, command and reset) is what a march of the same pieces hands out: the
    same steps to rounding, the same records (the turbulence and the step guard continue
    from the last step handed out). In the cases of ``piece`` but r = 0.001 the guard keeps
    one sub-step, so the pieces' lengths cannot change its choices."""
    plan = [(n, c, None if ch == {"r": 0.001} else ch, reset and i % 4 == 3)
            for i, (n, c, ch, reset) in enumerate(plan)]
    config = {"u_star": 7.0, "gust_model": "dryden" if dryden else "none"}
    then, then_events, then_steps = _drive(config, plan)
    ahead_states, ahead_events, ahead_steps = _drive(config, plan, ahead)
    assert ahead_steps == then_steps and ahead_states.shape == then.shape
    assert np.max(np.abs(ahead_states - then)) <= ROUNDING
    assert len(ahead_events) == len(then_events)
    for (kind, ahead_event), (then_kind, then_event) in zip(ahead_events, then_events):
        assert kind == then_kind
        if kind == "changes":
            assert ahead_event == then_event
        else:        # tau is a running sum (its rounding depends on the pieces): to rounding
            assert ahead_event.tau == pytest.approx(then_event.tau, rel=0, abs=ROUNDING)
            assert dataclasses.replace(ahead_event, tau=0.0) == dataclasses.replace(
                then_event, tau=0.0)


@pytest.mark.parametrize("ahead", [0, 280])
def test_a_stiff_case_records_its_sub_steps(ahead):
    """r = 0.001 needs 5 sub-steps at dt = 0.05 (10 at 0.1); the records carry them (also
    marching ahead), and marching with fewer would not repeat the run."""
    config = {"u_star": 6.0, "r": 0.001, "gust_model": "dryden"}
    plan = [(500, (0.01, 0.05), None, False), (700, None, {"dt": 0.1}, False),
            *[(28, None, None, False)] * 30]
    marched, events, steps = _drive(config, plan, ahead)
    used = {m for kind, r in events if kind == "record" for m in r.substeps.values()}
    assert max(used) > 1, used
    assert np.max(np.abs(_repeat(config, events, steps) - marched)) <= ROUNDING
    one = [(k, e if k != "record" else type(e)(**{**e.__dict__, "substeps": {"nfom": 1}}))
           for k, e in events]
    wrong = _repeat(config, one, steps)              # one sub-step: Heun leaves its region
    assert wrong.shape != marched.shape or np.max(np.abs(wrong - marched)) > 1e-6


def test_turbulence_continues_across_a_change_of_dt():
    """The realisation goes on at the new step (the filter state and the random stream
    carried over: not the seed's sequence afresh), and a gust_* change starts the seed's
    sequence afresh."""
    from harvester_sim.model.turbulence import Dryden

    live = LiveMarch({**defaults(), "gust_model": "dryden", "gust_seed": 4})
    reference = Dryden(0.01, 10.0).generator(0.05, 4)
    assert np.array_equal(live._inputs(3)[0][:, 0], reference.sample(3))
    live.apply(*live.candidate({"dt": 0.025}))
    after = live._inputs(2)[0][:, 0]
    fresh = LiveMarch({**defaults(), "gust_model": "dryden", "gust_seed": 4, "dt": 0.025})
    assert not np.array_equal(fresh._inputs(2)[0][:, 0], after)
    state = {**reference.state(), "dt": 0.025}
    assert np.array_equal(type(reference).from_state(state).sample(2), after)
    live.apply(*live.candidate({"gust_intensity": 0.02}))
    again = LiveMarch({**defaults(), "gust_model": "dryden", "gust_seed": 4, "dt": 0.025,
                       "gust_intensity": 0.02})
    assert np.array_equal(live._inputs(3)[0][:, 0], again._inputs(3)[0][:, 0])


@pytest.mark.ros
def test_a_logged_run_with_turbulence_and_commands_resimulates_to_rounding(start, probe,
                                                                            tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger

    from ros_harness import latest_status, values
    log = tmp_path / "run.mcap"
    states = probe.record(JointState, "/nfom/state")
    inputs = probe.record(JointState, "/inputs")
    diag = probe.record(DiagnosticArray, "/diagnostics")
    node = start({"model": "both", "real_time_factor": 0.0, "u_star": 6.8,
                  "gust_model": "dryden", "gust_intensity": 0.01, "gust_seed": 7,
                  "command_timeout": 0.2, "log_path": str(log)})
    flap = probe.node.create_publisher(Float64, "/flap_moment", 10)
    gust = probe.node.create_publisher(Float64, "/gust", 10)
    probe.spin_until(lambda: flap.get_subscription_count() and gust.get_subscription_count(),
                     10, "the node's subscriptions")
    client = probe.parameters()

    def tau():
        return states[-1][1].effort[0] if states else 0.0

    def after(span):
        now = tau()
        probe.spin_until(lambda: tau() > now + span, 20, f"{span} tau more")
    def held(value):                                # the march applies it (a record)
        probe.spin_until(lambda: inputs and inputs[-1][1].position[1] == value, 20,
                         f"flap_moment {value} held")
    for k in range(8):                                  # a controller's commands
        flap.publish(Float64(data=0.01 * (k - 4)))
        held(0.01 * (k - 4))
        after(2.0)
    gust.publish(Float64(data=0.003))
    gust.publish(Float64(data=math.nan))                # refused, not logged as applied
    after(5.0)
    def applied(count):                             # the node applied its staged changes
        def check():
            status = latest_status(diag, "harvester_sim: march")
            return status is not None and values(status)[
                "parameter_changes_applied"] == str(count)
        return check
    for count, change in enumerate(({"u_star": 7.2}, {"dt": 0.04}, {"gust_seed": 8},
                                    {"sample_rate": 70.0}, {"max_flap_moment": 0.02}), 1):
        assert probe.set(client, **change)[0].successful
        probe.spin_until(applied(count), 10, f"change {count} applied")
        flap.publish(Float64(data=0.05))              # clamped to the new limit
        after(5.0)
    assert probe.call(Trigger, "/harvester_sim/reset", Trigger.Request()).success
    after(5.0)
    probe.spin_for(0.5)                                 # the commands time out
    after(5.0)
    def inputs_status():
        status = latest_status(diag, "harvester_sim: inputs")
        if status is None:
            return None
        v = values(status)
        return int(v["flap_moment_clamped"]) >= 1 and int(v["flap_moment_timeouts"]) >= 1 and v
    v = probe.spin_until(inputs_status, 10, "the clamp and the timeout on /diagnostics")
    assert v["gust_refused"] == "1"
    assert node.stop() == 0, node.output

    out = as_command("resimulate", log, "--json")
    assert out.returncode == 0, out.stdout + out.stderr
    result = json.loads(out.stdout)
    print(f"resimulate: {result['steps']} steps, {result['records']} records, "
          f"max_abs_diff {result['max_abs_diff']:.3e}, "
          + ", ".join(f"{n} {m['compared']} states" for n, m in result["models"].items()))
    assert result["max_abs_diff"] <= ROUNDING and result["reproduced"]
    assert result["parameter_changes"] == 5 and result["resets"] == 1
    assert result["records"] >= 8 + 1 + 5 + 1
    for m in result["models"].values():
        assert m["compared"] == m["samples"] > 100 and m["unmatched"] == 0
