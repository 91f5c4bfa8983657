"""Deterministic plant-like frames for the rig_tools system tests: content is a function of the
sequence number, so a reader can check every recorded message without a log of what was sent."""

from __future__ import annotations

import math

PERIOD_NS = 1_000_000
JOINTS = (
    "wheelset_front",
    "wheelset_rear",
    "roller_front_left",
    "roller_front_right",
    "roller_rear_left",
    "roller_rear_right",
)


def stamp_ns(seq: int) -> int:
    """Simulated time of frame ``seq`` (frame 1 at 1 ms)."""
    return seq * PERIOD_NS


def joint_velocity(seq: int) -> list[float]:
    base = 13.4 + 0.5 * math.sin(seq * 1e-3)
    return [base - 0.01 * k + seq * 1e-6 for k in range(len(JOINTS))]


def joint_position(seq: int) -> list[float]:
    return [seq * 1e-3 * v for v in joint_velocity(seq)]


def slip(seq: int) -> list[float]:
    return [0.1 + 1e-5 * (seq % 1000), 0.2 - 1e-5 * (seq % 500)]


def command_torque(state_slip: list[float]) -> list[float]:
    """The echo controller's law: a fixed function of the state it answers."""
    return [40.0 * (0.2 - s) + 5.0 for s in state_slip]
