"""The core library imports, every module of it, with ROS absent."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap


def test_core_imports_without_ros() -> None:
    # rclpy, rig_msgs and every ROS message module are made unimportable; the ROS paths go too.
    script = textwrap.dedent(
        """
        import importlib, pkgutil, sys
        BLOCKED = ("rclpy", "rig_msgs", "std_msgs", "sensor_msgs", "diagnostic_msgs",
                   "rosgraph_msgs", "builtin_interfaces", "ament_index_python", "rosbags")

        class Blocker:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"{name} is blocked: the core must not need ROS")
                return None

        sys.meta_path.insert(0, Blocker())
        import rig_core
        names = [m.name for m in pkgutil.walk_packages(rig_core.__path__, "rig_core.")]
        for name in names:
            importlib.import_module(name)
        print(len(names))
        """
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith(("AMENT", "COLCON", "ROS_"))}
    env["NUMBA_DISABLE_JIT"] = "1"  # import only; compiling is tested elsewhere
    result = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert int(result.stdout.strip().splitlines()[-1]) >= 1
