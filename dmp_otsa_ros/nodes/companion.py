"""
companion: mavlink_bridge_node, planner_node and goal_tracker_node in one process.

What a component container does in C++: the three nodes of the companion computer
share one interpreter, one rclpy context and one executor, so the computer pays
for one Python process and one wait loop instead of three. Each node keeps its
name, parameters, topics and services; a parameter file keyed by node name
applies to that node only (``/**`` to all)::

    companion --ros-args --params-file config/planner.yaml \
        --params-file config/tracker.yaml --params-file config/bridge.yaml

``--executor {single,events,multi}`` (before ``--ros-args``) picks the executor
(:func:`dmp_otsa_ros.ros.spin.run_node`); the default here is ``events``
(rclpy.experimental.EventsExecutor): measured in benchmarks/README.md, it is the one
that holds the 100 Hz loop on a third of a core. Exit status 1 if a node refuses to start
(the others are not started), 2 if a callback of any node raised (planner_node's
safe stop runs first).
"""

from __future__ import annotations

import sys

from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
from dmp_otsa_ros.nodes.mavlink_bridge_node import MavlinkBridgeNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros.spin import run_node

#: the nodes, in the order they are built (the bridge first: it may refuse its link)
NODES = (MavlinkBridgeNode, PlannerNode, GoalTrackerNode)


def build_nodes(classes=NODES, **kwargs) -> list:
    """Build one node of each class (``kwargs`` to each); destroy those built if one refuses."""
    built = []
    try:
        for cls in classes:
            built.append(cls(**kwargs))
    except BaseException:
        for node in built:
            node.destroy_node()
        raise
    return built


def main(args=None):
    """Run the three nodes on one executor until shutdown; exit status 1 or 2 as each node's."""
    return run_node(build_nodes, 'companion', args,
                    refusals=(ValueError, RuntimeError, OSError), executor='events')


if __name__ == '__main__':
    sys.exit(main())
