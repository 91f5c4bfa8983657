"""Install rig_tools as an ament_python package; scripts land in lib/rig_tools for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "rig_tools"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description=(
        "Timing monitor, recorder, replay and the rig command line."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # one line per executable, sorted by name
            "observers = rig_tools.observers:main",
            "recorder = rig_tools.recorder:main",
            "replay = rig_tools.replay:main",
            "rig = rig_tools.cli:main",
            "timing_monitor = rig_tools.timing_monitor:main",
        ],
    },
)
