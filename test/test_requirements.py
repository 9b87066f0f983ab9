"""`make test` runs on everything requirements.txt and requirements-dev.txt name: a
missing or too old package fails here instead of its tests being skipped in silence."""
from __future__ import annotations

import importlib.metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parent.parent


def requirements(name: str) -> list[Requirement]:
    out = []
    for line in (ROOT / name).read_text().splitlines():
        line = line.split("#")[0].strip()
        if line and not line.startswith("-"):
            out.append(Requirement(line))
    return out


@pytest.mark.parametrize("name", ["requirements.txt", "requirements-dev.txt"])
def test_every_requirement_is_installed(name):
    for req in requirements(name):
        try:
            version = importlib.metadata.version(req.name)
        except importlib.metadata.PackageNotFoundError:
            pytest.fail(f"{req.name} ({name}) is not installed: make test installs it")
        assert req.specifier.contains(version, prereleases=True), (req, version)


def test_the_modules_the_log_tests_need_import():
    import mcap.writer  # noqa: F401
    import mcap_ros2.decoder  # noqa: F401
    import rclpy  # noqa: F401
    import rosbags.rosbag2  # noqa: F401
