"""Preallocated plant messages of one output frame, filled from a ``FrameOutput``.

The loop thread reuses the same message objects every frame (publishing serializes them at
once), so a frame allocates no ROS message. Field semantics: docs/interfaces.md.
"""

from __future__ import annotations

import array

import numpy as np
from rig_tools.contract import FRAME_ID, JOINT_NAMES
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from rig_core.plant import (
    CONTACT_FIELDS,
    MAX_POINTS_PER_WHEEL,
    N_ROLLERS,
    N_WHEELSETS,
    FloatArray,
    FrameOutput,
)
from rig_msgs.msg import ContactState, ContactStates, RigState, StepTiming

_NS = 1_000_000_000
#: ContactState float fields, in the order of rig_core.plant.CONTACT_FIELDS after "active".
_CONTACT_FLOAT_FIELDS = CONTACT_FIELDS[1:]
_COL_ACTIVE = CONTACT_FIELDS.index("active")


def _set_stamp(header: object, ns: int) -> None:
    header.stamp.sec, header.stamp.nanosec = divmod(ns, _NS)  # type: ignore[attr-defined]


class FrameMessages:
    """Holds and fills the messages of one frame.

    Args:
        points_per_wheel: contact points reported per wheel (1 for the real-time model, 3 full).
    """

    def __init__(self, *, points_per_wheel: int) -> None:
        self.points_per_wheel = points_per_wheel
        self.joint_states = JointState()
        self.joint_states.header.frame_id = FRAME_ID
        self.joint_states.name = list(JOINT_NAMES)
        self.state = RigState()
        self.state.header.frame_id = FRAME_ID
        self.timing = StepTiming()
        self.timing.header.frame_id = FRAME_ID
        self.clock = Clock()
        self.contacts = ContactStates()
        self.contacts.header.frame_id = FRAME_ID
        self._slots: list[int] = []
        contacts: list[ContactState] = []
        for w in range(N_WHEELSETS):
            for s in range(2):
                for p in range(points_per_wheel):
                    self._slots.append((2 * w + s) * MAX_POINTS_PER_WHEEL + p)
                    contacts.append(ContactState(wheelset=w, side=s, point=p))
        self.contacts.contacts = contacts
        # Spin angles are integrated here (trapezoidal rule on the frame's speeds): the plant
        # contract reports speeds only.
        self.angle = np.zeros(N_WHEELSETS + N_ROLLERS)
        self._speed = np.zeros(N_WHEELSETS + N_ROLLERS)
        self._prev_speed = np.zeros(N_WHEELSETS + N_ROLLERS)
        self._friction = np.zeros(N_ROLLERS, dtype=np.uint8)

    def reset(self, out: FrameOutput) -> None:
        """Start the angle integration from the initial state ``out`` (angles 0)."""
        self.angle[:] = 0.0
        self._prev_speed[:N_WHEELSETS] = out.wheelset_speed
        self._prev_speed[N_WHEELSETS:] = out.roller_speed

    def fill(
        self,
        out: FrameOutput,
        *,
        stamp_ns: int,
        dt: float,
        friction: FloatArray | np.ndarray,
        friction_set: str,
    ) -> None:
        """Fill joint states and rig state of frame ``out`` (stamp = simulated frame time)."""
        speed = self._speed
        speed[:N_WHEELSETS] = out.wheelset_speed
        speed[N_WHEELSETS:] = out.roller_speed
        self.angle += 0.5 * dt * (speed + self._prev_speed)
        self._prev_speed[:] = speed

        js = self.joint_states
        _set_stamp(js.header, stamp_ns)
        js.position = array.array("d", self.angle.tolist())
        js.velocity = array.array("d", speed.tolist())
        js.effort = array.array("d", out.wheelset_torque.tolist() + out.roller_torque.tolist())

        st = self.state
        _set_stamp(st.header, stamp_ns)
        st.sequence = out.sequence
        st.sim_time = out.sim_time
        st.roller_surface_speed = np.asarray(out.roller_surface_speed, dtype=np.float64)
        st.wheelset_slip = np.asarray(out.wheelset_slip, dtype=np.float64)
        st.wheelset_lateral = np.asarray(out.wheelset_lateral, dtype=np.float64)
        st.wheelset_yaw = np.asarray(out.wheelset_yaw, dtype=np.float64)
        self._friction[:] = friction
        st.friction_condition = self._friction
        st.friction_set = friction_set
        st.healthy = bool(out.healthy)

    def fill_contacts(self, out: FrameOutput, *, stamp_ns: int) -> None:
        msg = self.contacts
        _set_stamp(msg.header, stamp_ns)
        msg.sequence = out.sequence
        table = out.contacts
        for contact, slot in zip(msg.contacts, self._slots, strict=True):
            row = table[slot].tolist()
            contact.active = row[_COL_ACTIVE] > 0.5
            for col, name in enumerate(_CONTACT_FLOAT_FIELDS, start=1):
                setattr(contact, name, row[col])

    def fill_clock(self, stamp_ns: int) -> None:
        self.clock.clock.sec, self.clock.clock.nanosec = divmod(stamp_ns, _NS)
