"""planner_node on the real middleware: states, start/abort, timeouts, parameters, namespace."""

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import NS_ARGS, ClockSource, Graph, Recorder, World, assert_no_jump, wall_now
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Bool

from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos

ROOT = Path(__file__).resolve().parents[2]
FAST = [Parameter('demo_duration', value=1.0)]   # tau ~ 1.4 s: short maneuvers


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


def _planner(graph, *extra, cli_args=None):
    return graph.add(PlannerNode(context=graph.context, parameter_overrides=FAST + list(extra),
                                 cli_args=cli_args))


def _landing(graph, *extra, cli_args=None, **world):
    """Start planner + world stand-in + recorder and the maneuver; return the three."""
    planner = _planner(graph, *extra, cli_args=cli_args)
    w = graph.add(World(context=graph.context, cli_args=cli_args, **world))
    rec = graph.add(Recorder(context=graph.context, cli_args=cli_args))
    assert graph.spin_until(lambda: rec.state == 'WAITING')
    response = graph.call(rec, 'planner/start')
    assert response.success, response.message
    assert graph.spin_until(lambda: rec.state == 'LANDING')
    return planner, w, rec


def _is_hold(sp, position=None) -> bool:
    still = np.allclose(sp.velocity, 0.0) and np.allclose(sp.acceleration, 0.0)
    return still and (position is None or np.allclose(sp.position, position, atol=1e-9))


def test_states_and_refused_start_without_data(graph):
    planner = _planner(graph)
    rec = graph.add(Recorder(context=graph.context))
    assert graph.spin_until(lambda: rec.state == 'IDLE')
    response = graph.call(rec, 'planner/start')
    assert not response.success and 'no vehicle/odometry' in response.message
    world = graph.add(World(context=graph.context))
    assert graph.spin_until(lambda: rec.state == 'WAITING')
    world.send_goal = False                      # the pad estimate goes stale: not ready
    assert graph.spin_until(lambda: rec.state == 'IDLE')
    assert 'goal/odometry lost' in planner.supervisor.reason
    assert rec.setpoints == []                   # nothing commanded before a maneuver


def test_stationary_landing_done_within_5cm_frame_map_increasing_stamps(graph):
    planner, world, rec = _landing(graph)
    assert graph.spin_until(lambda: rec.state == 'DONE', 10.0)
    n_done = len(rec.setpoints)
    graph.spin_until(lambda: len(rec.setpoints) >= n_done + 10)   # the final hold goes on
    pad = world.pad(wall_now())
    assert np.linalg.norm(world.vehicle - pad) < 0.05
    stamps = [sp.stamp_ns for _, sp, _ in rec.setpoints]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert {frame for _, _, frame in rec.setpoints} == {'map'}
    assert_no_jump([sp for _, sp, _ in rec.setpoints])
    assert np.allclose(rec.setpoints[-1][1].position, pad, atol=0.01)   # hold at the pad


def test_abort_mid_flight_turns_setpoint_into_hold_within_one_tick(graph):
    planner, world, rec = _landing(graph)
    assert graph.spin_until(lambda: planner.supervisor.planner.s < 0.6, 10.0)
    response = graph.call(rec, 'planner/abort')
    assert response.success
    assert graph.spin_until(lambda: rec.state == 'ABORTED')
    n = len(rec.setpoints)
    assert graph.spin_until(lambda: len(rec.setpoints) >= n + 20)   # the hold keeps going
    t_abort = planner.supervisor.aborted_at
    assert graph.sent <= t_abort <= graph.answered
    before = [sp for _, sp, _ in rec.setpoints if sp.stamp < t_abort]
    after = [sp for _, sp, _ in rec.setpoints if sp.stamp > t_abort]
    assert not _is_hold(before[-1])
    assert after and all(_is_hold(sp, after[0].position) for sp in after)   # the next tick on
    # the hold is where the vehicle was (this stand-in reports the setpoints it got, a
    # tick or two late): one of the last setpoints, not a point of its own
    gaps = [np.linalg.norm(after[0].position - sp.position) for sp in before[-10:]]
    assert min(gaps) < 1e-9, gaps
    assert planner.supervisor.reason == 'planner/abort called'


def test_stale_vehicle_odometry_aborts(graph):
    planner, world, rec = _landing(graph)
    world.send_vehicle = False
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)
    assert 'vehicle/odometry lost' in planner.supervisor.reason


def test_pilot_take_over_aborts_unless_ignored(graph):
    planner, world, rec = _landing(graph)
    world.send_mode('GUIDED')
    graph.spin_for(0.1)
    assert rec.state == 'LANDING'
    world.send_mode('LOITER')
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)
    assert 'pilot take-over' in planner.supervisor.reason


def test_mode_ignored_when_abort_on_mode_change_false(graph):
    planner, world, rec = _landing(graph, Parameter('abort_on_mode_change', value=False))
    world.send_mode('LOITER')
    assert graph.spin_until(lambda: rec.state == 'DONE', 10.0)


def test_radius_trigger_starts_when_the_pad_comes_close(graph):
    _planner(graph, Parameter('trigger', value='radius'), Parameter('trigger_radius', value=1.0))
    world = graph.add(World(context=graph.context, pad=(-0.5, -2.0, 0.0),
                            pad_velocity=(0.0, 1.0, 0.0)))
    rec = graph.add(Recorder(context=graph.context))
    assert graph.spin_until(lambda: rec.state == 'WAITING')
    assert graph.spin_until(lambda: rec.state == 'LANDING', 5.0)
    pad = world.pad(wall_now())
    assert 0.5 < math.hypot(*(pad - np.array([0.0, 0.0, 2.0]))[:2]) <= 1.0 + 0.02


def test_out_of_range_parameter_refused_at_start_up_with_its_name(graph):
    with pytest.raises(ValueError, match="'alpha_e' = 1.5 is out of range"):
        PlannerNode(context=graph.context, parameter_overrides=[Parameter('alpha_e', value=1.5)])
    with pytest.raises(ValueError, match="'trigger' = 'sometimes'"):
        PlannerNode(context=graph.context,
                    parameter_overrides=[Parameter('trigger', value='sometimes')])
    with pytest.raises(ValueError, match='tau_g_min'):
        PlannerNode(context=graph.context, parameter_overrides=[
            Parameter('tau_g_min', value=9.0)])


def test_out_of_range_parameter_refused_at_runtime_with_its_name(graph):
    planner = _planner(graph)
    result = planner.set_parameters([Parameter('rate_hz', value=0.0)])[0]
    assert not result.successful and 'rate_hz' in result.reason and '0.0' in result.reason
    result = planner.set_parameters([Parameter('demo_goal', value=[1.0, float('nan'), 1.0])])[0]
    assert not result.successful and 'demo_goal' in result.reason
    assert planner.get_parameter('rate_hz').value == 100.0


def test_change_during_landing_is_deferred_to_the_next_maneuver(graph):
    planner, world, rec = _landing(graph)
    result = planner.set_parameters([Parameter('k_c', value=42.0)])[0]
    assert result.successful
    assert planner.supervisor.planner_params.k_c == 150.0       # not in flight
    assert graph.spin_until(lambda: rec.state == 'DONE', 10.0)
    assert planner.supervisor.planner_params.k_c == 42.0        # applied once it ended


def test_namespace_uav1(graph):
    planner, world, rec = _landing(graph, cli_args=NS_ARGS)
    assert planner.get_namespace() == '/uav1'
    names = dict(planner.get_topic_names_and_types())
    assert '/uav1/planner/setpoint' in names and '/uav1/vehicle/odometry' in names
    assert graph.spin_until(lambda: rec.state == 'DONE', 10.0)
    assert np.linalg.norm(world.vehicle - world.pad(wall_now())) < 0.05


def test_starts_from_config_planner_yaml(graph):
    path = ROOT / 'config' / 'planner.yaml'
    planner = graph.add(PlannerNode(context=graph.context,
                                    cli_args=['--ros-args', '--params-file', str(path)]))
    assert planner.supervisor.planner_params.n_basis == 300
    assert planner.get_parameter('trigger').value == 'service'
    descriptor = planner.describe_parameter('k_c')
    assert descriptor.floating_point_range[0].to_value == 10000.0 and 's/m^2' in \
        descriptor.description


def test_rate_change_while_waiting_applies_at_once(graph):
    """
    On simulated time driven step by step: every tick of the new rate, and no other.

    (Was: the median wall-clock period of the setpoints, which a busy machine moves.)
    """
    sim = Parameter('use_sim_time', value=True)
    clock = graph.add(ClockSource(context=graph.context))
    planner = _planner(graph, sim)
    world = graph.add(World(context=graph.context, parameter_overrides=[sim]))
    rec = graph.add(Recorder(context=graph.context))
    nodes = [planner, world]
    step = 5_000_000                                         # 5 ms of simulated time
    clock.advance_until(graph, nodes, step, lambda: rec.state == 'WAITING')
    assert planner.set_parameters([Parameter('rate_hz', value=50.0)])[0].successful
    assert planner.supervisor.planner_params.rate_hz == 50.0
    assert planner._timer.timer_period_ns == 20_000_000
    t_rate = clock.ns                                        # the new timer counts from here
    assert graph.call(rec, 'planner/start').success
    for k in range(1, 101):                                  # 0.5 s of simulated time
        due = (clock.ns + step - t_rate) % 20_000_000 == 0
        n = len(rec.setpoints)
        clock.advance(graph, nodes, step, wait=(lambda: len(rec.setpoints) > n) if due
                      else None)
    stamps = [sp.stamp_ns for _, sp, _ in rec.setpoints]
    assert len(stamps) == 25
    assert all(b - a == 20_000_000 for a, b in zip(stamps, stamps[1:]))
    assert (stamps[0] - t_rate) % 20_000_000 == 0


def test_vehicle_guided_false_stops_the_setpoints_and_the_old_hold_never_returns(graph):
    planner, world, rec = _landing(graph)
    source = graph.add(Node('bridge_stand_in', context=graph.context))
    guided = source.create_publisher(Bool, 'vehicle/guided', qos.STATE_PUB_QOS)
    assert graph.spin_until(lambda: len(rec.setpoints) >= 10)
    guided.publish(Bool(data=False))
    assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)
    assert 'vehicle/guided false' in planner.supervisor.reason
    t_abort = planner.supervisor.aborted_at
    graph.spin_for(0.3)
    guided.publish(Bool(data=True))                          # the pilot hands it back
    assert graph.spin_until(lambda: planner.supervisor.guided is True, 5.0)
    graph.spin_for(0.3)
    assert [sp for _, sp, _ in rec.setpoints if sp.stamp > t_abort] == []
    assert graph.call(rec, 'planner/start').success          # a new maneuver: setpoints again
    assert graph.spin_until(lambda: any(sp.stamp > t_abort for _, sp, _ in rec.setpoints))
