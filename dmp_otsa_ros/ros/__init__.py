"""dmp_otsa_ros.ros."""
