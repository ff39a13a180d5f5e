"""
The companion computer in ONE process: the ``companion`` executable.

    ros2 launch dmp_otsa_ros companion_process.launch.py [namespace:=uav1] \
        [executor:=single]

The same nodes (mavlink_bridge_node, planner_node, goal_tracker_node), parameter
files, topics and services as companion.launch.py, on one executor: one Python
interpreter to pay for instead of three. Each file is keyed by its node's name,
so each applies to its own node. The process gets no ``name`` (it would rename
all three nodes alike).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'dmp_otsa_ros'


def generate_launch_description():
    config = os.path.join(get_package_share_directory(PACKAGE), 'config')
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the vehicle (empty: none)'),
        DeclareLaunchArgument('executor', default_value='events',
                              description="'single', 'events' or 'multi' (rclpy executor)"),
        Node(package=PACKAGE, executable='companion', namespace=LaunchConfiguration('namespace'),
             output='screen', arguments=['--executor', LaunchConfiguration('executor')],
             parameters=[os.path.join(config, 'planner.yaml'),
                         os.path.join(config, 'tracker.yaml'),
                         os.path.join(config, 'bridge.yaml')]),
    ])
