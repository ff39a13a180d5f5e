"""dmp_otsa_ros.core."""
