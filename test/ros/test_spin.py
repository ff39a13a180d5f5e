"""run_node and planner_node when a callback raises: loud, non-zero, and safe."""

import pytest
from helpers import Graph, Recorder, World
from rclpy.parameter import Parameter

from dmp_otsa_ros.nodes.dynamics_node import DynamicsNode
from dmp_otsa_ros.nodes.planner_node import PlannerNode
from dmp_otsa_ros.ros.spin import (EXECUTOR_ENV, EXECUTORS, EXIT_CRASHED, executor_choice,
                                   run_node)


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


@pytest.mark.parametrize('executor', EXECUTORS)
def test_every_executor_runs_the_node_and_reports_a_crash(executor, capfd):
    """planner_node under each --executor: its timers tick and a raising callback is loud."""
    built = []

    def factory():
        node = PlannerNode(parameter_overrides=[Parameter('demo_duration', value=1.0)])
        built.append(node)
        states = node._pub_state.publish
        node.sent = []

        def record(msg):
            node.sent.append(msg.data)
            states(msg)
        node._pub_state.publish = record
        node.ticks = 0

        def count():
            node.ticks += 1
            if node.ticks == 30:                    # ~0.3 s of running timers
                raise _Boom(f'a bug under {executor}')
        node.create_timer(0.01, count)
        return node

    status = run_node(factory, 'planner_node', ['planner_node', '--executor', executor])
    err = capfd.readouterr().err
    assert status == EXIT_CRASHED
    assert built[0].ticks == 30                                    # its timers ran
    assert built[0].sent == ['ABORTED']                  # on_fatal's safe stop, published
    assert 'planner_node stopped: _Boom' in err and f'a bug under {executor}' in err


def test_the_multi_threaded_executor_lets_a_running_callback_end_before_the_nodes_go():
    """A callback still running ends before the nodes go (rclpy 7.1 does not wait for it)."""
    import time

    import rclpy
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.node import Node
    seen = {'running': False, 'destroyed_while_running': None, 'finished': False}

    class Slow(Node):
        def __init__(self):
            super().__init__('slow_callback')
            self.create_timer(0.01, self._once, callback_group=ReentrantCallbackGroup())
            self._started = False

        def _once(self):
            if self._started:
                return
            self._started = seen['running'] = True
            rclpy.try_shutdown()               # the shutdown comes while this one runs
            time.sleep(0.5)
            seen['running'], seen['finished'] = False, True

        def destroy_node(self):
            seen['destroyed_while_running'] = seen['running']
            return super().destroy_node()

    assert run_node(Slow, 'slow_callback', ['slow_callback', '--executor', 'multi']) == 0
    assert seen['finished'] and seen['destroyed_while_running'] is False


def test_executor_choice_reads_the_flag_then_the_environment(monkeypatch):
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    assert executor_choice(['x']) == 'single'
    assert executor_choice(['x', '--executor', 'events', '--ros-args', '-p', 'a:=1']) == 'events'
    assert executor_choice(['x', '--executor=multi']) == 'multi'
    assert executor_choice(['x', '--ros-args', '--executor', 'events']) == 'single'
    assert executor_choice(['x'], default='events') == 'events'
    monkeypatch.setenv(EXECUTOR_ENV, 'events')
    assert executor_choice(['x']) == 'events'
    with pytest.raises(ValueError, match="'fast' is unknown"):
        executor_choice(['x', '--executor', 'fast'])
    with pytest.raises(ValueError, match='needs a value'):
        executor_choice(['x', '--executor'])
