"""dmp_otsa_ros.cli."""
