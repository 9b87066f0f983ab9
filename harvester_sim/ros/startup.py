"""Start-up of an rclpy process with its errors as one line each.

rcl reports a bad ``--ros-args`` twice: its own ``[ERROR] [rcl]`` log line, then the
exception that rclpy raises with C source locations appended. :func:`init` keeps rcl's
logger quiet while it parses the arguments and turns the exception into one
ValueError; :data:`STARTUP_ERRORS` are the exceptions a bad configuration raises while a
node is created (parameter overrides of the wrong type, invalid names), each one line.
"""
from __future__ import annotations

import contextlib
import re

from rclpy.exceptions import NameValidationException, ParameterException

STARTUP_ERRORS = (ValueError, ParameterException, NameValidationException)
# C source locations ("..., at /project/src/rcl/arguments.c:352") and rcl's empty reason
_NOISE = re.compile(r",? at \S+\.c:\d+|\.? Error: error not set")


def one_line(exc: BaseException) -> str:
    """The first line of an rcl/rclpy error, without C source locations."""
    lines = str(exc).strip().splitlines() or [type(exc).__name__]
    return _NOISE.sub("", lines[0]).removeprefix("failed to initialize rcl: ")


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


def init(args=None, **kwargs) -> None:
    """``rclpy.init(args, **kwargs)``; a bad argument raises ValueError (one line) and
    rcl logs nothing itself."""
    import rclpy

    with quiet("rcl"):
        try:
            rclpy.init(args=args, **kwargs)
        except RuntimeError as exc:       # rclpy's RCLError: malformed --ros-args, params file
            raise ValueError(one_line(exc)) from None
