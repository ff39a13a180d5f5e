"""
flight_recorder: every topic of the graph into one MCAP file, CDR with the ROS 2 schemas.

The same file ``ros2 bag record -s mcap`` writes: the ``ros2`` profile, one
``ros2msg`` schema per message type (the ``.msg`` definition with its
dependencies, as rosbag2 stores it), one ``cdr`` channel per topic, the messages
exactly as they came over DDS (subscriptions with ``raw=True``: no
deserialisation, nothing re-encoded). ``ros2 bag info run.mcap``, Foxglove,
PlotJuggler and the ``mcap`` CLI open it; in Python, ``mcap_ros2.reader`` reads it.

What is recorded: the package's topics (:data:`TOPICS`, subscribed at start so
nothing of a short run is missed), and, with ``discover`` (default), every other
topic that appears on the graph (looked up once a second, wall time). Each
subscription copies the reliability and durability of the topic's publishers
(a transient-local state is received even when it was published before the
recorder joined). A message's log time is the recorder's clock at arrival
(simulated time under ``use_sim_time``, as the graph's stamps).

As a node of a graph (:class:`FlightRecorder`, used by ``landing_sim``'s
SimGraph and SitlGraph) the file is finished by ``destroy_node``; as the
``flight_recorder`` executable on the companion (for users without rosbag2)::

    flight_recorder --out flight.mcap [--ros-args -r __ns:=/uav1]

records until Ctrl-C. The file is valid only once finished: a killed recorder
leaves a file without its summary (``mcap recover`` repairs it).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import time
from functools import lru_cache
from typing import Dict, List, Optional, Tuple

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['TOPICS', 'FlightRecorder', 'message_definition', 'message_class', 'recorders',
           'main']

#: The package's topics and their types (relative names resolve in the node's namespace).
TOPICS: Dict[str, str] = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/rosout': 'rcl_interfaces/msg/Log',
    'vehicle/odometry': 'nav_msgs/msg/Odometry',
    'vehicle/mocap_pose': 'geometry_msgs/msg/PoseStamped',
    'vehicle/mode': 'std_msgs/msg/String',
    'vehicle/armed': 'std_msgs/msg/Bool',
    'vehicle/landed_state': 'std_msgs/msg/String',
    'vehicle/link': 'std_msgs/msg/Bool',
    'vehicle/guided': 'std_msgs/msg/Bool',
    'vehicle/event': 'std_msgs/msg/String',
    'goal/pose': 'geometry_msgs/msg/PoseStamped',
    'goal/odometry': 'nav_msgs/msg/Odometry',
    'planner/setpoint': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    'planner/state': 'std_msgs/msg/String',
    'planner/phase': 'std_msgs/msg/Float64',
    'planner/tau': 'std_msgs/msg/Float64',
    'planner/path': 'nav_msgs/msg/Path',
    'planner/markers': 'visualization_msgs/msg/MarkerArray',
}
#: Topics published transient-local (states): subscribed so, to get the current value.
LATCHED = {'planner/state', 'vehicle/mode', 'vehicle/armed', 'vehicle/landed_state',
           'vehicle/link', 'vehicle/guided'}
#: Topics published best-effort (sensor streams): a reliable subscription would not match.
BEST_EFFORT = {'vehicle/odometry', 'vehicle/mocap_pose', 'goal/pose', 'goal/odometry'}

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_SEPARATOR = '=' * 80


def _split_type(type_name: str) -> Tuple[str, str]:
    """``'nav_msgs/msg/Odometry'`` or ``'nav_msgs/Odometry'`` -> ``('nav_msgs', 'Odometry')``."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f'message type {type_name!r} is invalid: expected pkg/msg/Type')


def message_class(type_name: str):
    """Return the Python class of a message type (``'std_msgs/msg/String'``)."""
    pkg, name = _split_type(type_name)
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {type_name!r} is not installed') from None


def _msg_file(pkg: str, name: str) -> str:
    """Return the path of ``share/<pkg>/msg/<name>.msg`` of the install that has ``pkg``."""
    roots = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    try:
        here = os.path.dirname(os.path.abspath(importlib.import_module(pkg).__file__))
    except (ImportError, TypeError):
        here = None
    while here and os.path.dirname(here) != here:      # .../lib/python3.x/site-packages/pkg
        roots.append(here)
        here = os.path.dirname(here)
    for root in roots:
        path = os.path.join(root, 'share', pkg, 'msg', name + '.msg')
        if os.path.isfile(path):
            return path
    raise ValueError(f'no definition of {pkg}/msg/{name} found (share/{pkg}/msg/{name}.msg)')


def _dependencies(pkg: str, text: str) -> List[str]:
    """Return the ``pkg/Type`` names of the complex fields of a .msg text, in order."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        field_type, rest = (line.split(None, 1) + [''])[:2]
        if re.match(r'[A-Za-z_]\w*\s*=', rest):
            continue                                    # a constant: NAME=value
        base = re.sub(r'\[.*\]$', '', field_type)
        base = re.sub(r'<=\d+$', '', base)
        if base in _PRIMITIVES:
            continue
        out.append(base if '/' in base else f'{pkg}/{base}')
    return out


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """
    Return the ``ros2msg`` schema text of a type: its .msg, then each dependency once.

    The layout rosbag2 writes (and Foxglove, ``mcap_ros2`` and rosbag2 read): the
    top-level definition, then for every type it uses, directly or not, a line of
    80 ``=``, ``MSG: pkg/Type`` and that type's definition.
    """
    pkg, name = _split_type(type_name)
    with open(_msg_file(pkg, name), encoding='utf-8') as f:
        top = f.read()
    parts, seen = [top], set()
    queue = _dependencies(pkg, top)
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_pkg, dep_name = _split_type(dep)
        with open(_msg_file(dep_pkg, dep_name), encoding='utf-8') as f:
            text = f.read()
        parts.append(f'{_SEPARATOR}\nMSG: {dep_pkg}/{dep_name}\n{text}')
        queue += _dependencies(dep_pkg, text)
    return '\n'.join(parts)


def _profile(reliability, durability) -> QoSProfile:
    return QoSProfile(reliability=reliability, durability=durability,
                      history=HistoryPolicy.KEEP_LAST, depth=100)


class FlightRecorder(Node):
    """
    Record the graph's topics into an MCAP file (module docstring).

    Parameters
    ----------
    path : str
        The ``.mcap`` file to write (its directory is created).
    topics : dict, optional
        ``{topic: 'pkg/msg/Type'}`` to subscribe at start (default :data:`TOPICS`).
    discover : bool
        Also record every other topic that appears on the graph.
    node_name : str
    **kwargs
        For ``rclpy.node.Node`` (``context``, ``cli_args``, ``parameter_overrides``).

    """

    def __init__(self, path: str, topics: Optional[Dict[str, str]] = None,
                 discover: bool = True, node_name: str = 'flight_recorder', **kwargs):
        try:
            from mcap.writer import CompressionType, Writer
        except ImportError:
            raise RuntimeError('recording needs the PyPI packages mcap and mcap-ros2-support '
                               '(pip install mcap mcap-ros2-support; landing_sim: or '
                               '--no-mcap)') from None
        kwargs.setdefault('start_parameter_services', False)
        super().__init__(node_name, **kwargs)
        self.path = path
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        self._file = open(path, 'wb')
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='dmp_otsa_ros flight_recorder')
        self._schemas: Dict[str, int] = {}
        self._channels: Dict[str, int] = {}
        self.counts: Dict[str, int] = {}       # resolved topic -> messages written
        self._subs = {}
        self.skipped: Dict[str, str] = {}      # topic -> why it is not recorded
        for topic, type_name in (TOPICS if topics is None else topics).items():
            name = self.resolve_topic_name(topic)
            reliability = ReliabilityPolicy.BEST_EFFORT if topic in BEST_EFFORT else \
                ReliabilityPolicy.RELIABLE
            durability = DurabilityPolicy.TRANSIENT_LOCAL if topic in LATCHED else \
                DurabilityPolicy.VOLATILE
            self._subscribe(name, type_name, _profile(reliability, durability))
        if discover:
            self.create_timer(1.0, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _subscribe(self, name: str, type_name: str, profile: QoSProfile) -> None:
        try:
            cls = message_class(type_name)
            schema = self._schemas.get(type_name)
            if schema is None:
                schema = self._writer.register_schema(
                    type_name, 'ros2msg', message_definition(type_name).encode())
                self._schemas[type_name] = schema
        except (ValueError, OSError) as exc:
            self.skipped[name] = str(exc)
            self.get_logger().warning(f'not recording {name}: {exc}')
            return
        self._channels[name] = self._writer.register_channel(name, 'cdr', schema)
        self.counts[name] = 0
        self._subs[name] = self.create_subscription(cls, name, self._sink(name), profile,
                                                    raw=True)

    def _sink(self, name: str):
        channel = self._channels[name]

        def callback(data: bytes) -> None:
            if self._writer is None:
                return
            now = self.get_clock().now().nanoseconds
            self.counts[name] += 1
            self._writer.add_message(channel, log_time=now, data=data, publish_time=now,
                                     sequence=self.counts[name])
        return callback

    def _discover(self) -> None:
        """Subscribe every new topic of the graph, with its publishers' QoS."""
        for name, types in self.get_topic_names_and_types():
            if name in self._channels or name in self.skipped or len(types) != 1:
                continue
            pubs = self.get_publishers_info_by_topic(name)
            if not pubs:
                continue
            best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                              for p in pubs)
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in pubs)
            self._subscribe(name, types[0], _profile(
                ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
                DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE))

    @property
    def topics(self) -> List[str]:
        """Return the resolved names of the topics being recorded."""
        return sorted(self._channels)

    def finish(self) -> None:
        """Write the summary and close the file (idempotent)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            # what rosbag2's MCAP plugin reads for ``ros2 bag info`` besides the statistics
            writer.add_metadata('rosbag2', {'ROS_DISTRO': os.environ.get('ROS_DISTRO', 'jazzy')})
            writer.finish()
            self._file.close()

    def destroy_node(self):
        self.finish()
        return super().destroy_node()


def recorders(path: Optional[str], **kwargs) -> List[Node]:
    """Return ``[FlightRecorder(path, **kwargs)]``, or ``[]`` when ``path`` is None."""
    return [] if path is None else [FlightRecorder(path, **kwargs)]


def main(args=None) -> int:
    """Run ``flight_recorder --out FILE.mcap`` until Ctrl-C; exit status 1 if it cannot start."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.utilities import remove_ros_args

    argv = remove_ros_args(sys.argv if args is None else args)[1:]
    parser = argparse.ArgumentParser(
        prog='flight_recorder', description='Record the graph\'s topics into an MCAP file '
        '(CDR, ROS 2 schemas: ros2 bag info, Foxglove and the mcap CLI open it).')
    parser.add_argument('--out', default=time.strftime('flight_%Y%m%d_%H%M%S.mcap'),
                        help='the .mcap file to write (default flight_<date>_<time>.mcap)')
    parser.add_argument('--no-discover', action='store_true',
                        help="record the package's topics only, not every topic of the graph")
    opts = parser.parse_args(argv)
    rclpy.init(args=args)
    try:
        node = FlightRecorder(opts.out, discover=not opts.no_discover)
    except (OSError, RuntimeError) as exc:
        rclpy.logging.get_logger('flight_recorder').fatal(f'refusing to start: {exc}')
        rclpy.try_shutdown()
        return 1
    node.get_logger().info(f'recording {len(node.topics)} topics (and any new one) into '
                           f'{opts.out}')
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    total = sum(node.counts.values())
    print(f'flight_recorder: {total} messages on {sum(1 for n in node.counts.values() if n)} '
          f'topics in {opts.out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
