"""ament_python package quadftc_ros.

Dependencies are declared twice, once per install route:
* colcon on a ROS 2 Jazzy machine: package.xml (rosdep keys); install_requires lists nothing
  that ROS already provides, so pip never pulls a second rclpy.
* PyPI (no ROS install): the extras below, e.g. pip install -e ".[ros,analysis,test]".
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "quadftc_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    description="Lyapunov-based fault tolerant control of a quadrotor as a ROS 2 package",
    license="Apache-2.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + PACKAGE + "/config/studies", glob("config/studies/*.yaml")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.py")),
    ],
    python_requires=">=3.10",
    install_requires=["setuptools", "PyYAML>=5.4"],
    extras_require={
        # ROS 2 Jazzy from its PyPI wheels (real rclpy and Fast DDS), for machines without ROS.
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        # mcap: reads a killed recorder's MCAP (no footer) for `quadftc bag reindex`.
        "analysis": ["numpy>=1.23", "matplotlib>=3.6", "rosbags>=0.10", "mcap>=1.1"],
        # pytest-xdist: the suite runs on two workers (ROS tests spend much of their time waiting)
        "test": ["pytest>=7", "pytest-xdist>=3.5", "ruff>=0.6"],
        # the live view in a browser (rerun's web viewer ships inside its wheel: no network needed)
        "live": ["rerun-sdk>=0.24"],
        # the batch engine (numba), Monte Carlo studies (Parquet) and Dask for more than one machine
        "batch": ["numpy>=1.23", "numba>=0.59", "pyarrow>=14", "dask[distributed]>=2024.1"],
        # colcon from PyPI, to build this package as a ROS workspace would (tested).
        "colcon": [
            "colcon-core",
            "colcon-ros",
            "colcon-python-setup-py",
            "colcon-package-information",
            "colcon-library-path",
            "colcon-bash",
            "ros-jazzy-ament-package",
        ],
    },
    zip_safe=True,
    entry_points={
        "console_scripts": [
            "plant = quadftc_ros.nodes.plant:main",
            "controller = quadftc_ros.nodes.controller:main",
            "fault_injector = quadftc_ros.nodes.fault_injector:main",
            "recorder = quadftc_ros.nodes.recorder:main",
            "qball_mapper = quadftc_ros.nodes.qball_mapper:main",
            "fault_detector = quadftc_ros.nodes.fault_detector:main",
            "composed = quadftc_ros.nodes.composed:main",
            "viewer = quadftc_ros.nodes.viewer:main",
            "views = quadftc_ros.nodes.views:main",
            "quadftc = quadftc_ros.cli:main",
        ],
    },
)
