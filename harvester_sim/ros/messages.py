"""Message builders of the node: numpy states and dicts to the standard ROS 2 messages.

Only standard interfaces (no custom .msg): std_msgs, sensor_msgs, diagnostic_msgs,
rosgraph_msgs, rcl_interfaces. Every stamp is simulated time.
"""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from ..march.block_march import MEASURED_KEYS
from ..model.system import DELTA, DELTA_DOT, FULL_STATE_NAMES, XI, XI_DOT, V

JOINTS = ("plunge", "pitch", "flap")
LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
          "error": DiagnosticStatus.ERROR}


def sim_ns(sim_time_s: float) -> int:
    """Simulated seconds as integer nanoseconds."""
    return round(1e9 * sim_time_s)


def stamp_fields(sim_time_s: float) -> tuple[int, int]:
    """(sec, nanosec) of simulated seconds, as a builtin_interfaces/Time holds them."""
    return divmod(sim_ns(sim_time_s), 1_000_000_000)


def stamp(sim_time_s: float) -> Time:
    """A builtin_interfaces/Time of simulated seconds."""
    sec, nanosec = stamp_fields(sim_time_s)
    return Time(sec=sec, nanosec=nanosec)


def float64(value: float) -> Float64:
    """A std_msgs/Float64 of ``value``."""
    return Float64(data=float(value))


def joint_states(x_full, sim_time_s: float) -> JointState:
    """plunge, pitch, flap: positions (xi, alpha [rad], delta [rad]) and their tau-rates."""
    msg = JointState(name=list(JOINTS))
    msg.header.stamp = stamp(sim_time_s)
    msg.position = [float(v) for v in x_full[XI:DELTA + 1]]
    msg.velocity = [float(v) for v in x_full[XI_DOT:DELTA_DOT + 1]]
    return msg


def state(x_full, z, tau: float, sim_time_s: float) -> JointState:
    """The 15 full states, then z1..zq of a reduced model; effort = [tau]."""
    names = list(FULL_STATE_NAMES)
    values = [float(v) for v in x_full]
    if z is not None:
        names += [f"z{i + 1}" for i in range(len(z))]
        values += [float(v) for v in z]
    msg = JointState(name=names, position=values, effort=[float(tau)])
    msg.header.stamp = stamp(sim_time_s)
    return msg


def inputs(record, names) -> JointState:
    """A march record (:class:`harvester_sim.live.march.Record`): positions are the held
    command of each input (``names``), then ``step`` (steps before the first one it applies
    to), ``reset`` (1: the state was reset there) and ``substeps/<model>``; effort = [tau]."""
    labels = list(names) + ["step", "reset"] + [f"substeps/{n}" for n in record.substeps]
    values = ([float(v) for v in record.command] + [float(record.step), float(record.reset)]
              + [float(m) for m in record.substeps.values()])
    msg = JointState(name=labels, position=values, effort=[float(record.tau)])
    msg.header.stamp = stamp(record.sim_time)
    return msg


def voltage(x_full) -> Float64:
    """The voltage v of the full state."""
    return float64(x_full[V])


def power(x_full, chi: float, r: float) -> Float64:
    """Instantaneous harvested power chi v^2 / r (the integrand of Eq. (power))."""
    v = float(x_full[V])
    return float64(chi * (v * v) / r)       # v * v: correctly rounded (libm's pow may not be)


def _text(value) -> str:
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def status(name: str, level: str, message: str, values: dict,
           hardware_id: str = "") -> DiagnosticStatus:
    """A diagnostic_msgs/DiagnosticStatus with ``values`` as key-value pairs."""
    pairs = [KeyValue(key=str(k), value=_text(v)) for k, v in values.items()]
    return DiagnosticStatus(level=LEVELS[level], name=name, message=message,
                            hardware_id=hardware_id, values=pairs)


def lco(estimate: dict | None, case: dict, hardware_id: str = "") -> DiagnosticStatus:
    """The running limit-cycle estimate: amplitudes, period, omega (per unit tau), mean
    power, settled, status (settled, period-two, growing, decaying, decayed, unsettled);
    ``case`` (u_star, chi, r, mounting, tau) says what it belongs to."""
    if estimate is None:
        return status("lco", "warn", "no whole cycle yet", {"settled": False, **case}, hardware_id)
    values = {k: float(estimate[k]) for k in MEASURED_KEYS if estimate.get(k) is not None}
    values["settled"] = bool(estimate["settled"])
    values["status"] = estimate.get("status", "settled" if estimate["settled"] else "unsettled")
    level, text = ("ok", "settled") if estimate["settled"] else ("warn", values["status"])
    return status("lco", level, text, {**values, **case}, hardware_id)


def diagnostics(statuses, sim_time_s: float) -> DiagnosticArray:
    """A DiagnosticArray of ``statuses``, stamped in simulated time."""
    msg = DiagnosticArray(status=list(statuses))
    msg.header.stamp = stamp(sim_time_s)
    return msg


def clock(sim_time_s: float) -> Clock:
    """A rosgraph_msgs/Clock of simulated seconds."""
    return Clock(clock=stamp(sim_time_s))


def parameter_event(node: str, values: dict, sim_time_s: float,
                    new: bool = False) -> ParameterEvent:
    """An accepted change (or, with ``new``, the initial values), stamped with simulated time."""
    params = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    msg = ParameterEvent(stamp=stamp(sim_time_s), node=node)
    if new:
        msg.new_parameters = params
    else:
        msg.changed_parameters = params
    return msg
