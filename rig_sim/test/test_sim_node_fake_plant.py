"""The rig_sim node in-process on a private context, driven by a tiny fake plant.

These check the node's own logic (parameters, lockstep hand-over, command checks, stamps and
sequences, diagnostics) without the multibody model; the system tests in test/test_sim_*.py
run the real model in a real process.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rig_sim.sim_node import STATUS_NAME, RigSimNode
from sensor_msgs.msg import JointState

from rig_core.plant import N_CONTACT_FIELDS, N_CONTACT_SLOTS, FrameOutput, PlantInputs
from rig_msgs.msg import BrakeCommand, RigState
from rig_sim.config import ConfigError
from rig_tools import contract

I_SPIN = 0.28  # kg m^2
R0 = 0.115  # m


class FakeScenario:
    name = "fake"
    duration = 1.0

    def inputs_at(self, t: float) -> PlantInputs:
        return PlantInputs(roller_speed_setpoint=1.5)


class FakePlant:
    """Wheelsets spinning freely at v/r0, decelerated only by the brake torque (no contact)."""

    frame_period = 0.001
    step_size = 0.00025
    steps_per_frame = 4
    body_names = ("car_body", "wheelset_front", "wheelset_rear")
    friction_set_names = ("dry", "wet")
    nominal_wheel_radius = R0
    roller_radius = 0.2

    def __init__(self) -> None:
        self.seq = 0
        self.omega = np.full(2, 1.5 / R0)
        self.torque = np.zeros(2)

    def set_friction_set(self, wheel: int, name: str) -> None:
        pass

    def _out(self) -> FrameOutput:
        v = np.full(4, 1.5)
        return FrameOutput(
            sequence=self.seq,
            sim_time=self.seq * self.frame_period,
            wheelset_speed=self.omega.copy(),
            roller_speed=v / self.roller_radius,
            wheelset_torque=self.torque.copy(),
            roller_torque=np.zeros(4),
            roller_surface_speed=v,
            wheelset_slip=1.0 - self.omega * R0 / 1.5,
            wheelset_lateral=np.zeros(2),
            wheelset_yaw=np.zeros(2),
            contacts=np.zeros((N_CONTACT_SLOTS, N_CONTACT_FIELDS)),
            phase_ns={"contact": 1, "couplings": 2, "mass": 3, "integrator": 4, "output": 5},
        )

    def reset(self) -> FrameOutput:
        self.seq = 0
        return self._out()

    def advance(self, n_frames: int, inputs: PlantInputs) -> FrameOutput:
        self.torque = np.asarray(inputs.brake_torque, dtype=float).copy()
        self.omega = self.omega - self.torque / I_SPIN * self.frame_period * n_frames
        self.seq += n_frames
        return self._out()


def _factory(cfg: Any) -> tuple[FakePlant, FakeScenario]:
    return FakePlant(), FakeScenario()


@pytest.fixture
def context(domain_id: int) -> Any:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _node(context: Context, **params: Any) -> RigSimNode:
    node = RigSimNode(
        model_factory=_factory,
        scenario_names=("fake",),
        context=context,
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
    )
    return node


def test_bad_parameter_is_named_with_value_and_range(context: Context) -> None:
    node = _node(context, command_timeout=-1.0)
    try:
        with pytest.raises(ConfigError, match=r"command_timeout=-1\.0.*\[0\.001, 60\]"):
            node.configure()
    finally:
        node.destroy_node()
    node = _node(context, mode="turbo")
    try:
        with pytest.raises(ConfigError, match=r"mode='turbo'.*'realtime', 'fast', 'lockstep'"):
            node.configure()
    finally:
        node.destroy_node()


def test_lockstep_applies_each_answer_in_the_next_frame_and_counts_bad_commands(
    context: Context,
) -> None:
    sim = _node(
        context,
        scenario="fake",
        mode="lockstep",
        lockstep_timeout=2.0,
        duration=0.2,
        diagnostics_rate=20.0,
        max_brake_torque=50.0,
    )
    sim.configure()
    probe = Node("probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(sim)
    executor.add_node(probe)
    pub = probe.create_publisher(BrakeCommand, contract.BRAKE_COMMAND, contract.COMMAND_QOS)
    states: list[RigState] = []
    joints: list[JointState] = []
    diags: list[Any] = []

    def answer(msg: JointState) -> None:
        joints.append(msg)
        k = len(joints)
        cmd = BrakeCommand(enable=True, command_type=BrakeCommand.TYPE_TORQUE)
        cmd.header.stamp = msg.header.stamp
        # Torque k % 7 [N m]; every 50th answer is NaN (rejected: the last valid one stays).
        cmd.torque = np.array([math.nan if k % 50 == 0 else float(k % 7), 1.0])
        pub.publish(cmd)

    probe.create_subscription(JointState, contract.JOINT_STATES, answer, contract.STREAM_QOS)
    probe.create_subscription(RigState, contract.RIG_STATE, states.append, contract.STREAM_QOS)
    probe.create_subscription(
        DiagnosticArray,
        contract.DIAGNOSTICS,
        lambda m: diags.extend(s for s in m.status if s.name == STATUS_NAME),
        contract.COMMAND_QOS,
    )
    sim.activate()
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not (sim.finished.is_set() and len(states) >= 200):
            executor.spin_once(timeout_sec=0.01)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
    finally:
        sim.deactivate()
        executor.shutdown()
        probe.destroy_node()
        sim.destroy_node()
    assert sim.finished.is_set()
    assert [s.sequence for s in states] == list(range(1, 201))
    assert [s.header.stamp.nanosec for s in states] == [k * 1_000_000 for k in range(1, 201)]
    assert sim.lockstep_timeouts == 0
    # Frame k+1 applies the answer to frame k (NaN answers keep the previous torque).
    for k in range(1, 200):
        expected = (k - 1) % 7 if k % 50 == 0 else k % 7
        assert joints[k].effort[0] == expected, k
    assert sim.arbiter.rejected_total == 3  # answers 50, 100, 150 (200 came after the end)
    last = diags[-1]
    values = {kv.key: kv.value for kv in last.values}
    assert values["commands_rejected"] == "3"
    assert values["finished"] == "True"
