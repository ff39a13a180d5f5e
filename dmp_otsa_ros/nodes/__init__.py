"""dmp_otsa_ros.nodes."""
