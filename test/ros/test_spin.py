"""run_node and planner_node when a callback raises: loud, non-zero, and safe."""

import pytest
from helpers import Graph, Recorder, World
from rclpy.parameter import Parameter

from dmp_otsa_ros.nodes.dynamics_node import DynamicsNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros.spin import EXIT_CRASHED, run_node


class _Boom(RuntimeError):
    pass


def test_an_exception_in_a_dynamics_node_timer_is_logged_fatal_and_exits_non_zero(capfd):
    ticks = []

    def factory():
        node = DynamicsNode(parameter_overrides=[Parameter('scenario', value='none')])
        step = node.world.step

        def failing_step(dt):
            ticks.append(dt)
            if len(ticks) > 20:
                raise _Boom('the simulated rotor fell off')
            step(dt)
        node.world.step = failing_step
        return node

    status = run_node(factory, 'dynamics_node')
    err = capfd.readouterr().err
    assert status == EXIT_CRASHED != 0
    assert 'FATAL' in err and 'dynamics_node stopped: _Boom' in err
    assert 'DynamicsNode._tick_node_clock' in err           # the callback, by name
    assert 'the simulated rotor fell off' in err and 'Traceback' in err


def test_an_exception_in_the_planner_tick_aborts_and_stops_the_setpoints():
    with Graph() as graph:
        planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=[
            Parameter('demo_duration', value=1.0)]))
        graph.add(World(context=graph.context))
        rec = graph.add(Recorder(context=graph.context))
        assert graph.spin_until(lambda: rec.state == 'WAITING')
        assert graph.call(rec, 'planner/start').success
        assert graph.spin_until(lambda: len(rec.setpoints) >= 5)

        def broken(now):
            raise _Boom('a bug in the tick')
        planner.supervisor.tick = broken
        with pytest.raises(_Boom):
            graph.spin_until(lambda: False, 10.0)
        assert planner.failed and 'a bug in the tick' in planner.failed
        assert planner.supervisor.state.value == 'ABORTED'
        assert graph.spin_until(lambda: rec.state == 'ABORTED', 5.0)   # ABORTED went out
        n = len(rec.setpoints)
        graph.spin_for(0.3)
        assert len(rec.setpoints) == n                               # no further setpoint
        response = graph.call(rec, 'planner/start')
        assert not response.success and 'planner failed' in response.message


def test_run_node_calls_the_planner_hook_when_another_callback_raises(capfd):
    built = []

    def factory():
        node = PlannerNode(parameter_overrides=[Parameter('demo_duration', value=1.0)])
        built.append(node)

        def broken(msg):
            raise _Boom('a bug in another callback')
        node.timer = node.create_timer(0.05, lambda: broken(None))
        return node

    status = run_node(factory, 'planner_node')
    err = capfd.readouterr().err
    assert status == EXIT_CRASHED
    assert built[0].failed and built[0].supervisor.state.value == 'ABORTED'
    assert 'planner_node stopped: _Boom' in err and 'a bug in another callback' in err
