"""
Test session set-up: keep DDS on this machine, on a domain of our own.

This runs before any test module is imported, so before rclpy is: the RMW reads
both variables when a context is initialised.
"""

import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
# A domain of this test run's own (1..100), unless the caller (.ci/run) chose one.
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
