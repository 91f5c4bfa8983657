"""Install rig_brake as an ament_python package; scripts land in lib/rig_brake for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "rig_brake"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description=(
        "PI slip brake controller node, closing the loop over the rig_msgs topics."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "brake_controller = rig_brake.brake_controller:main",
        ],
    },
)
