"""A run log in the node's topic layout, produced by the library and McapLogger (no node).

``write_run_log(path, schedule, ...)`` marches the NFOM and/or an NROM through a schedule
of U* segments with the Heun march and logs what the ``sim`` node publishes: /state
(JointState, full state + z, effort [tau], stamp = simulated time), /voltage, /power,
/joint_states, /clock, and /parameter_events at each change (prefixed /nfom, /nrom for
model both). Simulated time: tau / (U* omega_alpha), accumulated segment by segment.
"""
from __future__ import annotations

DT = 0.05


def _stamp(msg_time, ns):
    msg_time.sec, msg_time.nanosec = divmod(int(ns), 1_000_000_000)


def systems_at(model, u_star, harvester, treatment="reproject"):
    from harvester_sim.model import nfom
    from harvester_sim.reduction import nrom
    if model == "nfom":
        return nfom(u_star, harvester=harvester)
    return nrom(u_star, harvester, treatment=treatment)


def write_run_log(path, schedule, *, models=("nfom", "nrom"), record_every=2,
                  omega_alpha=50.0, treatment="reproject", mounting="plunge", chi=0.2, r=1.0,
                  flush_interval=1.0, extra_topics=True):
    """``schedule``: [(u_star, n_steps), ...]. Returns {"counts": {topic: n}, "voltage":
    {topic: [values]}, "end_ns": last time, "config"}."""
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
    from rclpy.qos import qos_profile_parameter_events
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from harvester_sim.march import initial_state, integrate
    from harvester_sim.model import FULL_STATE_NAMES, Harvester
    from harvester_sim.logs.writer import McapLogger

    harvester = Harvester(mounting=mounting, chi=chi, r=r)
    model_param = models[0] if len(models) == 1 else "both"
    config = {"model": model_param, "u_star": schedule[0][0], "mounting": mounting, "chi": chi,
              "r": r, "treatment": treatment, "basis": "critical,second", "u_ref": 7.0,
              "omega_alpha": omega_alpha, "dt": DT}
    log = McapLogger(path, config, flush_interval=flush_interval)
    prefix = {m: (f"/{m}" if len(models) > 1 else "") for m in models}
    log.add_channel("/parameter_events", "rcl_interfaces/msg/ParameterEvent",
                    qos_profile_parameter_events)
    counts: dict = {}
    voltages: dict = {f"{prefix[m]}/voltage": [] for m in models}

    def put(topic, msg, ns):
        log.write(topic, msg, ns)
        counts[topic] = counts.get(topic, 0) + 1

    state = {}
    t_ns = 0
    tau = 0.0
    sim_s = 0.0
    for k, (u_star, n_steps) in enumerate(schedule):
        if k > 0:
            ev = ParameterEvent(node="/sim", changed_parameters=[Parameter(
                name="u_star", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                    double_value=float(u_star)))])
            _stamp(ev.stamp, t_ns)
            put("/parameter_events", ev, t_ns)
        sims = {m: systems_at(m, u_star, harvester, treatment) for m in models}
        for m, s in sims.items():
            if m not in state:
                state[m] = initial_state(s)
            elif k > 0:        # carry the full state over a rebuild (x -> W^T x for the NROM)
                state[m] = s.project(state[m + "_full"])
        samples = {}
        for m, s in sims.items():
            state[m], z = integrate(s, state[m], n_steps, DT, record_every)
            samples[m] = (s.reconstruct(z), z)
            state[m + "_full"] = s.reconstruct(state[m])
        per_sample_s = record_every * DT / (u_star * omega_alpha)
        for i in range(n_steps // record_every):
            tau_i = tau + (i + 1) * record_every * DT
            ns = round(1e9 * (sim_s + (i + 1) * per_sample_s))
            for m in models:
                x, z = samples[m][0][i], samples[m][1][i]
                js = JointState()
                _stamp(js.header.stamp, ns)
                js.name = list(FULL_STATE_NAMES) + ([f"z{j + 1}" for j in range(z.size)]
                                                    if m == "nrom" else [])
                js.position = x.tolist() + (z.tolist() if m == "nrom" else [])
                js.effort = [tau_i]
                put(f"{prefix[m]}/state", js, ns)
                put(f"{prefix[m]}/voltage", Float64(data=float(x[14])), ns)
                voltages[f"{prefix[m]}/voltage"].append(float(x[14]))
                if extra_topics:
                    put(f"{prefix[m]}/power", Float64(data=float(chi * x[14] ** 2 / r)), ns)
                    jst = JointState(name=["plunge", "pitch", "flap"],
                                     position=x[:3].tolist(), velocity=x[3:6].tolist())
                    _stamp(jst.header.stamp, ns)
                    put(f"{prefix[m]}/joint_states", jst, ns)
            if extra_topics:
                c = Clock()
                _stamp(c.clock, ns)
                put("/clock", c, ns)
            t_ns = ns
        tau += n_steps // record_every * record_every * DT
        sim_s += n_steps // record_every * per_sample_s
    log.close()
    assert log.error is None, log.error
    return {"counts": counts, "voltage": voltages, "end_ns": t_ns, "config": config}


def paper_schedule():
    """U* = 6.8 -> 7.0 -> 7.5, each long enough to settle (the first from rest)."""
    return [(6.8, 60000), (7.0, 40000), (7.5, 40000)]


__all__ = ["write_run_log", "paper_schedule"]
