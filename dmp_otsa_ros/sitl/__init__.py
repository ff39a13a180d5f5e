"""
ArduPilot Copter SITL: find, run, disturb it and fly the landing graph on it.

:mod:`.process` finds and runs the binary, :mod:`.gcs` is a ground-station link for
disturbances and a pilot; both are ROS-free. :mod:`.graph` flies the landing graph
on it (it needs rclpy).
"""

from .process import SitlNotFound, SitlProcess, find_binary, find_defaults, how_to_get_sitl

__all__ = ['SitlNotFound', 'SitlProcess', 'find_binary', 'find_defaults', 'how_to_get_sitl']
