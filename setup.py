"""harvester_sim: installable with pip (the .venv route) and with colcon (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "harvester_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    description="Live piezoelectric harvester on a flutter-prone aerofoil (ROS 2 Jazzy)",
    license="Apache-2.0",
    python_requires=">=3.10",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    package_data={f"{PACKAGE}.data": ["*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.json")),
    ],
    install_requires=["numpy", "scipy", "mcap", "mcap-ros2-support", "pyyaml", "matplotlib"],
    extras_require={"fast": ["numba"], "dask": ["dask[distributed]"], "view": ["foxglove-sdk"],
                    "test": ["pytest", "rosbags"]},
    zip_safe=True,
    entry_points={
        "console_scripts": [
            "harvester-sim = harvester_sim.cli.main:main",
            # `ros2 run harvester_sim sim` (installed under lib/harvester_sim by colcon)
            "sim = harvester_sim.ros.node:main",
        ],
    },
)
