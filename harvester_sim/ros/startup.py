"""Start-up of an rclpy process with its errors as one line each.

rcl reports a bad ``--ros-args`` twice: its own ``[ERROR] [rcl]`` log line, then the
exception that rclpy raises with C source locations appended. :func:`init` keeps rcl's
logger quiet while it parses the arguments and turns the exception into one
ValueError; :data:`STARTUP_ERRORS` are the exceptions a bad configuration raises while a
node is created (parameter overrides of the wrong type, invalid names), each one line.
:func:`resolve` checks a configured name the same way, :func:`check_name` a name given
on a command line before rclpy sees it. :func:`check_arguments` refuses what rcl would
pass over in silence: arguments outside ``--ros-args`` (the programs have no options of
their own) and a parameters file that is not a mapping of node sections. :func:`run` is
the whole main of a small node program on top of them.
"""
from __future__ import annotations

import contextlib
import re
import sys

from rclpy.exceptions import NameValidationException, ParameterException

STARTUP_ERRORS = (ValueError, ParameterException, NameValidationException)
# C source locations ("..., at /project/src/rcl/arguments.c:352") and rcl's empty reason
_NOISE = re.compile(r",? at \S+\.c:\d+|\.? Error: error not set")


def one_line(exc: BaseException) -> str:
    """The first line of an rcl/rclpy error, without C source locations."""
    lines = str(exc).strip().splitlines() or [type(exc).__name__]
    return _NOISE.sub("", lines[0]).removeprefix("failed to initialize rcl: ") \
        .removeprefix("Failed to parse ROS arguments: ")


@contextlib.contextmanager
def quiet(logger: str):
    """Hold back the log lines of ``logger`` below FATAL inside the block (unless a
    ``--log-level`` set its level), for errors that are reported once, by the caller."""
    from rclpy.logging import LoggingSeverity, get_logger_effective_level, set_logger_level

    lower = get_logger_effective_level(logger) < LoggingSeverity.FATAL
    if lower:
        set_logger_level(logger, LoggingSeverity.FATAL)
    try:
        yield
    finally:
        # back to inheriting, unless the block set the level (--log-level rcl:=...)
        if lower and get_logger_effective_level(logger) == LoggingSeverity.FATAL:
            set_logger_level(logger, LoggingSeverity.UNSET)


def _ros_sections(args: list[str]) -> list[str]:
    """The arguments inside ``--ros-args`` sections (each ends at ``--``)."""
    inside, out = False, []
    for arg in args:
        if arg == "--ros-args":
            inside = True
        elif arg == "--":
            inside = False
        elif inside:
            out.append(arg)
    return out


def params_files(args: list[str]) -> list[str]:
    """The files of the ``--params-file`` arguments inside ``--ros-args``."""
    ros = _ros_sections(args)
    return [value for flag, value in zip(ros, ros[1:]) if flag == "--params-file"]


def check_params_file(path: str) -> None:
    """ValueError (one line) when the YAML of ``path`` is not a mapping of node sections
    (``node: {ros__parameters: {...}}``), which rcl would take as no parameters at all.
    A file that cannot be read or parsed is left to rcl, whose reason names the line."""
    import yaml

    try:
        with open(path, encoding="utf-8") as stream:
            data = yaml.safe_load(stream)
    except (OSError, ValueError, yaml.YAMLError):
        return
    if not isinstance(data, dict) or not data or not all(isinstance(v, dict)
                                                          for v in data.values()):
        what = "empty" if data in (None, {}) else f"a {type(data).__name__}" \
            if not isinstance(data, dict) else "a mapping whose values are not node sections"
        raise ValueError(f"params file {path} is {what}, not a mapping of node sections "
                         "(node_name: {ros__parameters: {name: value}}, or /** for every node)")


def check_arguments(args: list[str]) -> None:
    """Refuse (ValueError, one line) a command line that rcl would pass over in part:
    anything but the program name outside ``--ros-args`` (``sim -p u_star:=8.0`` would
    start at the default U*), and a parameters file that is not a mapping of node sections.
    """
    from rclpy.utilities import remove_ros_args

    rest = remove_ros_args(list(args))[1:]
    if rest:
        raise ValueError(f"unrecognized arguments: {' '.join(rest)} (the program has no "
                         "options of its own; ROS arguments go after --ros-args, e.g. "
                         "--ros-args -p u_star:=8.0)")
    for path in params_files(args):
        check_params_file(path)


def check_name(option: str, name: str, kind: str) -> str:
    """``name``, a node name (``kind`` "node") or a namespace ("namespace", a leading '/'
    added and trailing ones removed), checked by rclpy's own validation; ValueError
    ``<option> ...: <rclpy's reason>`` in one line otherwise."""
    from rclpy.validate_namespace import validate_namespace
    from rclpy.validate_node_name import validate_node_name

    value = name if kind == "node" else "/" + str(name).strip().strip("/")
    try:
        (validate_node_name if kind == "node" else validate_namespace)(value)
    except NameValidationException as exc:
        reason = str(exc).splitlines()[0].partition(": ")[2].rstrip(":")
        what = "node name" if kind == "node" else "namespace"
        raise ValueError(f"{option} {name!r} is not a valid {what}: {reason}") from None
    return value


def init(args=None, **kwargs) -> None:
    """``rclpy.init(args, **kwargs)`` (``args`` default ``sys.argv``) after
    :func:`check_arguments`; a bad argument raises ValueError (one line) and rcl logs
    nothing itself."""
    import rclpy

    args = sys.argv if args is None else args
    with quiet("rcl"):
        try:
            check_arguments(args)
            rclpy.init(args=args, **kwargs)
        except RuntimeError as exc:       # rclpy's RCLError: malformed --ros-args, params file
            raise ValueError(one_line(exc)) from None


def resolve(node, name: str, what: str) -> str:
    """``name`` (a topic or node name) expanded in ``node``'s namespace and validated;
    ValueError ``<what>: <rclpy's reason>`` when it is not a valid name."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        full = expand_topic_name(name, node.get_name(), node.get_namespace())
        validate_full_topic_name(full)
    except (InvalidTopicNameException, ValueError) as exc:
        raise ValueError(f"{what}: {one_line(exc)}") from None
    return full


def run(program: str, make_node, args=None) -> int:
    """Main of a node program: ``make_node()`` spun until SIGINT/SIGTERM (exit status 0);
    a bad configuration, a ValueError from the arguments or from ``make_node``, is one
    line ``<program>: error: ...`` on stderr and exit status 2."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        init(args)
    except ValueError as exc:          # malformed --ros-args: rcl's reason, in one line
        print(f"{program}: error: {exc}", file=sys.stderr)
        return 2
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except ValueError as exc:
        print(f"{program}: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # a SIGTERM/SIGINT that shuts the context down while the executor builds its wait
        # set surfaces as RCLError ("the given context is not valid"): a stop, not a fault
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
