"""
Fixtures for the MAVLink tests: a fake ArduCopter peer and bridges talking to it.

Every peer binds its own UDP port on 127.0.0.1 (port 0, read back), so tests
never collide; bridges connect with ``udpout:127.0.0.1:<that port>``.
"""

from __future__ import annotations

import os
import sys
import time

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from fake_ardupilot import FakeArduCopter  # noqa: E402

from dmp_otsa_ros.mavlink.bridge import Bridge  # noqa: E402
from dmp_otsa_ros.mavlink.config import BridgeConfig  # noqa: E402


class Recorder:
    """
    A bridge with its callbacks recorded, ticked by :meth:`run_until`.

    ``tick_clock=True`` gives the bridge a clock that advances ``period`` per tick
    of :meth:`run_until`, whatever the wall clock does: its timers (watchdog,
    timeouts) then count ticks, so a stalled, loaded machine cannot trip them.
    """

    def __init__(self, peer: FakeArduCopter, tick_clock: bool = False, **config):
        self.ticks_time = 1000.0
        clock = (lambda: self.ticks_time) if tick_clock else time.monotonic
        self.events: list[tuple[str, str]] = []
        self.odometry = []
        self.statuses = []
        config.setdefault('fcu_url', peer.url)
        self.bridge = Bridge(BridgeConfig(**config),
                             on_odometry=self.odometry.append, on_status=self.statuses.append,
                             on_event=lambda level, text: self.events.append((level, text)),
                             clock=clock)

    def run_until(self, predicate, timeout: float = 5.0, period: float = 0.01,
                  each=None) -> bool:
        """
        Tick at 1/period Hz until ``predicate()`` holds (True) or ``timeout`` s pass.

        ``each()``, if given, is called before every tick (e.g. to stream setpoints).
        """
        deadline = time.monotonic() + timeout
        while True:
            self.ticks_time += period
            if each is not None:
                each()
            self.bridge.tick()
            if predicate():
                return True
            if time.monotonic() > deadline:
                return False
            time.sleep(period)

    def run_for(self, seconds: float):
        self.run_until(lambda: False, seconds)

    def texts(self, level: str | None = None) -> list[str]:
        return [text for lvl, text in self.events if level is None or lvl == level]

    def connect(self, timeout: float = 5.0):
        """Tick until the link is up and odometry flows."""
        assert self.run_until(lambda: self.bridge.link.up and self.odometry, timeout), \
            f'no link/odometry: {self.events}'


@pytest.fixture
def peer():
    p = FakeArduCopter()
    yield p
    p.close()


@pytest.fixture
def make_bridge():
    made = []

    def make(peer, **config) -> Recorder:
        rec = Recorder(peer, **config)
        made.append(rec)
        return rec

    yield make
    for rec in made:
        rec.bridge.close()
