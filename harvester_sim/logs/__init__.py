"""Run logs: the MCAP writer of the node, reading logs back, the offline
NROM-versus-NFOM comparison and the replay onto ROS topics. Imports mcap (and rclpy for
writing and replay) only where used."""
from .reader import Log, read_log
from .writer import McapLogger

__all__ = ["Log", "McapLogger", "read_log"]
