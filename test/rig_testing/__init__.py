"""Test harness shared by every test directory of the workspace (not installed, test-only).

It gives each test run its own ``ROS_DOMAIN_ID`` (held by a lock file, so concurrent runs on one
machine never share a domain), keeps DDS discovery on localhost, starts node processes in their
own process groups and always stops them, and creates in-process nodes on a private rclpy context.
"""

from rig_testing.domain import DomainLease, lease_domain_id
from rig_testing.processes import NodeProcess, ProcessGroup, executable_path

__all__ = ["DomainLease", "NodeProcess", "ProcessGroup", "executable_path", "lease_domain_id"]
