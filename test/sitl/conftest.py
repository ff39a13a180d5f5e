"""
One ArduPilot Copter SITL for the whole session, and landing graphs on it.

The SITL is found the way docs/interface.md says (``$ARDUPILOT_SITL``, else
``arducopter`` on PATH); without one every test here is skipped with the reason.
Tests share the autopilot (its EKF takes ~40 s to settle once) and each flies from
the ground: a fresh take-off per test. A test that leaves the vehicle armed gets it
landed on teardown; if that fails, the next test starts a fresh SITL.
"""

from __future__ import annotations

import pytest
import rclpy

from dmp_otsa_ros.sitl import SitlProcess, find_binary, how_to_get_sitl


class Rig:
    """The session's SITL, restarted when a test left it unusable."""

    def __init__(self):
        self.sitl = None
        self.gcs = None
        self.dirty = False

    def ready(self) -> SitlProcess:
        if self.sitl is not None and (self.dirty or not self.sitl.running):
            self.close()
        if self.sitl is None:
            from dmp_otsa_ros.sitl.gcs import GroundStation
            self.sitl = SitlProcess().start()
            self.gcs = GroundStation(self.sitl.gcs_url)
            self.dirty = False
        return self.sitl

    def close(self):
        if self.gcs is not None:
            self.gcs.close()
            self.gcs = None
        if self.sitl is not None:
            self.sitl.stop()
            self.sitl = None


@pytest.fixture(scope='session')
def rig():
    if find_binary() is None:
        pytest.skip(how_to_get_sitl())
    r = Rig()
    yield r
    r.close()


@pytest.fixture(scope='session')
def ros_context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def make_graph(rig, ros_context):
    """
    Return a factory of SitlGraphs on the session's SITL.

    ``make_graph(scenario='ivb_impulse', mode='otsa', url=None, **kw)`` -> SitlGraph.

    The SITL serves one client on SERIAL0 at a time: close a graph (``graph.close()``)
    before making the next one in the same test.
    """
    from dmp_otsa_ros.sitl.graph import SitlGraph
    made = []

    def make(scenario='ivb_impulse', mode='otsa', url=None, **kwargs):
        sitl = rig.ready()
        lines = []
        graph = SitlGraph(url or sitl.url, rig.gcs, scenario, mode, context=ros_context,
                          say=lines.append, **kwargs)
        graph.lines = lines
        made.append(graph)
        return graph

    yield make
    for graph in made:
        if graph.closed:
            continue
        try:
            if graph.state('vehicle/armed') and not graph.land_and_wait(40.0):
                rig.dirty = True
        finally:
            graph.close()
