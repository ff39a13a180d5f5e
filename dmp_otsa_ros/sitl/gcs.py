"""
A ground-station MAVLink link to the SITL: disturbances and a pilot. No ROS here.

:class:`GroundStation` talks to ``SERIAL1`` of a :class:`~.process.SitlProcess` as
system 255 (a GCS), the way a pilot's radio link would: it sets the simulator's
disturbance parameters (``SIM_SHOVE_*``, ``SIM_WIND_*``), switches flight modes and
sends RC overrides. A reader thread keeps the link drained and remembers the last
heartbeat and parameter values.

Frames: the push is given in ENU (x east, y north, z up) as an acceleration and sent
in the SITL's body frame (x forward, y right, z down) with the vehicle's yaw
(:func:`enu_accel_to_body_frd`); the wind as an ENU direction it blows *towards*,
sent as ``SIM_WIND_DIR``, the compass bearing it blows *from*.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Dict, Optional, Sequence

import numpy as np
from pymavlink import mavutil

from dmp_otsa_ros.mavlink.protocol import mode_number
from dmp_otsa_ros.mavlink.setpoint import MASK_POS_VEL_YAW, Setpoint, position_target

__all__ = ['PAPER_MASS', 'enu_accel_to_body_frd', 'wind_from_bearing_deg', 'GroundStation']

mav = mavutil.mavlink
PAPER_MASS = 1.5          # kg, the paper's vehicle: a force F (N) is the acceleration F / 1.5
GCS_SYSTEM_ID = 255


def enu_accel_to_body_frd(accel_enu, yaw_enu: float) -> np.ndarray:
    """
    Turn an ENU acceleration (m/s^2) into the body frame FRD of a level vehicle.

    ``yaw_enu``: rad, counter-clockwise from east (REP-103). ENU -> NED swaps x and y
    and negates z; the NED heading is pi/2 - yaw; FRD x = cos(h) N + sin(h) E,
    y = -sin(h) N + cos(h) E, z = down.
    """
    a = np.asarray(accel_enu, dtype=float).reshape(3)
    north, east, down = a[1], a[0], -a[2]
    heading = math.pi / 2.0 - float(yaw_enu)
    c, s = math.cos(heading), math.sin(heading)
    return np.array([c * north + s * east, -s * north + c * east, down])


def wind_from_bearing_deg(towards_enu_rad: float) -> float:
    """``SIM_WIND_DIR`` (deg, compass bearing the wind comes *from*) of an ENU direction."""
    towards_bearing = 90.0 - math.degrees(towards_enu_rad)
    return (towards_bearing + 180.0) % 360.0


class GroundStation:
    """A GCS link (system 255) to the SITL's ``SERIAL1``; see the module docstring."""

    def __init__(self, url: str, target_system: int = 1, timeout: float = 30.0):
        self.url, self.timeout = url, float(timeout)
        self.conn = None
        self.target = (target_system, 1)
        self._lock = threading.Lock()
        self._params: Dict[str, float] = {}
        self._param_event = threading.Condition()
        self.heartbeat = None
        self._closed = False
        self._reader: Optional[threading.Thread] = None

    def connect(self) -> None:
        """
        Open the link (on first use): retried until ``timeout``, then RuntimeError.

        The SITL opens SERIAL1 only once a client is on SERIAL0, so this waits for
        the bridge to be connected first.
        """
        if self.conn is not None:
            return
        deadline = time.monotonic() + self.timeout
        while self.conn is None:
            try:
                self.conn = mavutil.mavlink_connection(
                    self.url, source_system=GCS_SYSTEM_ID,
                    source_component=mav.MAV_COMP_ID_MISSIONPLANNER, retries=0)
            except OSError as exc:
                if time.monotonic() > deadline:
                    raise RuntimeError(f'ground-station link {self.url}: {exc}') from None
                time.sleep(0.5)
        self._reader = threading.Thread(target=self._read, daemon=True, name='sitl-gcs')
        self._reader.start()
        while self.heartbeat is None:
            if time.monotonic() > deadline:
                raise RuntimeError(f'no heartbeat from the autopilot on {self.url} within '
                                   f'{self.timeout:g} s')
            time.sleep(0.05)

    def _read(self) -> None:
        while not self._closed:
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.2)
            except (OSError, ValueError):
                if self._closed:
                    return
                time.sleep(0.2)
                continue
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == 'HEARTBEAT' and msg.get_srcComponent() == 1:
                self.heartbeat = msg
            elif kind == 'PARAM_VALUE':
                with self._param_event:
                    self._params[msg.param_id] = float(msg.param_value)
                    self._param_event.notify_all()

    def _send(self, msg) -> None:
        self.connect()
        with self._lock:
            self.conn.mav.send(msg)

    def set_param(self, name: str, value: float, timeout: float = 3.0) -> None:
        """PARAM_SET and wait for the autopilot's PARAM_VALUE echo (RuntimeError if none)."""
        deadline = time.monotonic() + timeout
        while True:
            with self._param_event:
                self._params.pop(name, None)
            self._send(mav.MAVLink_param_set_message(
                *self.target, name.encode(), float(value), mav.MAV_PARAM_TYPE_REAL32))
            with self._param_event:
                self._param_event.wait_for(lambda: name in self._params, 0.5)
                if name in self._params:
                    return
            if time.monotonic() > deadline:
                raise RuntimeError(f'PARAM_SET {name} = {value:g}: no PARAM_VALUE echo within '
                                   f'{timeout:g} s')

    def shove(self, accel_enu: Sequence[float], duration: float, yaw_enu: float) -> np.ndarray:
        """
        Push the vehicle: ``accel_enu`` (m/s^2) for ``duration`` s; returns the FRD vector.

        ``SIM_SHOVE_X/Y/Z`` are set first; ``SIM_SHOVE_TIME`` (ms) starts the push.
        """
        frd = enu_accel_to_body_frd(accel_enu, yaw_enu)
        for axis, value in zip('XYZ', frd):
            self.set_param(f'SIM_SHOVE_{axis}', float(value))
        self.set_param('SIM_SHOVE_TIME', float(round(duration * 1000.0)))
        return frd

    def wind(self, speed: float, towards_enu_rad: float, turbulence: float = 0.0) -> None:
        """Steady wind of ``speed`` m/s blowing towards ``towards_enu_rad``, down to the ground."""
        self.set_param('SIM_WIND_T', 1.0)
        self.set_param('SIM_WIND_TURB', float(turbulence))
        self.set_param('SIM_WIND_DIR', wind_from_bearing_deg(towards_enu_rad))
        self.set_param('SIM_WIND_SPD', float(speed))

    def set_mode(self, name: str) -> None:
        """Switch the flight mode (SET_MODE, as a pilot's switch does)."""
        self._send(mav.MAVLink_set_mode_message(self.target[0],
                                                mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                                mode_number(name)))

    def goto(self, position_enu: Sequence[float], yaw_enu: float) -> None:
        """Send a GUIDED position target (ENU m, zero velocity), as a GCS's "fly here"."""
        sp = Setpoint(np.asarray(position_enu, dtype=float), np.zeros(3), np.zeros(3),
                      float(yaw_enu))
        self._send(position_target(sp, 0, *self.target, MASK_POS_VEL_YAW))

    def rc_override(self, roll: int = 1500, pitch: int = 1500, throttle: int = 1500,
                    yaw: int = 1500) -> None:
        """RC_CHANNELS_OVERRIDE of the four sticks (PWM us; throttle 1500 = hold height)."""
        self._send(mav.MAVLink_rc_channels_override_message(
            *self.target, roll, pitch, throttle, yaw, 0, 0, 0, 0))

    def release_rc(self) -> None:
        """Give the sticks back (0 = no override)."""
        self._send(mav.MAVLink_rc_channels_override_message(*self.target, 0, 0, 0, 0,
                                                            0, 0, 0, 0))

    def close(self) -> None:
        """Stop the reader and close the link."""
        self._closed = True
        if self._reader is not None:
            self._reader.join(1.0)
        if self.conn is not None:
            try:
                self.conn.close()
            except OSError:
                pass
