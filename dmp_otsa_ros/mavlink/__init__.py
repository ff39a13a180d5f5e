"""dmp_otsa_ros.mavlink."""
