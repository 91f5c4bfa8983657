"""Launch the SIL suite on a machine with a full ROS 2 install: the same nodes as ``rig up``.

    ros2 launch rig_tools rig_suite.launch.py scenario:=braking mode:=realtime run_dir:=/tmp/run

The process list and the per-node overrides come from ``rig_tools.suite``, as for ``rig up``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from rig_tools.suite import SUITE, node_overrides, process_parameters, suite_params_file


def generate_launch_description() -> LaunchDescription:
    arguments = {
        "scenario": ("braking", "built-in scenario of rig_core (rig scenarios)"),
        "mode": ("realtime", "realtime, fast or lockstep"),
        "variant": ("realtime", "model variant: realtime or full"),
        "duration": ("8.0", "simulated seconds"),
        "run_dir": ("/tmp/rig_run", "folder for the bag and the timing summary"),
        "params_file": (str(suite_params_file()), "suite parameter file"),
    }
    declared = [
        DeclareLaunchArgument(name, default_value=default, description=text)
        for name, (default, text) in arguments.items()
    ]
    config = {name: LaunchConfiguration(name) for name in arguments}
    overrides = node_overrides(
        scenario=config["scenario"],
        mode=config["mode"],
        variant=config["variant"],
        duration=config["duration"],
        run_dir=config["run_dir"],
    )
    processes = [
        Node(
            package=process.package,
            executable=process.executable,
            name=process.node_name,  # None for the observers: their nodes keep their names
            parameters=[config["params_file"], process_parameters(process, overrides)],
            output="screen",
        )
        for process in SUITE
    ]
    return LaunchDescription([*declared, *processes])
