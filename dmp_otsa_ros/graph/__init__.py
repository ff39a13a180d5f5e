"""
In-process graphs of the package's nodes: harnesses, not nodes and not commands.

:mod:`.sim_graph` builds planner_node, goal_tracker_node and dynamics_node with a
topic log in one ``rclpy.Context`` and one executor (:class:`~.sim_graph.SimGraph`);
``landing_sim``, the topic-level tests and the benchmarks use it, and
:mod:`dmp_otsa_ros.sitl.graph` builds the ArduPilot SITL graph on its pieces. It needs
rclpy; the ROS-free simulation loop it shares with the runner is :mod:`dmp_otsa_ros.sim.loop`.
"""
