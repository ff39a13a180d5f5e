"""
goal_tracker_node's parameter table (ROS-free).

:data:`SPECS` is every parameter goal_tracker_node declares: the filter's
(:data:`dmp_otsa_ros.core.tracking.TRACKER_PARAM_SPECS`) and the node's own
(:data:`NODE_SPECS`). ``config/tracker.yaml`` repeats the defaults, and
``docs/nodes.md`` is generated from this table (``python -m dmp_otsa_ros.tools.gen_docs``).
"""

from __future__ import annotations

from dmp_otsa_ros.core.frames import GOAL_CHILD_FRAME, WORLD_FRAME
from dmp_otsa_ros.core.params import ParamSpec
from dmp_otsa_ros.core.tracking import TRACKER_PARAM_SPECS

__all__ = ['NODE_SPECS', 'SPECS']

NODE_SPECS = (
    ParamSpec('publish_rate_hz', 50.0, 'float', 'rate of goal/odometry', 1.0, 1000.0,
              unit='Hz'),
    ParamSpec('frame_id', WORLD_FRAME, 'string',
              'the frame goal/pose must be in, and the header frame of goal/odometry'),
    ParamSpec('child_frame_id', GOAL_CHILD_FRAME, 'string',
              'child frame of goal/odometry (the pad frame; the twist is expressed in it)'),
)
SPECS = tuple(TRACKER_PARAM_SPECS.values()) + NODE_SPECS
