"""One fully populated sample of each custom rig_msgs message, known to sender and receiver.

Every field gets a distinct, non-default value, so a field lost or swapped on the way shows.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _contact(wheelset: int, side: int, point: int) -> Any:
    from rig_msgs.msg import ContactState

    base = 100.0 * wheelset + 10.0 * side + point
    return ContactState(
        wheelset=wheelset,
        side=side,
        point=point,
        active=bool((wheelset + side + point) % 2 == 0),
        normal_force=370.0 + base,
        creep_force_longitudinal=-40.0 - base,
        creep_force_lateral=5.5 + base,
        spin_moment=0.012 + base,
        creepage_longitudinal=0.1 + base * 1e-3,
        creepage_lateral=-0.002 - base * 1e-3,
        spin_creepage=0.3 + base,
        adhesion_coefficient=0.11 + base * 1e-4,
        friction_coefficient=0.42 - base * 1e-4,
        lateral_position=0.003 + base * 1e-5,
        contact_angle=0.05 + base * 1e-4,
        rolling_radius=0.115 + base * 1e-6,
        semi_axis_a=0.0006 + base * 1e-7,
        semi_axis_b=0.0009 + base * 1e-7,
    )


def sample_messages() -> dict[str, Any]:
    """Topic name -> message instance, one per custom message type."""
    from rig_msgs.msg import (
        BrakeCommand,
        ContactStates,
        ExternalForce,
        FrictionCondition,
        RigState,
        StepTiming,
    )

    contacts = ContactStates(
        sequence=4242,
        contacts=[_contact(w, s, p) for w in range(2) for s in range(2) for p in range(3)],
    )
    contacts.header.stamp.sec = 12
    contacts.header.stamp.nanosec = 345_000_000
    contacts.header.frame_id = "rig"

    state = RigState(
        sequence=4242,
        sim_time=12.345,
        roller_surface_speed=np.array([1.544, 1.545, 1.546, 1.547]),
        wheelset_slip=np.array([0.21, 0.19]),
        wheelset_lateral=np.array([0.0031, -0.0025]),
        wheelset_yaw=np.array([0.0012, -0.0009]),
        friction_condition=np.array([1, 1, 0, 2], dtype=np.uint8),
        friction_set="rig_wet",
        healthy=True,
    )
    state.header.stamp.sec = 12
    state.header.stamp.nanosec = 345_000_000

    command = BrakeCommand(
        state_sequence=4241,
        enable=True,
        command_type=BrakeCommand.TYPE_TORQUE,
        torque=np.array([12.5, 13.75]),
        slip_reference=np.array([0.2, math.nan]),
        compute_time_ns=41_000,
    )

    timing = StepTiming(
        sequence=4242,
        steps=4,
        period_ns=1_000_000,
        frame_start_ns=9_000_000_001,
        deadline_ns=9_001_000_001,
        lateness_ns=-650_000,
        overrun=False,
        contact_ns=21_000,
        couplings_ns=8_000,
        mass_ns=3_000,
        integrator_ns=5_000,
        output_ns=11_000,
        total_ns=48_000,
    )

    friction = FrictionCondition(
        wheel=-1, condition=FrictionCondition.WET, parameter_set="rig_wet", slip_reference=0.2
    )
    force = ExternalForce(body="wheelset_front", force=np.array([0.0, 427.0, 0.0]), duration=0.1)

    return {
        "/contract_test/contacts": contacts,
        "/contract_test/state": state,
        "/contract_test/brake_command": command,
        "/contract_test/step_timing": timing,
        "/contract_test/friction_condition": friction,
        "/contract_test/external_force": force,
    }


def assert_same_message(expected: Any, got: Any, path: str = "") -> None:
    """Field-by-field comparison that treats NaN as equal to NaN and arrays by value."""
    if hasattr(expected, "get_fields_and_field_types"):
        assert type(expected) is type(got), f"{path}: type {type(got)} != {type(expected)}"
        for field in expected.get_fields_and_field_types():
            assert_same_message(getattr(expected, field), getattr(got, field), f"{path}.{field}")
        return
    if isinstance(expected, (list, tuple, np.ndarray)):
        assert len(expected) == len(got), f"{path}: length {len(got)} != {len(expected)}"
        for i, (e, g) in enumerate(zip(expected, got, strict=True)):
            assert_same_message(e, g, f"{path}[{i}]")
        return
    if isinstance(expected, float) and math.isnan(expected):
        assert math.isnan(got), f"{path}: {got} is not NaN"
        return
    assert expected == got, f"{path}: got {got!r}, expected {expected!r}"
