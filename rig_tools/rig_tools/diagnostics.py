"""Small helpers to build ``diagnostic_msgs`` statuses the same way in every node."""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def status(
    name: str, level: int, message: str, values: Mapping[str, object], hardware_id: str = ""
) -> DiagnosticStatus:
    """A status whose values are formatted as strings (floats with 6 significant digits)."""
    return DiagnosticStatus(
        level=bytes([level]),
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
    lvl = status_msg.level
    return lvl[0] if isinstance(lvl, (bytes, bytearray)) else int(lvl)
