"""The topic contract of docs/interfaces.md as code: names, QoS profiles, joint names.

Every node of the suite (and a hardware driver) takes its topic names and QoS from here, so the
document, the simulator, the controller and the tools cannot drift apart.
"""

from __future__ import annotations

from typing import Final

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

# --- topics --------------------------------------------------------------------------------
JOINT_STATES: Final = "/rig/joint_states"
RIG_STATE: Final = "/rig/state"
STEP_TIMING: Final = "/rig/step_timing"
CONTACTS: Final = "/rig/contacts"
BRAKE_COMMAND: Final = "/rig/brake_command"
FRICTION_CONDITION: Final = "/rig/friction_condition"
EXTERNAL_FORCE: Final = "/rig/external_force"
TIMING_SUMMARY: Final = "/rig/timing_summary"
DIAGNOSTICS: Final = "/diagnostics"
CLOCK: Final = "/clock"

#: Topics a plant (simulator or hardware driver) publishes every frame.
PLANT_STREAM_TOPICS: Final = (JOINT_STATES, RIG_STATE, STEP_TIMING)
#: Everything the recorder takes by default.
DEFAULT_RECORD_TOPICS: Final = (
    JOINT_STATES,
    RIG_STATE,
    STEP_TIMING,
    CONTACTS,
    BRAKE_COMMAND,
    FRICTION_CONDITION,
    EXTERNAL_FORCE,
    TIMING_SUMMARY,
    DIAGNOSTICS,
)

# --- joints of /rig/joint_states, in this order ---------------------------------------------
WHEELSET_JOINTS: Final = ("wheelset_front", "wheelset_rear")
ROLLER_JOINTS: Final = (
    "roller_front_left",
    "roller_front_right",
    "roller_rear_left",
    "roller_rear_right",
)
JOINT_NAMES: Final = WHEELSET_JOINTS + ROLLER_JOINTS

FRAME_ID: Final = "rig"

# --- QoS profiles ---------------------------------------------------------------------------
STREAM_QOS: Final = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
)
COMMAND_QOS: Final = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
)
LATCHED_QOS: Final = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
)
CLOCK_QOS: Final = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
)

#: QoS of each contract topic, for subscribers that mirror the publisher (recorder, replay).
TOPIC_QOS: Final = {
    JOINT_STATES: STREAM_QOS,
    RIG_STATE: STREAM_QOS,
    STEP_TIMING: STREAM_QOS,
    CONTACTS: STREAM_QOS,
    BRAKE_COMMAND: COMMAND_QOS,
    FRICTION_CONDITION: LATCHED_QOS,
    EXTERNAL_FORCE: COMMAND_QOS,
    TIMING_SUMMARY: COMMAND_QOS,
    DIAGNOSTICS: COMMAND_QOS,
    CLOCK: CLOCK_QOS,
}


def stamp_to_ns(stamp: object) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)  # type: ignore[attr-defined]


def ns_to_stamp(ns: int, stamp: object) -> None:
    """Write integer nanoseconds into a ``builtin_interfaces/Time`` in place."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)  # type: ignore[attr-defined]
