"""The suite's Fast DDS profile (``config/fastdds_profiles.xml``), applied before ``rclpy.init``.

Every node process of the suite calls :func:`use_project_profile` first, so ``ros2 run`` on a
full ROS install gets the same middleware settings as the project's scripts. A profile file
the user has chosen (either environment variable below, even empty) is left alone. The
settings matter only for Fast DDS (the default RMW of Jazzy); another RMW ignores them. Why
the profile exists: the file's comment and docs/rig_sim.md ("Acknowledgements").
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import MutableMapping
from pathlib import Path

#: The variables Fast DDS reads for its XML profile file (2.x name first; 3.x reads the second).
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
PROFILE_FILE = "fastdds_profiles.xml"


def project_profile_path() -> Path | None:
    """The installed profile (``share/rig_tools/config``), else the source tree's, else None."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    candidates: list[Path] = []
    with contextlib.suppress(PackageNotFoundError):  # not installed: the source tree's copy
        candidates.append(Path(get_package_share_directory("rig_tools")) / "config")
    candidates.append(Path(__file__).resolve().parents[1] / "config")
    for folder in candidates:
        path = folder / PROFILE_FILE
        if path.is_file():
            return path
    return None


def use_project_profile(environ: MutableMapping[str, str] | None = None) -> str:
    """Point Fast DDS at the project's profile unless a profile is chosen already.

    Returns what the process uses, for its log and status: ``"project: <path>"``,
    ``"user: <VARIABLE>=<value>"``, or ``"none: ..."`` when the project's file is missing.
    Call it before ``rclpy.init`` (Fast DDS reads the variable when it creates the first
    participant).
    """
    env = os.environ if environ is None else environ
    for name in PROFILE_VARIABLES:
        if name in env:
            return f"user: {name}={env[name]}"
    path = project_profile_path()
    if path is None:
        return f"none: {PROFILE_FILE} not found (Fast DDS defaults)"
    env[PROFILE_VARIABLES[0]] = str(path)
    return f"project: {path}"
