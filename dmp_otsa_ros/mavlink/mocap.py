"""
Motion capture out: ``vehicle/mocap_pose`` to the EKF as VISION_POSITION_ESTIMATE or ODOMETRY.

A pose is forwarded when its frame is ``map_frame``, it is finite with a unit
quaternion and a plausible position, its stamp is newer than the last one sent,
not older than ``state_timeout`` against the receiver's clock (when the node
gives it) and not from the future by more than that, and the rate limit
``mocap_max_rate_hz`` allows it. Anything else is dropped with the reason
(counted in ``dropped_mocap``, logged at most every 2 s per kind).

``mocap_message: odometry`` sends ODOMETRY (:func:`~.telemetry.odometry_estimate`),
which carries a velocity: the difference of this pose and the previous one that
passed the checks (rate-limited ones included), when that one is at most
``state_timeout`` older. The first pose after a gap only primes the difference
(not sent, counted in ``mocap_priming``): ArduPilot fuses the velocity as it comes,
so a made-up one (zero, NaN) is never sent.
"""

from __future__ import annotations

import math

import numpy as np

from dmp_otsa_ros.mavlink.telemetry import (MAX_POSITION_M, odometry_estimate,
                                            vision_position_estimate)

__all__ = ['MocapForwarder']


class MocapForwarder:
    """Forward motion-capture poses (module docstring); ``bridge`` is the shared context."""

    def __init__(self, bridge):
        self.b = bridge
        self._last_sent = -math.inf
        self._last_usec = -1
        self._previous = None      # (stamp, position) of the last pose that passed the checks

    def _drop(self, key: str, text: str) -> tuple[bool, str]:
        self.b.counters.add('dropped_mocap')
        return self.b.refuse('mocap_' + key, f'mocap pose dropped: {text}')

    def on_pose(self, stamp: float, position, orientation, frame_id: str,
                ros_now: float | None = None) -> tuple[bool, str]:
        """Forward one pose (ENU ``map``, xyzw); return (sent, why not)."""
        b = self.b
        cfg = b.config
        if cfg.mocap_message == 'none':
            return False, 'mocap_message is none'
        if frame_id != cfg.map_frame:
            return self._drop('frame', f'frame_id {frame_id!r}, expected {cfg.map_frame!r}')
        if not math.isfinite(stamp):
            return self._drop('bad', f'stamp {stamp!r} is not finite')
        if ros_now is not None:
            age = float(ros_now) - float(stamp)
            if age > cfg.state_timeout:
                return self._drop('stale', f'stamp {age:.2f} s old (state_timeout '
                                  f'{cfg.state_timeout:g} s)')
            if -age > cfg.state_timeout:
                return self._drop('future', f'stamp {-age:.2f} s in the future')
        pos = np.asarray(position, dtype=float)
        if pos.shape == (3,) and np.all(np.isfinite(pos)) \
                and np.max(np.abs(pos)) > MAX_POSITION_M:
            return self._drop('bad', f'position {pos.tolist()} is implausible (beyond '
                              f'{MAX_POSITION_M:g} m)')
        velocity = None
        if cfg.mocap_message == 'odometry':
            previous = self._previous
            if previous is not None and stamp <= previous[0]:
                return self._drop('order', 'stamp not newer than the previous one')
            if pos.shape == (3,) and np.all(np.isfinite(pos)):
                self._previous = (float(stamp), pos.copy())
            if previous is None or stamp - previous[0] > cfg.state_timeout:
                b.counters.add('mocap_priming')
                return False, 'first pose after a gap: primes the ODOMETRY velocity'
            velocity = (pos - previous[1]) / (stamp - previous[0])
        rate = cfg.mocap_max_rate_hz
        if rate > 0.0 and b.now - self._last_sent < 0.999 / rate:
            return False, 'rate limited'
        usec = int(round(stamp * 1e6))
        if usec <= self._last_usec:
            return self._drop('order', 'stamp not newer than the previous one')
        try:
            if velocity is None:
                msg = vision_position_estimate(usec, position, orientation)
            else:
                msg = odometry_estimate(usec, position, orientation, velocity,
                                        cfg.mocap_quality)
        except ValueError as exc:
            return self._drop('bad', str(exc))
        b.send(msg)
        self._last_sent, self._last_usec = b.now, usec
        b.counters.add('mocap_sent')
        return True, ''
