"""dmp_otsa_ros: precision quadrotor landing with DMP-OTSA on ROS 2 Jazzy."""

__version__ = '0.1.0'
