"""
The simulated graph: planner_node, goal_tracker_node and dynamics_node.

    ros2 launch dmp_otsa_ros sim.launch.py [scenario:=ivc_moving_goal] \
        [use_sim_time:=true] [namespace:=uav1]

dynamics_node stands in for the airframe and the pad (config/dynamics.yaml, the
scenario overrides its ``scenario`` parameter). With ``use_sim_time:=true``
dynamics_node publishes ``/clock`` and every node runs on simulated time. Start
the maneuver with ``ros2 service call planner/start std_srvs/srv/Trigger`` (or set
``trigger: "radius"`` in planner.yaml).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

PACKAGE = 'dmp_otsa_ros'


def generate_launch_description():
    config = os.path.join(get_package_share_directory(PACKAGE), 'config')
    namespace = LaunchConfiguration('namespace')
    sim_time = ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the vehicle (empty: none)'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='dynamics_node publishes /clock; all nodes use it'),
        DeclareLaunchArgument('scenario', default_value='ivb_impulse',
                              description='a scenario name in config/scenarios/ or a path'),
        Node(package=PACKAGE, executable='planner_node', name='planner_node',
             namespace=namespace, output='screen',
             parameters=[os.path.join(config, 'planner.yaml'), {'use_sim_time': sim_time}]),
        Node(package=PACKAGE, executable='goal_tracker_node', name='goal_tracker_node',
             namespace=namespace, output='screen',
             parameters=[os.path.join(config, 'tracker.yaml'), {'use_sim_time': sim_time}]),
        Node(package=PACKAGE, executable='dynamics_node', name='dynamics_node',
             namespace=namespace, output='screen',
             parameters=[os.path.join(config, 'dynamics.yaml'),
                         {'scenario': LaunchConfiguration('scenario'),
                          'publish_clock': sim_time}]),   # it owns simulated time
    ])
