"""The rclpy side of the parameter table (:mod:`harvester_sim.live.parameters`): each
:class:`~harvester_sim.live.parameters.Spec` as a ParameterDescriptor, its declaration on a
node, and the rule that takes an integer for a double parameter."""
from __future__ import annotations

import difflib

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from ..live.parameters import Spec


def integers_as_doubles(params: list, names) -> list:
    """A pre-set parameters callback's rule: an integer for one of the double parameters
    ``names`` (``ros2 param set /harvester_sim u_star 7`` sends one) is taken as the double
    it means, where rclpy would refuse the type before the node could say why."""
    return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            if p.name in names and p.type_ == Parameter.Type.INTEGER else p for p in params]


ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")
"""Parameters rclpy itself declares on every node (TimeSource, TypeDescriptionService)."""


def unknown_parameters(names, specs) -> str:
    """One line naming each unknown key and the closest parameter of ``specs``."""
    known = [spec.name for spec in specs]
    parts = []
    for name in names:
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.0)
        parts.append(f"{name!r} (closest: {close[0]})" if close else repr(name))
    return (f"unknown parameter{'s' if len(names) > 1 else ''} {', '.join(parts)}; "
            f"the parameters are {', '.join(known)}")


def check_overrides(node, specs) -> None:
    """Refuse (ValueError, one line) an override addressed to ``node`` (``-p``,
    ``--params-file``) that names none of its parameters, or a non-boolean for rclpy's own.

    ``node`` was made with ``automatically_declare_parameters_from_overrides``, so every
    override is a declared parameter by now, each nameable by its key.
    """
    known = {spec.name for spec in specs} | set(ROS_PARAMETERS)
    unknown = [name for name in node.get_parameters_by_prefix("") if name not in known]
    if unknown:
        raise ValueError(unknown_parameters(unknown, specs))
    for name in ROS_PARAMETERS:
        value = node.get_parameter(name).value if node.has_parameter(name) else False
        if not isinstance(value, bool):
            raise ValueError(f"parameter {name} must be true or false, got {value!r}")


def declare(node, specs) -> dict:
    """Declare each of ``specs`` on ``node`` with its descriptor (a ``-p`` or parameters
    file override sets the value); {name: value}. ``node`` was made with
    ``automatically_declare_parameters_from_overrides`` (:func:`check_overrides` refuses an
    unknown key first). An override of the wrong type, out of range or refused by
    :meth:`Spec.check` is a ValueError with the reason."""
    check_overrides(node, specs)
    values = {}
    for spec in specs:
        if node.has_parameter(spec.name):       # declared from its override: again, typed
            node.undeclare_parameter(spec.name)
        try:
            node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except InvalidParameterTypeException as exc:
            raise ValueError(f"parameter {spec.name}: {exc} (write doubles as 0.5)") from None
        except InvalidParameterValueException as exc:
            raise ValueError(f"parameter {spec.name}: {exc}") from None
        values[spec.name] = node.get_parameter(spec.name).value
        reason = spec.check(values[spec.name])
        if reason:
            raise ValueError(reason)
    return values


def descriptor(spec: Spec, span: tuple[float, float] | None = None):
    """The rcl_interfaces ParameterDescriptor of ``spec`` (type, range, description);
    ``span`` (low, high) replaces the range of a double (one that depends on other
    parameters)."""
    kind = {float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING,
            bool: ParameterType.PARAMETER_BOOL,
            int: ParameterType.PARAMETER_INTEGER}[type(spec.default)]
    constraints = spec.constraints or (f"one of {', '.join(spec.listed)}" if spec.choices else "")
    desc = ParameterDescriptor(name=spec.name, type=kind, description=spec.description,
                               additional_constraints=constraints, read_only=spec.read_only)
    if kind == ParameterType.PARAMETER_DOUBLE:
        low, high = (spec.low, spec.high) if span is None else span
        desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                        to_value=float(high), step=0.0)]
    elif kind == ParameterType.PARAMETER_INTEGER:
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                           step=1)]
    return desc
