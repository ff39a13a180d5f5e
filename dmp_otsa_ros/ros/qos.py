"""
QoS profiles of every topic of the graph, defined once.

Reliability and durability decide whether a publisher and a subscription
connect at all (queue depth does not):

* a BEST_EFFORT subscription receives from BEST_EFFORT *and* RELIABLE publishers;
  a RELIABLE subscription receives *nothing* from a BEST_EFFORT publisher;
* a VOLATILE subscription receives from VOLATILE *and* TRANSIENT_LOCAL
  publishers (without the stored history); a TRANSIENT_LOCAL subscription
  receives nothing from a VOLATILE publisher.

So every subscription here asks for the weakest policy that still does its job,
and every publisher offers at least what its subscriptions ask for.

=====================  ========================  ======================  =====================
topic                  type                      publisher profile       subscription profile
=====================  ========================  ======================  =====================
``vehicle/odometry``   nav_msgs/Odometry         :data:`SENSOR_QOS`      :data:`SENSOR_QOS`
``goal/pose``          geometry_msgs/PoseStamped :data:`SENSOR_QOS`      :data:`POSE_SUB_QOS`
``goal/odometry``      nav_msgs/Odometry         :data:`SENSOR_QOS`      :data:`SENSOR_QOS`
``planner/setpoint``   MultiDOFJointTrajectory   :data:`SETPOINT_QOS`    :data:`SETPOINT_QOS`
``planner/state``      std_msgs/String           :data:`STATE_PUB_QOS`   :data:`STATE_SUB_QOS`
``planner/phase``      std_msgs/Float64          :data:`TELEMETRY_QOS`   :data:`TELEMETRY_QOS`
``planner/tau``        std_msgs/Float64          :data:`TELEMETRY_QOS`   :data:`TELEMETRY_QOS`
``vehicle/mode``       std_msgs/String           :data:`STATE_PUB_QOS`   :data:`STATE_SUB_QOS`
=====================  ========================  ======================  =====================

(``TOPIC_QOS`` holds the same table as a dict.) Sensor streams are best-effort,
depth 1: only the newest sample matters and a lost one is replaced one period
later. planner_node reads its two odometry streams at its tick, not per message
(:mod:`dmp_otsa_ros.ros.polled`), with :data:`POLLED_SENSOR_QOS`: the same
policies, depth 10, so every message that arrived since the last tick is checked.
Setpoints and states are reliable. States are published transient-local
(a node that joins late gets the current state at once) but subscribed
volatile, so a plain ``ros2 topic pub`` of a mode still connects.
"""

from __future__ import annotations

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,
                       ReliabilityPolicy)

__all__ = [
    'SENSOR_QOS', 'POLLED_SENSOR_QOS', 'POSE_SUB_QOS', 'SETPOINT_QOS', 'STATE_PUB_QOS',
    'STATE_SUB_QOS', 'TELEMETRY_QOS', 'TOPIC_QOS',
]

#: Sensor streams (odometry, pad poses), publishers and subscriptions:
#: best-effort, keep last 1, volatile. Matches any publisher.
SENSOR_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    durability=DurabilityPolicy.VOLATILE,
)

#: planner_node's odometry subscriptions, read at its tick (:mod:`dmp_otsa_ros.ros.polled`):
#: SENSOR_QOS with keep last 10, so the messages of several ticks (100 ms of the
#: 100 Hz goal/odometry) wait in order to be checked one by one. Depth does not
#: affect matching.
POLLED_SENSOR_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.VOLATILE,
)

#: The goal tracker's ``goal/pose`` subscription: best-effort (matches any
#: mocap driver) but keep last 10, so a burst of poses that arrives while the
#: executor is busy is filtered in order instead of dropped.
POSE_SUB_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.VOLATILE,
)

#: ``planner/setpoint``: reliable, keep last 10, volatile (a subscriber that
#: only wants the newest may use depth 1; depth does not affect matching).
SETPOINT_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.VOLATILE,
)

#: Publishers of states (``planner/state``, ``vehicle/mode``): reliable,
#: transient-local, keep last 1 -- a late joiner gets the current value.
STATE_PUB_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: Subscriptions to states: reliable, volatile, keep last 10 -- connects to
#: transient-local and volatile publishers alike.
STATE_SUB_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.VOLATILE,
)

#: ``planner/phase``, ``planner/tau``: reliable, keep last 10, volatile.
TELEMETRY_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.VOLATILE,
)

#: topic (relative name) -> (publisher profile, subscription profile)
TOPIC_QOS = {
    'vehicle/odometry': (SENSOR_QOS, SENSOR_QOS),
    'goal/pose': (SENSOR_QOS, POSE_SUB_QOS),
    'goal/odometry': (SENSOR_QOS, SENSOR_QOS),
    'planner/setpoint': (SETPOINT_QOS, SETPOINT_QOS),
    'planner/state': (STATE_PUB_QOS, STATE_SUB_QOS),
    'planner/phase': (TELEMETRY_QOS, TELEMETRY_QOS),
    'planner/tau': (TELEMETRY_QOS, TELEMETRY_QOS),
    'vehicle/mode': (STATE_PUB_QOS, STATE_SUB_QOS),
    'vehicle/guided': (STATE_PUB_QOS, STATE_SUB_QOS),
    'vehicle/armed': (STATE_PUB_QOS, STATE_SUB_QOS),
    'vehicle/landed_state': (STATE_PUB_QOS, STATE_SUB_QOS),
    'vehicle/link': (STATE_PUB_QOS, STATE_SUB_QOS),
    'vehicle/event': (TELEMETRY_QOS, TELEMETRY_QOS),
    'vehicle/mocap_pose': (SENSOR_QOS, SENSOR_QOS),
}
