"""rig_sim's fast and lockstep modes, and a numerical fault (real processes over DDS)."""

from __future__ import annotations

import signal
import time
from typing import Any

import numpy as np
import pytest
from rig_sim.probe import PlantProbe, stamp_ns

from rig_msgs.msg import BrakeCommand, RigState
from rig_msgs.srv import ApplyForce
from rig_tools import contract

pytestmark = pytest.mark.system

PERIOD_NS = 1_000_000


def test_fast_mode_publishes_clock_faster_than_real_time_then_a_fault_stops_it(
    processes: Any, ros: Any
) -> None:
    node = ros.node("sim_fast_probe")
    probe = PlantProbe(node, clock=True)
    sim = processes.start_node(
        "rig_sim",
        "rig_sim_node",
        ros_args=["-p", "mode:=fast", "-p", "diagnostics_rate:=10.0", "-p", "stream_depth:=1000"],
    )
    assert ros.spin_until(lambda: len(probe.clock) > 10, 30.0), sim.output()
    i0, t0 = len(probe.clock) - 1, time.monotonic()
    ros.spin_until(lambda: time.monotonic() - t0 > 2.0, 5.0)
    clocks = probe.clock.messages
    sim_ns = [contract.stamp_to_ns(c.clock) for c in clocks]
    assert np.all(np.diff(sim_ns) > 0), "/clock must be monotonic"
    # Faster than real time: simulated time advanced more than the wall time it took
    # (receipt times of the same two /clock messages).
    sim_span = (sim_ns[-1] - sim_ns[i0]) * 1e-9
    wall_span = (probe.clock.received_ns[-1] - probe.clock.received_ns[i0]) * 1e-9
    assert sim_span > wall_span, (sim_span, wall_span)
    assert probe.state.messages and all(
        stamp_ns(s) == s.sequence * PERIOD_NS for s in probe.state.messages
    )

    # A runaway external force: the model's fault guard stops the integration -> ERROR.
    client = node.create_client(ApplyForce, "/rig_sim/apply_force")
    assert client.wait_for_service(timeout_sec=10.0)
    bad = client.call_async(ApplyForce.Request(body="no_such_body", force=[0.0, 0.0, 1.0]))
    assert ros.spin_until(bad.done, 10.0)
    assert not bad.result().success and "no_such_body" in bad.result().message
    future = client.call_async(
        ApplyForce.Request(body="wheelset_front", force=[0.0, 0.0, -1.0e6], duration=1.0)
    )
    assert ros.spin_until(future.done, 10.0)
    assert future.result().success, future.result().message
    assert ros.spin_until(lambda: probe.last_level() == 2, 10.0), probe.last_values()
    assert "integration stopped" in probe.status.messages[-1].message
    # The probe may lag behind a fast run: wait for the frame that carries the fault.
    assert ros.spin_until(lambda: probe.state.messages[-1].healthy is False, 20.0)
    n = len(probe.state)
    ros.spin_for(0.5)
    assert len(probe.state) == n, "frames published after the fault"
    assert sim.alive()
    assert sim.stop(signal.SIGINT) == 0


def _lockstep_run(
    processes: Any, ros: Any, name: str, lag: int, spin: float = 0.0
) -> tuple[list[Any], dict[str, str]]:
    """A 0.4 s lockstep run; an in-process controller answers each state with a slip law.

    spin: the sim's lockstep_spin (poll for the answer before blocking) [s].
    """
    node = ros.node(f"lockstep_{name}")
    probe = PlantProbe(node)
    pub = node.create_publisher(BrakeCommand, contract.BRAKE_COMMAND, contract.COMMAND_QOS)

    def answer(msg: RigState) -> None:
        slip = np.asarray(msg.wheelset_slip)
        # A deterministic function of the state: feedforward plus proportional slip feedback.
        torque = np.clip(6.0 + 400.0 * (0.002 - slip), 0.0, 20.0)
        cmd = BrakeCommand(
            enable=True,
            command_type=BrakeCommand.TYPE_TORQUE,
            state_sequence=msg.sequence,
            torque=torque,
        )
        cmd.header.stamp = msg.header.stamp
        pub.publish(cmd)

    node.create_subscription(RigState, contract.RIG_STATE, answer, contract.STREAM_QOS)
    sim = processes.start_node(
        "rig_sim",
        "rig_sim_node",
        name=f"rig_sim_{name}",
        ros_args=[
            "-p", "mode:=lockstep",
            "-p", "duration:=0.4",
            "-p", "exit_when_done:=true",
            "-p", "lockstep_timeout:=5.0",
            "-p", f"lockstep_lag:={lag}",
            "-p", f"lockstep_spin:={spin!r}",
        ],
    )
    assert ros.spin_until(lambda: probe.last_values().get("finished") == "True", 90.0), (
        sim.output()
    )
    assert ros.spin_until(lambda: len(probe.joints) >= 400, 10.0)
    assert sim.wait(10.0) == 0
    ros.executor.remove_node(node)
    return probe.joints.messages, probe.last_values()


@pytest.mark.parametrize("lag", [0, 1])
def test_lockstep_runs_are_identical(processes: Any, ros: Any, lag: int) -> None:
    """Two runs, same controller: bit-identical joint states (lag 1: pipelined answers).

    The second run polls for each answer before blocking (lockstep_spin), the first blocks at
    once: a different timing of every wait, the same result.
    """
    runs = [
        _lockstep_run(processes, ros, f"{name}{lag}", lag, spin)
        for name, spin in (("a", 0.0), ("b", 0.0005))
    ]
    for joints, values in runs:
        assert values["lockstep_timeouts"] == "0"
        assert [stamp_ns(m) for m in joints] == [k * PERIOD_NS for k in range(1, 401)]
        assert joints[-1].effort[0] > 0.0  # the controller's torque was applied
    (a, _), (b, _) = runs
    for ma, mb in zip(a, b, strict=True):
        assert list(ma.position) == list(mb.position)
        assert list(ma.velocity) == list(mb.velocity)
        assert list(ma.effort) == list(mb.effort)
