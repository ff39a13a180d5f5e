"""
MAVLink 2 plumbing: the dialect, ArduPilot Copter constants, connections, signing keys.

Everything that touches pymavlink's global state is here. pymavlink picks the
wire protocol from the ``MAVLINK20`` environment variable when a dialect is
selected, so it is set before ``mavutil`` is imported and the dialect is
selected again on every :func:`open_connection` (another module may have
selected MAVLink 1 in between). No ROS here.
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass

os.environ.setdefault('MAVLINK20', '1')

from pymavlink import mavutil  # noqa: E402  (needs MAVLINK20 first)
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

__all__ = [
    'mav', 'mavutil', 'DIALECT',
    'COPTER_MODES', 'COPTER_MODE_NUMBERS', 'GUIDED', 'LAND', 'LOITER', 'BRAKE',
    'mode_name', 'mode_number', 'result_name', 'landed_state_name',
    'FcuUrl', 'parse_fcu_url', 'open_connection', 'load_signing_key',
    'MAV_COMP_ID_ONBOARD_COMPUTER', 'NON_VEHICLE_TYPES',
]

DIALECT = 'ardupilotmega'

#: ArduPilot Copter flight modes, custom_mode number -> name (HEARTBEAT.custom_mode).
COPTER_MODES: dict[int, str] = dict(mavutil.mode_mapping_acm)
#: name -> number.
COPTER_MODE_NUMBERS: dict[str, int] = {name: num for num, name in COPTER_MODES.items()}
GUIDED = COPTER_MODE_NUMBERS['GUIDED']   # 4
LAND = COPTER_MODE_NUMBERS['LAND']       # 9
LOITER = COPTER_MODE_NUMBERS['LOITER']   # 5
BRAKE = COPTER_MODE_NUMBERS['BRAKE']     # 17

MAV_COMP_ID_ONBOARD_COMPUTER = mav.MAV_COMP_ID_ONBOARD_COMPUTER  # 191

#: HEARTBEAT.type values that are never the autopilot we fly.
NON_VEHICLE_TYPES = frozenset({
    mav.MAV_TYPE_GCS, mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_TYPE_GIMBAL,
    mav.MAV_TYPE_ADSB, mav.MAV_TYPE_CAMERA, mav.MAV_TYPE_ANTENNA_TRACKER,
})


def mode_name(custom_mode: int) -> str:
    """Copter mode name of a HEARTBEAT ``custom_mode`` (``'MODE(n)'`` if unknown)."""
    return COPTER_MODES.get(int(custom_mode), f'MODE({int(custom_mode)})')


def mode_number(name: str) -> int:
    """Copter custom_mode number of a mode name (case-insensitive); ValueError if unknown."""
    key = str(name).upper()
    if key not in COPTER_MODE_NUMBERS:
        raise ValueError(f'unknown ArduPilot Copter mode {name!r}; known: '
                         f'{sorted(COPTER_MODE_NUMBERS)}')
    return COPTER_MODE_NUMBERS[key]


def _enum_name(enum: str, value: int) -> str:
    entry = mav.enums[enum].get(int(value))
    return entry.name if entry is not None else f'{enum}({int(value)})'


def result_name(result: int) -> str:
    """Name of a MAV_RESULT value, e.g. ``4 -> 'MAV_RESULT_FAILED'``."""
    return _enum_name('MAV_RESULT', result)


def landed_state_name(state: int) -> str:
    """Short name of a MAV_LANDED_STATE value: ``'ON_GROUND'``, ``'IN_AIR'``, ..."""
    return _enum_name('MAV_LANDED_STATE', state).replace('MAV_LANDED_STATE_', '')


@dataclass(frozen=True)
class FcuUrl:
    """A parsed ``fcu_url``: pymavlink's device string and a serial baud rate."""

    device: str
    baud: int
    kind: str   # 'udpin', 'udpout', 'tcp', 'tcpin' or 'serial'


_SERIAL_RE = re.compile(r'^(?P<dev>(/|COM|com)[^:,]*)(?:[:,](?P<baud>\d+))?$')


def parse_fcu_url(url: str, default_baud: int = 921600) -> FcuUrl:
    """
    Parse an ``fcu_url``; raise ValueError naming it if it is none of the forms.

    Forms: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``,
    ``tcpin:HOST:PORT``, ``/dev/ttyACM0:921600`` or ``/dev/ttyACM0,921600``.
    """
    url = str(url).strip()
    for kind in ('udpin', 'udpout', 'tcpin', 'tcp'):
        if url.startswith(kind + ':'):
            rest = url[len(kind) + 1:]
            host, _, port = rest.rpartition(':')
            if not host or not port.isdigit() or int(port) > 65535:
                raise ValueError(f'parameter fcu_url = {url!r} is invalid: expected '
                                 f'{kind}:HOST:PORT')
            return FcuUrl(f'{kind}:{host}:{int(port)}', default_baud, kind)
    match = _SERIAL_RE.match(url)
    if match:
        baud = int(match.group('baud')) if match.group('baud') else default_baud
        if baud <= 0:
            raise ValueError(f'parameter fcu_url = {url!r} is invalid: baud must be > 0')
        return FcuUrl(match.group('dev'), baud, 'serial')
    raise ValueError(f'parameter fcu_url = {url!r} is invalid: expected udpin:HOST:PORT, '
                     'udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or /dev/DEVICE:BAUD')


def open_connection(url: FcuUrl, system_id: int, component_id: int,
                    signing_key: bytes | None = None, link_id: int = 0, retries: int = 3):
    """
    Open a MAVLink 2 connection (a pymavlink ``mavfile``).

    ``retries``: TCP connection attempts, 1 s apart (1: one attempt, no wait).
    pymavlink's own reconnect is off (it would sleep inside ``recv``); see
    :mod:`dmp_otsa_ros.mavlink.connection`.

    With ``signing_key`` every outgoing message is signed and every incoming
    message that is unsigned or wrongly signed is rejected: pymavlink's parser
    then returns a ``BAD_DATA`` message with reason ``'Invalid signature'``.
    """
    if url.kind == 'serial':
        try:
            import serial  # noqa: F401  (pyserial, pymavlink's serial back-end)
        except ImportError:
            raise RuntimeError(f'fcu_url {url.device!r} is a serial port but pyserial is not '
                               'installed (pip install pyserial)') from None
    conn = mavutil.mavlink_connection(url.device, baud=url.baud, source_system=system_id,
                                      source_component=component_id, dialect=DIALECT,
                                      autoreconnect=False, retries=retries)
    if not isinstance(conn.mav, mav.MAVLink):
        # Another module selected MAVLink 1 after our import: force version 2.
        conn.mav = mav.MAVLink(conn, srcSystem=system_id, srcComponent=component_id)
        conn.mav.robust_parsing = True
    conn.WIRE_PROTOCOL_VERSION = '2.0'
    conn.first_byte = False
    conn.mav.robust_parsing = True
    if signing_key is not None:
        conn.setup_signing(signing_key, sign_outgoing=True,
                           allow_unsigned_callback=lambda _mav, _msg_id: False,
                           link_id=link_id)
    return conn


def load_signing_key(path: str) -> tuple[bytes, list[str]]:
    """
    Read a MAVLink 2 signing key: a file of 64 hexadecimal characters or of 32 raw bytes.

    Returns ``(key, warnings)``; the warnings name a key file that other users
    can read. Raises ValueError naming the file for anything else.
    """
    try:
        with open(path, 'rb') as handle:
            data = handle.read(4096)
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise ValueError(f'parameter signing_key_file = {path!r} cannot be read: {exc}') from None
    warnings = []
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        warnings.append(f'signing key file {path!r} is readable by other users '
                        f'(mode {stat.S_IMODE(mode):o}); chmod 600 it')
    text = data.strip()
    if len(text) == 64 and re.fullmatch(rb'[0-9a-fA-F]{64}', text):
        return bytes.fromhex(text.decode('ascii')), warnings
    if len(data) == 32:
        return bytes(data), warnings
    raise ValueError(f'parameter signing_key_file = {path!r} is invalid: expected 64 hex '
                     f'characters or 32 raw bytes, found {len(data)} bytes')
