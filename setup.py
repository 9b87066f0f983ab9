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
    # ROS 2 (rclpy, the message packages) comes from ROS or from requirements.txt's
    # pinned Jazzy wheels, not from here; numba is optional (numpy fallbacks), [fast]
    install_requires=["numpy>=1.24", "scipy>=1.10", "mcap>=1.1", "mcap-ros2-support>=0.5",
                      "pyyaml>=6", "matplotlib>=3.7"],
    extras_require={"fast": ["numba>=0.59"], "dask": ["dask[distributed]>=2024.1"],
                    "view": ["foxglove-sdk>=0.30"],
                    "test": ["pytest>=7", "hypothesis>=6.100", "rosbags>=0.9"]},
    zip_safe=True,
    entry_points={
        "console_scripts": [
            "harvester-sim = harvester_sim.cli.main:main",
            # `ros2 run harvester_sim sim` (installed under lib/harvester_sim by colcon)
            "sim = harvester_sim.ros.node:main",
            "mppt = harvester_sim.ros.mppt:main",    # `ros2 run harvester_sim mppt`
            "flap_damper = harvester_sim.ros.flap_damper:main",  # `ros2 run harvester_sim flap_damper`
        ],
    },
)
