"""rig_sim refuses bad parameters before it publishes anything (real processes over DDS)."""

from __future__ import annotations

from typing import Any

import pytest
from rig_sim.probe import PlantProbe

pytestmark = pytest.mark.system


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("mode:=turbo", ["mode='turbo'", "'realtime', 'fast', 'lockstep'"]),
        ("command_timeout:=-0.5", ["command_timeout=-0.5", "[0.001, 60]"]),
        ("contact_rate_divider:=0", ["contact_rate_divider=0", "[1, 10000]"]),
        ("scenario:=no_such_scenario", ["scenario='no_such_scenario'", "braking"]),
        ("max_brake_torque:=0.0", ["max_brake_torque=0.0", "(0, 10000]"]),
        ("realtime_priority:=100", ["realtime_priority=100", "[0, 99]"]),
        ("spin_margin:=0.002", ["spin_margin=0.002", "[0, 0.001]"]),
        ("spin_margin:=0.001", ["spin_margin=0.001", "below frame_period=0.001"]),
    ],
)
def test_bad_parameter_stops_the_node_before_it_publishes(
    processes: Any, ros: Any, override: str, expected: list[str]
) -> None:
    probe = PlantProbe(ros.node("params_probe"))
    proc = processes.start_node("rig_sim", "rig_sim_node", ros_args=["-p", override])
    code = proc.wait(30.0)
    ros.spin_for(0.3)
    output = proc.output()
    assert code == 2, f"exit code {code}, output:\n{output}"
    for text in expected:
        assert text in output, f"{text!r} not in the error:\n{output}"
    assert len(probe.state) == 0 and len(probe.joints) == 0 and len(probe.status) == 0
