"""
The bridge's vehicle-status topics: names, types, QoS and message builders.

=========================  ===============  ==================================================
topic                      type             meaning (published on change and at 1 Hz)
=========================  ===============  ==================================================
``vehicle/mode``           std_msgs/String  ArduPilot Copter mode name (``GUIDED``, ``LOITER``,
                                            ``LAND``, ...), ``NO_LINK`` while no autopilot
                                            heartbeat is heard. The planner aborts a landing
                                            when it is not ``GUIDED`` (pilot take-over).
``vehicle/armed``          std_msgs/Bool    motors armed (HEARTBEAT base_mode)
``vehicle/landed_state``   std_msgs/String  EXTENDED_SYS_STATE: ``UNDEFINED``, ``ON_GROUND``,
                                            ``IN_AIR``, ``TAKEOFF``, ``LANDING``
``vehicle/link``           std_msgs/Bool    autopilot heartbeats heard within ``link_timeout``
``vehicle/guided``         std_msgs/Bool    the bridge forwards ``planner/setpoint`` now, or
                                            will forward the next maneuver's: setpoint gate
                                            READY or FORWARDING (docs/setpoint_gate.md).
                                            False after an interruption (pilot take-over,
                                            link loss, watchdog, a procedure) until a new
                                            maneuver or a take-off. A planner should abort a
                                            landing when it is false.
``vehicle/event``          std_msgs/String  one line per bridge event (link lost, refused
                                            COMMAND_ACK by MAV_RESULT name, watchdog hold,
                                            clamped/refused setpoint), ``LEVEL: text``
=========================  ===============  ==================================================

States are published with :data:`dmp_otsa_ros.ros.qos.STATE_PUB_QOS` (reliable,
transient-local: a late joiner gets the current value); subscribe with
``STATE_SUB_QOS``. ``vehicle/event`` is reliable and volatile (``TELEMETRY_QOS``).
"""

from __future__ import annotations

from std_msgs.msg import Bool, String

from dmp_otsa_ros.ros import qos

__all__ = ['STATUS_TOPICS', 'EVENT_TOPIC', 'EVENT_QOS', 'status_messages', 'event_message']

#: topic -> message type of every status topic (all published with STATE_PUB_QOS).
STATUS_TOPICS = {
    'vehicle/mode': String,
    'vehicle/armed': Bool,
    'vehicle/landed_state': String,
    'vehicle/link': Bool,
    'vehicle/guided': Bool,
}
EVENT_TOPIC = 'vehicle/event'
EVENT_QOS = qos.TELEMETRY_QOS


def status_messages(status) -> dict:
    """``{topic: message}`` of a :class:`dmp_otsa_ros.mavlink.bridge.VehicleStatus`."""
    return {
        'vehicle/mode': String(data=str(status.mode)),
        'vehicle/armed': Bool(data=bool(status.armed)),
        'vehicle/landed_state': String(data=str(status.landed_state)),
        'vehicle/link': Bool(data=bool(status.link)),
        'vehicle/guided': Bool(data=bool(status.guided)),
    }


def event_message(level: str, text: str) -> String:
    """Build the ``vehicle/event`` line of one bridge event."""
    return String(data=f'{level.upper()}: {text}')
