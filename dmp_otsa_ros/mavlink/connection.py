"""
The byte link to the autopilot: open it from ``fcu_url``, and reopen it when it drops.

A serial port that disappears (USB unplugged, an FTDI reset) or a TCP connection
that the other end closes is closed here and reopened with back-off: the first
retry after :data:`BACKOFF_FIRST` s, each failed one doubling the wait up to
:data:`BACKOFF_MAX` s. UDP has no connection to lose (the link state machine
notices the silence); it is never reopened. Every drop, failed retry and reopen
is reported through ``on_event``. No ROS here, no threads: :meth:`Connection.recv_msg`
and :meth:`Connection.send` do the work, from the bridge's tick.

pymavlink's own ``autoreconnect`` is not used: it sleeps (1 s a try, six tries)
inside ``recv``, which would stop the whole node.
"""

from __future__ import annotations

import math
from typing import Callable

from dmp_otsa_ros.mavlink.protocol import FcuUrl, open_connection

__all__ = ['Connection', 'BACKOFF_FIRST', 'BACKOFF_MAX', 'REOPENABLE']

BACKOFF_FIRST = 0.5     # s: first retry after a drop
BACKOFF_MAX = 5.0       # s: retries at most this far apart
REOPENABLE = ('tcp', 'serial')


class LinkDropped(ConnectionError):
    """The other end closed the connection (TCP EOF or reset)."""


def _raise_dropped(what: str):
    def handler():
        raise LinkDropped(what)
    return handler


class Connection:
    """
    One pymavlink ``mavfile`` that is reopened when it drops (module docstring).

    Parameters
    ----------
    url : FcuUrl
    system_id, component_id : int      our MAVLink ids
    signing_key : bytes or None
    on_event : callable(level, text)
    mavfile : optional                 an open mavfile to use (tests); never reopened

    """

    def __init__(self, url: FcuUrl, system_id: int, component_id: int,
                 signing_key: bytes | None = None, on_event: Callable | None = None,
                 mavfile=None):
        self.url = url
        self._ids = (system_id, component_id)
        self._key = signing_key
        self._event = on_event or (lambda level, text: None)
        self.reopenable = mavfile is None and url.kind in REOPENABLE
        self.drops = 0
        self.reopens = 0
        self.received = self.sent = 0    # messages, for diagnostics
        self.backoff = BACKOFF_FIRST
        self.next_try = math.inf
        # at start-up a link that cannot be opened is an error (the node refuses to start)
        self.mavfile = mavfile if mavfile is not None else self._open(retries=3)

    @property
    def is_open(self) -> bool:
        """Whether a connection is open now (False between a drop and its reopen)."""
        return self.mavfile is not None

    def _open(self, retries: int = 1):
        conn = open_connection(self.url, *self._ids, signing_key=self._key, retries=retries)
        if self.url.kind == 'tcp':
            # EOF or a reset: raise, so the drop is handled here, without pymavlink's sleeps
            conn.handle_eof = _raise_dropped('the autopilot closed the TCP connection')
            conn.handle_disconnect = _raise_dropped('TCP connection reset')
        return conn

    def drop(self, reason: str, now: float):
        """Close the connection after an error; reopen it later (if it can be)."""
        if self.mavfile is None:
            return
        try:
            self.mavfile.close()
        except OSError:
            pass
        self.drops += 1
        if not self.reopenable:
            self.mavfile = None
            self._event('error', f'MAVLink connection {self.url.device} lost: {reason}; '
                        'it cannot be reopened')
            return
        self.mavfile = None
        self.backoff = BACKOFF_FIRST
        self.next_try = now + self.backoff
        self._event('error', f'MAVLink connection {self.url.device} lost: {reason}; '
                    f'reopening in {self.backoff:g} s')

    def _try_reopen(self, now: float):
        if not self.reopenable or now < self.next_try:
            return
        try:
            self.mavfile = self._open()
        except (OSError, ValueError) as exc:
            self.backoff = min(2.0 * self.backoff, BACKOFF_MAX)
            self.next_try = now + self.backoff
            self._event('warn', f'MAVLink connection {self.url.device}: reopen failed '
                        f'({exc}); next try in {self.backoff:g} s')
            return
        self.reopens += 1
        self.next_try = math.inf
        self._event('info', f'MAVLink connection {self.url.device} reopened; waiting for the '
                    'autopilot\'s heartbeat')

    def recv_msg(self, now: float):
        """
        Return the next message (or BAD_DATA), None if nothing is waiting or the link is closed.

        Raises nothing: a receive error on TCP or serial drops the connection; on UDP
        it is raised as OSError for the caller to report (nothing to reopen).
        """
        if self.mavfile is None:
            self._try_reopen(now)
            return None
        try:
            msg = self.mavfile.recv_msg()
        except (OSError, ValueError) as exc:
            if self.url.kind in REOPENABLE:
                self.drop(str(exc) or type(exc).__name__, now)
                return None
            raise
        if msg is not None:
            self.received += 1
        return msg

    def send(self, msg, now: float) -> bool:
        """Send ``msg``; False if the link is closed or the send failed (then it is dropped)."""
        if self.mavfile is None:
            return False
        try:
            self.mavfile.mav.send(msg)
        except OSError as exc:
            if self.url.kind in REOPENABLE:
                self.drop(f'send failed: {exc}', now)
                return False
            raise
        if getattr(self.mavfile, 'portdead', False):     # pymavlink's serial write error
            self.drop('serial write failed (port gone)', now)
            return False
        self.sent += 1
        return True

    def close(self):
        """Close for good (no reopen)."""
        self.reopenable = False
        if self.mavfile is not None:
            try:
                self.mavfile.close()
            except OSError:
                pass
            self.mavfile = None
