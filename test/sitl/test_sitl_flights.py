"""
Flights on a real ArduPilot Copter SITL over real MAVLink (TCP on 127.0.0.1).

The graph is the one ``landing_sim --autopilot sitl`` flies (SitlGraph): the
autopilot's own GUIDED mode, position controller, EKF3, land detector and arming
checks. Every assertion is on states and positions the autopilot reports, never
on wall-clock rates.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import threading

import numpy as np
import pytest

from dmp_otsa_ros.graph.sim_graph import config_path
from dmp_otsa_ros.core.frames import quat_xyzw_to_yaw

_IVB: dict = {}


@pytest.fixture
def ivb_flights(make_graph):
    """Fly the paper's IV-B impulse with OTSA (on_done land) and NOA (on_done disarm)."""
    if not _IVB:
        for mode, on_done in (('otsa', 'land'), ('noa', 'disarm')):
            graph = make_graph('ivb_impulse', mode, on_done=on_done)
            try:
                _IVB[mode] = graph.run()
            finally:
                graph.close()             # SERIAL0 serves one client at a time
    return _IVB


def test_ivb_impulse_otsa_lands_within_3_cm(ivb_flights):
    r = ivb_flights['otsa']
    assert r['outcome'] == 'done', (r['reason'], r['notes'])
    assert r['landed'] and r['disarmed'], r
    assert r['pushes'], 'the SIM_SHOVE push was never sent'
    assert r['max_tau_s'] > 12.0, 'tau did not rise under the push: OTSA did not adapt'
    assert r['final_error_m'] <= 0.03, r


def test_ivb_impulse_noa_is_several_times_worse(ivb_flights):
    otsa, noa = ivb_flights['otsa'], ivb_flights['noa']
    assert noa['outcome'] == 'done' and noa['pushes'], (noa['reason'], noa['notes'])
    assert noa['max_tau_s'] < 11.0, 'NOA adapted tau to the error (nominal 9.6 s here)'
    assert noa['final_error_m'] >= 3.0 * otsa['final_error_m'], (noa, otsa)


def test_on_done_land_and_disarm_end_disarmed_on_the_ground(ivb_flights):
    for mode, how in (('otsa', 'land'), ('noa', 'disarm')):
        r = ivb_flights[mode]
        assert r['disarmed'], f'on_done {how}: still armed: {r}'
        assert r['landed_on'] in ('pad', 'ground'), f'on_done {how}: no touchdown seen: {r}'
        assert r['touchdown_error_m'] is not None and r['touchdown_error_m'] < 0.5, r


def _start_landing(graph):
    graph.wait_for_position()
    graph.takeoff()
    graph.reposition()
    graph.spin_for(2.0)
    ok, message = graph.start_maneuver()
    assert ok, message
    assert graph.spin_until(lambda: graph.planner_state == 'LANDING', 5.0)


def test_pilot_takeover_is_not_undone_when_guided_returns(make_graph):
    graph = make_graph('ivb_impulse', 'otsa')
    _start_landing(graph)
    graph.spin_for(1.5)
    gcs = graph.gcs
    gcs.set_mode('LOITER')
    assert graph.spin_until(lambda: graph.state('vehicle/mode') == 'LOITER', 5.0)
    assert graph.spin_until(lambda: graph.planner_state == 'ABORTED', 3.0), \
        f'the planner did not abort on the take-over: {graph.planner_state}'

    def sticks(roll):
        return lambda: gcs.rc_override(roll=roll)
    taken = graph.bridge_position()
    graph.spin_for(1.0, sticks(1600))           # the pilot flies it sideways
    graph.spin_for(3.0, sticks(1500))           # and lets it stop
    left = graph.bridge_position()
    moved = float(np.linalg.norm(left[:2] - taken[:2]))
    # more than the 0.3 m tolerance, less than the bridge's max_setpoint_distance (2 m),
    # so that a forwarded hold at the abort point would be flown, not refused as too far
    assert 0.5 < moved < 1.8, f'the pilot moved the vehicle {moved:.2f} m'
    gcs.set_mode('GUIDED')
    assert graph.spin_until(lambda: graph.state('vehicle/mode') == 'GUIDED', 5.0)
    worst = [0.0]

    def watch():
        gcs.rc_override()
        worst[0] = max(worst[0], float(np.linalg.norm(graph.bridge_position() - left)))
    graph.spin_for(5.0, watch)
    gcs.release_rc()
    assert graph.planner_state == 'ABORTED'
    assert worst[0] <= 0.3, f'the old maneuver flew the vehicle {worst[0]:.2f} m from where ' \
        'the pilot left it'


def test_planner_killed_mid_maneuver_the_watchdog_stops_the_vehicle(make_graph):
    graph = make_graph('ivb_impulse', 'otsa', planner=False)
    planner = subprocess.Popen(
        [sys.executable, '-m', 'dmp_otsa_ros.nodes.planner_node', '--ros-args',
         '--params-file', config_path('planner.yaml')], env=dict(os.environ),
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _start_landing(graph)
        graph.spin_for(2.0)
        planner.send_signal(signal.SIGKILL)
        planner.wait(5.0)
        killed_at = graph.bridge_position()
        graph.spin_for(6.0)
        rest = graph.bridge_position()
        speed = float(np.linalg.norm(graph.latest('vehicle/odometry')[8:11]))
        events = [r[1] for r in graph.log.rows['vehicle/event']]
        assert any('watchdog' in e for e in events), events
        assert speed < 0.15, f'still moving at {speed:.2f} m/s'
        assert np.linalg.norm(rest - killed_at) <= 1.5, (rest, killed_at)
    finally:
        if planner.poll() is None:
            planner.kill()


class TcpRelay:
    """A TCP relay on 127.0.0.1 between the bridge and the SITL that a test can cut."""

    def __init__(self, upstream_port: int):
        self.upstream_port = upstream_port
        self.server = socket.create_server(('127.0.0.1', 0))
        self.port = self.server.getsockname()[1]
        self.server.settimeout(0.2)
        self.enabled = threading.Event()
        self.enabled.set()
        self._pairs = []
        self._stop = False
        self._thread = threading.Thread(target=self._accept, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f'tcp:127.0.0.1:{self.port}'

    def _accept(self):
        while not self._stop:
            try:
                client, _ = self.server.accept()
            except OSError:
                continue
            if not self.enabled.is_set():
                client.close()
                continue
            upstream = socket.create_connection(('127.0.0.1', self.upstream_port))
            self._pairs.append((client, upstream))
            for a, b in ((client, upstream), (upstream, client)):
                threading.Thread(target=self._pipe, args=(a, b), daemon=True).start()

    @staticmethod
    def _pipe(a, b):
        try:
            while True:
                data = a.recv(65536)
                if not data:
                    break
                b.sendall(data)
        except OSError:
            pass
        for s in (a, b):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()

    def cut(self):
        """Close every connection and refuse new ones until :meth:`restore`."""
        self.enabled.clear()
        for pair in self._pairs:
            for s in pair:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
        self._pairs.clear()

    def restore(self):
        self.enabled.set()

    def close(self):
        self._stop = True
        self.cut()
        self.server.close()


def test_link_loss_is_reported_not_resumed_and_reconnected(make_graph, rig):
    relay = TcpRelay(rig.ready().port(0))
    try:
        graph = make_graph('ivb_impulse', 'otsa', url=relay.url)
        _start_landing(graph)
        graph.spin_for(1.5)
        relay.cut()
        assert graph.spin_until(lambda: graph.state('vehicle/link') is False, 6.0), \
            'the bridge did not report the lost link'
        assert graph.spin_until(lambda: graph.planner_state == 'ABORTED', 3.0)
        graph.spin_for(5.0)
        relay.restore()
        assert graph.spin_until(lambda: graph.state('vehicle/link') is True, 20.0), \
            'the bridge did not reconnect by itself'
        forwarded = graph.bridge.bridge.counters.values.get('forwarded', 0)
        graph.spin_for(3.0)
        assert graph.bridge.bridge.counters.values.get('forwarded', 0) == forwarded, \
            'setpoints of the interrupted maneuver were forwarded after the link came back'
        assert graph.bridge.bridge.gate.state.value != 'FORWARDING'
        events = ' | '.join(r[1] for r in graph.log.rows['vehicle/event'])
        assert 'link lost' in events, events
        assert graph.land_and_wait(40.0), 'could not land after the link came back'
    finally:
        relay.close()


def test_a_push_goes_where_the_scenario_says_at_any_heading(make_graph):
    """SIM_SHOVE is in the body frame: the harness turns an ENU push with the yaw."""
    graph = make_graph('ivb_impulse', 'otsa', planner=False)
    graph.wait_for_position()
    graph.takeoff()
    graph.reposition()
    hold = np.array(graph.scenario.vehicle_start, dtype=float)
    for yaw in (0.0, math.pi / 2):
        graph.spin_for(6.0, lambda: graph.gcs.goto(hold, yaw))     # turn, settle
        odom = graph.latest('vehicle/odometry')
        assert abs(math.remainder(quat_xyzw_to_yaw(odom[4:8]) - yaw, 2 * math.pi)) < 0.1
        start = graph.bridge_position()
        graph.gcs.shove((1.5, 0.0, 0.0), 1.0, quat_xyzw_to_yaw(odom[4:8]))   # push east
        worst = [np.zeros(3)]

        def track():
            d = graph.bridge_position() - start
            if np.linalg.norm(d[:2]) > np.linalg.norm(worst[0][:2]):
                worst[0] = d
        graph.spin_for(2.0, track)
        d = worst[0]
        assert np.linalg.norm(d[:2]) > 0.1, f'yaw {yaw:.2f}: the push did not move it ({d})'
        angle = math.degrees(math.atan2(d[1], d[0]))
        assert abs(angle) < 25.0, f'yaw {yaw:.2f}: pushed east, moved towards {angle:.0f} deg'
