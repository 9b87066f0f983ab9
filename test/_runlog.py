"""A run log in the node's topic layout, produced by the library and McapLogger (no node).

``write_run_log(path, schedule, ...)`` marches the NFOM and/or an NROM through a schedule
of U* segments with the Heun march and logs what the ``sim`` node publishes: /state
(JointState, full state + z, effort [tau], stamp = simulated time), /voltage, /power,
/joint_states, /clock, and /parameter_events at each change (prefixed /nfom, /nrom for
model both). Simulated time: tau / (U* omega_alpha), accumulated segment by segment.
"""
from __future__ import annotations

DT = 0.05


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
    from rclpy.qos import qos_profile_parameter_events

    from harvester_sim.logs.writer import McapLogger
    from harvester_sim.march import initial_state, integrate
    from harvester_sim.model import Harvester
    from harvester_sim.ros import messages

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

    def put(topic, msg, sim_s):
        log.write(topic, msg, messages.sim_ns(sim_s))
        counts[topic] = counts.get(topic, 0) + 1

    state = {}
    t_s = 0.0
    tau = 0.0
    sim_s = 0.0
    for k, (u_star, n_steps) in enumerate(schedule):
        if k > 0:
            put("/parameter_events", messages.parameter_event(
                "/sim", {"u_star": float(u_star)}, t_s), t_s)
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
            t_s = sim_s + (i + 1) * per_sample_s
            for m in models:
                x, z = samples[m][0][i], samples[m][1][i]
                put(f"{prefix[m]}/state",
                    messages.state(x, z if m == "nrom" else None, tau_i, t_s), t_s)
                put(f"{prefix[m]}/voltage", messages.voltage(x), t_s)
                voltages[f"{prefix[m]}/voltage"].append(float(x[14]))
                if extra_topics:
                    put(f"{prefix[m]}/power", messages.power(x, chi, r), t_s)
                    put(f"{prefix[m]}/joint_states", messages.joint_states(x, t_s), t_s)
            if extra_topics:
                put("/clock", messages.clock(t_s), t_s)
        tau += n_steps // record_every * record_every * DT
        sim_s += n_steps // record_every * per_sample_s
    log.close()
    assert log.error is None, log.error
    return {"counts": counts, "voltage": voltages, "end_ns": messages.sim_ns(t_s),
            "config": config}


def paper_schedule():
    """U* = 6.8 -> 7.0 -> 7.5, each long enough to settle (the first from rest)."""
    return [(6.8, 60000), (7.0, 40000), (7.5, 40000)]


__all__ = ["write_run_log", "paper_schedule"]
