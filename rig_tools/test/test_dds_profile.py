"""The suite's Fast DDS profile: who chooses it, what it sets, and that Fast DDS accepts it."""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from rig_tools.dds_profile import (
    PROFILE_FILE,
    PROFILE_VARIABLES,
    project_profile_path,
    use_project_profile,
)

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_the_project_profile_is_used_when_no_profile_is_chosen() -> None:
    env: dict[str, str] = {"ROS_DOMAIN_ID": "7"}
    used = use_project_profile(env)
    path = project_profile_path()
    assert path is not None and path.name == PROFILE_FILE and path.is_file()
    assert used == f"project: {path}"
    assert env[PROFILE_VARIABLES[0]] == str(path)
    assert PROFILE_VARIABLES[1] not in env


@pytest.mark.parametrize("name", PROFILE_VARIABLES)
@pytest.mark.parametrize("value", ["/lab/my_profiles.xml", ""])
def test_a_profile_the_user_chose_is_left_alone(name: str, value: str) -> None:
    env = {name: value}
    assert use_project_profile(env) == f"user: {name}={value}"
    assert env == {name: value}


def test_the_profile_sets_the_default_writer_acknowledgement_cadence() -> None:
    """The two writer settings the file exists for (docs/rig_sim.md, "Acknowledgements")."""
    path = project_profile_path()
    assert path is not None
    writers = ET.parse(path).getroot().findall("f:profiles/f:data_writer", NS)
    assert len(writers) == 1 and writers[0].get("is_default_profile") == "true"
    writer = writers[0]
    assert writer.findtext("f:qos/f:disable_heartbeat_piggyback", namespaces=NS) == "true"
    period = writer.find("f:times/f:heartbeatPeriod", NS)
    assert period is not None
    seconds = int(period.findtext("f:sec", namespaces=NS)) + 1e-9 * int(
        period.findtext("f:nanosec", namespaces=NS)
    )
    # Short enough that a 1 kHz stream is acknowledged in steps of at most a few hundred
    # samples, long enough that a lagging reader is not asked to catch up all the time.
    assert 0.05 <= seconds <= 0.25


_MAKE_A_WRITER = """
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("dds_profile_check")
node.create_publisher(String, "dds_profile_check", 10).publish(String(data="x"))
node.destroy_node()
rclpy.shutdown()
print("writer made")
"""


def _writer_process_output(profile: Path) -> str:
    env = {k: v for k, v in os.environ.items() if k not in PROFILE_VARIABLES}
    env[PROFILE_VARIABLES[0]] = str(profile)
    done = subprocess.run(
        [sys.executable, "-c", _MAKE_A_WRITER],
        env=env, capture_output=True, text=True, timeout=60, check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "writer made" in done.stdout
    return done.stdout + done.stderr  # Fast DDS logs its XML errors to stdout


def test_fast_dds_parses_the_profile_without_an_error(tmp_path: Path) -> None:
    path = project_profile_path()
    assert path is not None
    assert "XMLPARSER" not in _writer_process_output(path)
    # ...and it would say so: the same file with a misspelt element.
    broken = tmp_path / "broken.xml"
    broken.write_text(path.read_text().replace("_piggyback>", "_piggybakk>"))
    assert "XMLPARSER" in _writer_process_output(broken)
