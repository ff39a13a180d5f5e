"""
The companion computer: planner_node, goal_tracker_node and mavlink_bridge_node.

    ros2 launch dmp_otsa_ros companion.launch.py [namespace:=uav1]

Each node reads its parameter file from the package's ``config/`` (planner.yaml,
tracker.yaml, bridge.yaml); override any of them with ``ros2 param set`` or by
editing a copy. Topics and services are relative, so ``namespace`` puts the
whole vehicle under ``/<namespace>/``.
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
    namespace = LaunchConfiguration('namespace')
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the vehicle (empty: none)'),
        Node(package=PACKAGE, executable='planner_node', name='planner_node',
             namespace=namespace, output='screen',
             parameters=[os.path.join(config, 'planner.yaml')]),
        Node(package=PACKAGE, executable='goal_tracker_node', name='goal_tracker_node',
             namespace=namespace, output='screen',
             parameters=[os.path.join(config, 'tracker.yaml')]),
        Node(package=PACKAGE, executable='mavlink_bridge_node', name='mavlink_bridge_node',
             namespace=namespace, output='screen',
             parameters=[os.path.join(config, 'bridge.yaml')]),
    ])
