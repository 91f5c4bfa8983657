"""A stand-in controller for the rig_tools tests: answers every /rig/state with a BrakeCommand
that carries the state's stamp and sequence and a torque that is a fixed function of the state."""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tools_frames as frames


def main() -> int:
    log = Path(sys.argv[1]) if len(sys.argv) > 1 else None
    from rclpy.experimental import EventsExecutor

    from rig_msgs.msg import BrakeCommand, RigState
    from rig_tools import contract

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = Node("tools_echo_controller")
    pub = node.create_publisher(
        BrakeCommand, contract.BRAKE_COMMAND, contract.writer_qos(contract.BRAKE_COMMAND)
    )
    published = [0]

    def on_state(state: Any) -> None:
        t0 = time.perf_counter_ns()
        cmd = BrakeCommand(state_sequence=state.sequence, enable=True,
                           command_type=BrakeCommand.TYPE_TORQUE,
                           torque=np.array(frames.command_torque(list(state.wheelset_slip))),
                           slip_reference=np.array([0.2, 0.2]))
        cmd.header.stamp = state.header.stamp
        cmd.compute_time_ns = time.perf_counter_ns() - t0
        pub.publish(cmd)
        published[0] += 1

    node.create_subscription(RigState, contract.RIG_STATE, on_state, contract.STREAM_QOS)
    matched = [False]

    def report_match() -> None:
        if not matched[0] and pub.get_subscription_count() > 0:
            matched[0] = True
            print(f"command publisher matched {pub.get_subscription_count()}", flush=True)

    node.create_timer(0.05, report_match)
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    finally:
        if log is not None:
            log.write_text(json.dumps({"published": published[0]}))
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
