"""dmp_otsa_ros.sim."""
