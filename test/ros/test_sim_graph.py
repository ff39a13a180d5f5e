"""
The whole graph over real DDS: planner_node + goal_tracker_node + dynamics_node.

The airframe is the simulated quadrotor (dynamics_node) on simulated time in
lock-step with the planner, so these runs are repeatable. ``lockstep_timeout`` is
raised so that a busy machine slows the runs down instead of changing them.
"""

import numpy as np
import pytest
import rclpy
import yaml
from helpers import Graph, Recorder
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter

from dmp_otsa_ros.graph.sim_graph import SimGraph, params_from_file
from dmp_otsa_ros.nodes.dynamics_node import DynamicsNode
from dmp_otsa_ros.nodes.goal_tracker_node import GoalTrackerNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros import qos
from dmp_otsa_ros.ros.convert import odometry_from_msg
from dmp_otsa_ros.sim.runner import run_scenario

PAD = np.array([-1.0, 1.0, 0.0])
PATIENT = {'lockstep_timeout': 10.0}    # s (wall): never skip a planner tick in a test


@pytest.fixture
def graph():
    with Graph() as g:
        yield g


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _run(context, scenario, mode='otsa', **kwargs):
    g = SimGraph(scenario, mode, 10.0, context=context, dynamics_overrides=PATIENT, **kwargs)
    try:
        return g, g.run(timeout=90.0)
    finally:
        g.close()


def _stationary_scenario(tmp_path, **planner) -> str:
    path = tmp_path / 'stationary.yaml'
    path.write_text(yaml.safe_dump({
        'name': 'stationary', 'description': 'hover at [0, 0, 2], land on [-1, 1, 0]',
        'vehicle': {'start': [0.0, 0.0, 2.0]}, 'pad': {'start': PAD.tolist()},
        'limits': {'hold_after_done': 2.0}, 'planner': planner}))
    return str(path)


def test_stationary_landing_through_the_graph_ends_done_within_5cm(graph):
    sim = [Parameter('use_sim_time', value=True)]
    dyn = graph.add(DynamicsNode(context=graph.context, parameter_overrides=[
        Parameter('scenario', value='none'), Parameter('pad_start', value=PAD.tolist()),
        Parameter('publish_clock', value=True), Parameter('real_time_factor', value=10.0),
        Parameter('lockstep_timeout', value=10.0)]))
    graph.add(PlannerNode(context=graph.context, parameter_overrides=sim))
    graph.add(GoalTrackerNode(context=graph.context, parameter_overrides=sim))
    rec = graph.add(Recorder(context=graph.context, parameter_overrides=sim))
    odom = []
    probe = graph.add(Node('odometry_probe', context=graph.context))
    probe.create_subscription(Odometry, 'vehicle/odometry', odom.append, qos.SENSOR_QOS)
    assert graph.spin_until(lambda: rec.state == 'WAITING', 20.0)
    assert graph.call(rec, 'planner/start').success
    assert graph.spin_until(lambda: rec.state == 'DONE', 60.0)
    vehicle = odometry_from_msg(odom[-1]).position          # when DONE came out
    assert np.linalg.norm(vehicle - PAD) < 0.05
    stamps = np.array([sp.stamp for _, sp, _ in rec.setpoints])
    assert {frame for _, _, frame in rec.setpoints} == {'map'}
    assert np.allclose(np.diff(stamps), 0.01, atol=1e-9)    # lock-step: every 100 Hz tick
    assert dyn.lockstep_misses == 0


@pytest.fixture(scope='module')
def flights():
    """Fly the paper's IV-B push (OTSA, NOA) and IV-C moving pad (OTSA) through the graph."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    out = {}
    try:
        for name, mode in (('ivb_impulse', 'otsa'), ('ivb_impulse', 'noa'),
                           ('ivc_moving_goal', 'otsa')):
            out[name, mode] = _run(ctx, name, mode, seed=0)
    finally:
        rclpy.try_shutdown(context=ctx)
    return out


def test_moving_pad_with_a_push_lands_on_the_pad(flights):
    g, r = flights['ivc_moving_goal', 'otsa']               # paper Section IV-C
    assert r['outcome'] == 'done' and r['landed'] and r['landed_on'] == 'pad'
    assert r['contact'] == 'touchdown'                      # on_done: land flew it down
    assert g.world.quad.landed_on == 'pad'
    assert r['final_error_xy_m'] < 0.3                      # within the 0.6 m wide pad
    assert len(r['pushes']) == 1 and r['pushes'][0][1] - r['pushes'][0][0] == \
        pytest.approx(2.0, abs=0.02)
    assert r['max_tau_s'] > 2.0 * g.log.rows['planner/tau'][0][1]   # OTSA slowed down
    states = [s for _, s in g.events]
    assert states[-3:] == ['WAITING', 'LANDING', 'DONE']
    assert 7.0 < r['wait_s'] < 8.0                          # the pad reached [-1, 0, 0]


def test_the_push_costs_noa_more_than_otsa(flights):
    errors = {mode: flights['ivb_impulse', mode][1]['final_error_m']
              for mode in ('otsa', 'noa')}                  # paper Section IV-B, Fig. 3
    assert errors['otsa'] < 0.05 and errors['noa'] > 2.0 * errors['otsa']


def _push_and_phase_rates(g):
    """(tau when the push began, its max until 1 s after, phase rate before, during)."""
    truth = np.array(g.truth)
    pushed = truth[np.linalg.norm(truth[:, 14:17], axis=1) > 0.0, 0]
    a, b = pushed[0], pushed[-1]                            # the push's stamps (IV-B: no wind)
    tau = np.array(g.log.rows['planner/tau'])
    phase = np.array(g.log.rows['planner/phase'])

    def rate(t0, t1):                                       # -d ln(s) / dt = alpha_x / tau
        s0, s1 = np.interp([t0, t1], phase[:, 0], phase[:, 1])
        return -(np.log(s1) - np.log(s0)) / (t1 - t0)
    during = tau[(tau[:, 0] >= a) & (tau[:, 0] <= b + 1.0), 1]
    return np.interp(a, tau[:, 0], tau[:, 1]), during.max(), rate(a - 1.0, a), rate(a, b)


def test_otsa_on_dynamics_node_slows_under_the_push_and_still_lands_on_the_pad(flights):
    # What OTSA is for, flown by the simulated airframe (not a perfect-tracking stand-in):
    # the 1.4 N push drags the vehicle off its setpoint, tau rises, the phase slows, and
    # the landing still ends on the pad. NOA under the same push does not slow at all.
    g, r = flights['ivb_impulse', 'otsa']
    tau_at_push, tau_max, before, during = _push_and_phase_rates(g)
    assert r['max_tracking_error_m'] > 0.2                  # the push really acted
    assert tau_max > 1.5 * tau_at_push                      # tau rises under the push
    assert during < 0.8 * before                            # the phase slows
    assert r['landed'] and r['landed_on'] == 'pad' and r['touchdown_error_m'] < 0.05
    _, noa_tau_max, noa_before, noa_during = _push_and_phase_rates(
        flights['ivb_impulse', 'noa'][0])
    assert noa_during > 0.95 * noa_before and noa_tau_max == pytest.approx(9.66, abs=0.05)


# The ROS graph and the ROS-free runner fly the same loop (dmp_otsa_ros.sim.loop): on the
# same scenario and seed they must agree on the outcome and, within these tolerances, on
# the figures. Measured differences (2026-12-16): at most 0.5 cm and 0.03 s of tau.
ERROR_TOLERANCE = 0.01      # m, final and touchdown errors
DURATION_TOLERANCE = 0.05   # s
TAU_TOLERANCE = 0.02        # relative, max tau


@pytest.mark.parametrize('tracker', [True, False], ids=['tracked_pad', 'true_pad'])
@pytest.mark.parametrize('flight', [('ivb_impulse', 'otsa'), ('ivb_impulse', 'noa'),
                                    ('ivc_moving_goal', 'otsa')], ids='-'.join)
def test_the_graph_and_the_ros_free_runner_give_the_same_landing(flights, flight, tracker):
    g, graph = flights[flight]
    runner = run_scenario(g.scenario, flight[1], 0, record=False, tracker=tracker).metrics()
    assert graph['lockstep_misses'] == 0
    assert graph['outcome'] == runner['outcome'] == 'done'
    assert graph['landed'] is runner['landed'] is True
    for key in ('final_error_m', 'final_error_xy_m', 'touchdown_error_m'):
        assert graph[key] == pytest.approx(runner[key], abs=ERROR_TOLERANCE), key
    assert graph['duration_s'] == pytest.approx(runner['duration_s'], abs=DURATION_TOLERANCE)
    assert graph['max_tau_s'] == pytest.approx(runner['max_tau_s'], rel=TAU_TOLERANCE)


def test_whole_graph_under_a_namespace(context, tmp_path):
    g = SimGraph(_stationary_scenario(tmp_path, demo_duration=2.0), 'otsa', 10.0,
                 context=context, namespace='/uav1', dynamics_overrides=PATIENT)
    try:
        r = g.run(timeout=60.0)
        assert {n.get_namespace() for n in (g.planner, g.tracker, g.dynamics)} == {'/uav1'}
        names = dict(g.log.get_topic_names_and_types())
        for topic in ('goal/pose', 'goal/odometry', 'vehicle/odometry', 'planner/setpoint',
                      'planner/state', 'planner/phase'):
            assert '/uav1/' + topic in names and '/' + topic not in names
        assert '/clock' in names
        services = dict(g.log.get_service_names_and_types())
        assert '/uav1/planner/start' in services and '/uav1/sim/reset' in services
    finally:
        g.close()
    assert r['outcome'] == 'done' and r['landed']
    assert r['final_error_m'] < 0.15        # a fast (tau_d = 2 s) maneuver: looser


def test_parameter_file_values_reach_a_node_under_a_namespace(context, tmp_path):
    # A file keyed by the bare node name, as config/*.yaml are: with --params-file rcl
    # applies it to /planner_node only, so under /uav1 the node keeps its defaults;
    # params_from_file (rclpy's parser) gives the values to the node wherever it runs.
    path = tmp_path / 'planner.yaml'
    path.write_text(yaml.safe_dump({'planner_node': {'ros__parameters': {
        'k_c': 99.0, 'demo_start': [0.0, 0.0, 0.5], 'mode': 'noa'}}}))
    ns = ['--ros-args', '-r', '__ns:=/uav1']
    values = params_from_file(str(path), 'planner_node')
    assert values == {'k_c': 99.0, 'demo_start': [0.0, 0.0, 0.5], 'mode': 'noa'}
    plain = PlannerNode(context=context, cli_args=ns + ['--params-file', str(path)])
    ours = PlannerNode(context=context, cli_args=ns,
                       parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    try:
        assert ours.get_namespace() == '/uav1'
        assert plain.get_parameter('k_c').value == 150.0          # rcl: not this node's key
        assert ours.get_parameter('k_c').value == 99.0
        assert list(ours.get_parameter('demo_start').value) == [0.0, 0.0, 0.5]
        assert ours.supervisor.planner_params.mode == 'noa'
    finally:
        plain.destroy_node()
        ours.destroy_node()
