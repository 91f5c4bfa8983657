"""Small helpers to build ``diagnostic_msgs`` statuses the same way in every node."""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

#: Level -> name, keyed both by the rclpy constants (``bytes``) and by int 0..3.
LEVEL_NAMES: dict[object, str] = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}
LEVEL_NAMES.update({0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"})


def as_level_int(level: object) -> int:
    """A level given as int or as the ``bytes`` rclpy uses for ``byte`` fields -> int."""
    if isinstance(level, (bytes, bytearray)):
        return level[0]
    return int(level)  # type: ignore[call-overload]


def status(
    name: str,
    level: int | bytes,
    message: str,
    values: Mapping[str, object],
    hardware_id: str = "",
) -> DiagnosticStatus:
    """A status whose values are formatted as strings (floats with 6 significant digits).

    ``level`` may be an int (0..3) or one of the constants above (``bytes`` in rclpy).
    """
    return DiagnosticStatus(
        level=bytes([as_level_int(level)]),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[
            KeyValue(key=k, value=f"{v:.6g}" if isinstance(v, float) else str(v))
            for k, v in values.items()
        ],
    )


def array(stamp: object, *statuses: DiagnosticStatus) -> DiagnosticArray:
    msg = DiagnosticArray(status=list(statuses))
    msg.header.stamp = stamp
    return msg


def level_of(status_msg: DiagnosticStatus) -> int:
    """The level as an int (rclpy gives ``bytes`` for the ``byte`` field)."""
    return as_level_int(status_msg.level)
