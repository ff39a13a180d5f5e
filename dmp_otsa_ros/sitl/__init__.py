"""ArduPilot Copter SITL: find and run it (:mod:`.process`), disturb it (:mod:`.gcs`), and
fly the landing graph on it (:mod:`.graph`, which needs rclpy; the others do not)."""

from .process import SitlNotFound, SitlProcess, find_binary, find_defaults, how_to_get_sitl

__all__ = ['SitlNotFound', 'SitlProcess', 'find_binary', 'find_defaults', 'how_to_get_sitl']
