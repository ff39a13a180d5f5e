"""dmp_otsa_ros.tools: maintenance scripts (no ROS)."""
