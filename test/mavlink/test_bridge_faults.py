"""
The bridge rows of docs/fault_matrix.md: bad input, reboots, restarts, fuzz, signing.

Every row ends in a named refusal or a safe hold; none forwards a wild setpoint.
"""

import math
import os
import random
import time

import numpy as np
import pytest

from fake_ardupilot import FakeArduCopter
from test_mavlink_bridge import ready, sp

from dmp_otsa_ros.mavlink.bridge import Bridge
from dmp_otsa_ros.mavlink.config import BRIDGE_PARAM_SPECS, BridgeConfig
from dmp_otsa_ros.mavlink.protocol import mav, mavutil

Q = (0.0, 0.0, 0.0, 1.0)


# ---------------------------------------------------------------- planner/setpoint

@pytest.mark.parametrize('field, bad, why', [
    ('position', (0.0, math.nan, 1.5), 'non-finite position'),
    ('position', (math.inf, 0.0, 1.5), 'non-finite position'),
    ('velocity', (0.0, -math.inf, 0.0), 'non-finite velocity'),
    ('acceleration', (math.nan, 0.0, 0.0), 'non-finite acceleration'),
    ('yaw', math.inf, 'non-finite yaw'),
    ('position', (1.0e6, 0.0, 1.5), 'max_setpoint_distance'),      # absurd: refused
])
def test_setpoint_non_finite_or_absurd_refused(peer, make_bridge, field, bad, why):
    rec = make_bridge(peer, setpoint_timeout=5.0)
    ready(rec, peer)
    args = dict(pos=(0.0, 0.0, 1.5))
    args[{'position': 'pos', 'velocity': 'vel', 'acceleration': 'acc'}.get(field, field)] = bad
    n = len(peer.setpoints)
    ok, text = rec.bridge.on_setpoint(sp(**args))
    assert not ok and why in text
    rec.run_for(0.2)
    assert len(peer.setpoints) == n


def test_setpoint_absurd_speed_clamped_never_wild(peer, make_bridge):
    rec = make_bridge(peer, setpoint_timeout=5.0)
    ready(rec, peer)
    ok, _ = rec.bridge.on_setpoint(sp((0.0, 0.0, 1.5), vel=(500.0, 0.0, -90.0),
                                      acc=(1e4, 0.0, 0.0)))
    assert ok and any('setpoint clamped' in t for t in rec.texts('warn'))
    assert rec.run_until(lambda: peer.setpoints, 2.0)
    msg = peer.setpoints[-1][1]
    assert math.hypot(msg.vx, msg.vy) <= 2.0 + 1e-6 and abs(msg.vz) <= 1.0 + 1e-6
    assert math.sqrt(msg.afx ** 2 + msg.afy ** 2 + msg.afz ** 2) <= 3.0 + 1e-6


def test_setpoint_stale_future_and_out_of_order_refused(peer, make_bridge):
    rec = make_bridge(peer, setpoint_timeout=0.5)
    ready(rec, peer)
    b, here = rec.bridge, sp(peer.enu_position())
    assert b.on_setpoint(here, stamp=100.0, ros_now=100.1)[0]
    ok, why = b.on_setpoint(here, stamp=99.9, ros_now=100.2)
    assert not ok and 'out of order' in why
    ok, why = b.on_setpoint(here, stamp=100.0, ros_now=100.2)
    assert not ok and 'out of order' in why
    ok, why = b.on_setpoint(here, stamp=100.3, ros_now=101.0)
    assert not ok and 'stale' in why
    ok, why = b.on_setpoint(here, stamp=105.0, ros_now=101.0)
    assert not ok and 'in the future' in why
    ok, why = b.on_setpoint(here, stamp=math.nan, ros_now=101.0)
    assert not ok and 'not finite' in why
    assert b.on_setpoint(here, stamp=100.9, ros_now=101.0)[0]
    assert b.counters.values['refused_order'] == 2 and b.counters.values['refused_stale'] == 3


def test_only_stale_setpoints_end_in_the_watchdog_hold(peer, make_bridge):
    rec = make_bridge(peer, setpoint_timeout=0.3)
    ready(rec, peer)
    here = sp(peer.enu_position())
    rec.bridge.on_setpoint(here, stamp=10.0, ros_now=10.0)
    t = [10.0]

    def stale():
        t[0] += 0.01
        rec.bridge.on_setpoint(here, stamp=t[0] - 1.0, ros_now=t[0])

    assert rec.run_until(lambda: rec.bridge.gate.state.value == 'HOLDING', 3.0, each=stale)
    assert any('setpoint watchdog' in t for t in rec.texts('warn'))


# ---------------------------------------------------------------- vehicle/mocap_pose

@pytest.mark.parametrize('stamp, position, q, frame, why', [
    (10.0, (math.nan, 0.0, 0.5), Q, 'map', 'non-finite'),
    (10.0, (0.0, math.inf, 0.5), Q, 'map', 'non-finite'),
    (10.0, (0.0, 0.0, 0.5), (0.0, 0.0, math.nan, 1.0), 'map', 'non-finite'),
    (10.0, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0, 2.0), 'map', 'not a unit quaternion'),
    (10.0, (1.0e7, 0.0, 0.5), Q, 'map', 'implausible'),
    (10.0, (0.0, 0.0, 0.5), Q, 'odom', "frame_id 'odom'"),
    (8.0, (0.0, 0.0, 0.5), Q, 'map', 'old'),                     # stale against ros_now
    (13.0, (0.0, 0.0, 0.5), Q, 'map', 'in the future'),
    (math.nan, (0.0, 0.0, 0.5), Q, 'map', 'not finite'),
])
def test_mocap_bad_pose_dropped_with_reason(peer, make_bridge, stamp, position, q, frame, why):
    rec = make_bridge(peer, mocap_max_rate_hz=0.0)
    rec.connect()
    ok, text = rec.bridge.on_mocap(stamp, position, q, frame, ros_now=10.05)
    assert not ok and why in text, text
    assert rec.bridge.counters.values['dropped_mocap'] == 1
    rec.run_for(0.1)
    assert peer.vision == []


def test_mocap_out_of_order_dropped(peer, make_bridge):
    rec = make_bridge(peer, mocap_max_rate_hz=0.0)
    rec.connect()
    assert rec.bridge.on_mocap(10.0, (0, 0, 0.5), Q, 'map', ros_now=10.0)[0]
    ok, text = rec.bridge.on_mocap(9.99, (0, 0, 0.5), Q, 'map', ros_now=10.01)
    assert not ok and 'not newer' in text
    assert rec.run_until(lambda: len(peer.vision) == 1, 2.0)


# ---------------------------------------------------------------- autopilot reboot

@pytest.mark.parametrize('back_to_ms', [0, None])
def test_autopilot_reboot_positions_keep_flowing(peer, make_bridge, back_to_ms):
    """time_boot_ms goes back: far (to 0), or by 0.5 s (inside the reordering window)."""
    rec = make_bridge(peer)
    ready(rec, peer)
    assert rec.run_until(lambda: peer.boot_ms() > 3000, 5.0)
    rec.run_for(0.2)
    boot = peer.boot_ms() - 500 if back_to_ms is None else back_to_ms
    peer.reboot(boot)
    n = len(rec.odometry)
    assert rec.run_until(lambda: len(rec.odometry) > n + 20, 3.0), rec.events
    rec.run_for(0.3)
    assert rec.bridge.streams.fresh_position()
    assert any('position time order restarted' in t for t in rec.texts('warn'))
    stamps = [s.stamp for s in rec.odometry[n:]]
    assert all(b > a - 0.05 for a, b in zip(stamps, stamps[1:]))   # no jump back in time


# ---------------------------------------------------------------- bridge restarted

def test_restarted_bridge_does_not_forward_the_running_maneuver(peer, make_bridge):
    old = make_bridge(peer, setpoint_timeout=5.0)
    ready(old, peer)
    assert old.bridge.on_setpoint(sp(peer.enu_position()))[0]
    old.bridge.close()
    new = make_bridge(peer, setpoint_timeout=5.0)
    new.connect()
    assert new.bridge.gate.state.value == 'INTERRUPTED'
    new.bridge.on_planner_state('LANDING')          # what the transient-local topic replays
    assert any('did not see begin' in t for t in new.texts('warn'))
    n = len(peer.setpoints)
    ok, why = new.bridge.on_setpoint(sp(peer.enu_position()))
    assert not ok and 'interrupted' in why
    assert not new.bridge.status().guided
    for state in ('ABORTED', 'DONE'):             # the planner gave it up: READY, still refused
        new.bridge.on_planner_state(state)
        ok, why = new.bridge.on_setpoint(sp(peer.enu_position()))
        assert not ok, state
        assert new.bridge.gate.state.value == 'READY', state
    new.run_for(0.2)
    assert len(peer.setpoints) == n and new.bridge.procedure is None   # no on_done either
    new.bridge.on_planner_state('LANDING')          # DONE -> LANDING: a new maneuver
    assert new.bridge.on_setpoint(sp(peer.enu_position()))[0]


# ---------------------------------------------------------------- parameters at start-up

def _bad_values(spec):
    if spec.kind in ('float', 'int'):
        return [spec.low - 1, spec.high + 1] + ([math.nan] if spec.kind == 'float' else [])
    if spec.kind == 'vector3':
        return [(spec.high * 2,) * 3, (math.nan, 0.0, 0.0), (1.0, 2.0)]
    if spec.kind == 'choice':
        return ['nonsense']
    if spec.kind == 'bool':
        return ['yes']
    return []


BAD = [(name, value) for name, spec in BRIDGE_PARAM_SPECS.items()
       for value in _bad_values(spec)]


@pytest.mark.parametrize('name, value', BAD)
def test_every_parameter_out_of_range_at_startup_is_named(name, value):
    with pytest.raises(ValueError, match=repr(name).replace('(', r'\(')) as err:
        BridgeConfig(**{name: value})
    assert name in str(err.value)


def test_bad_strings_named():
    with pytest.raises(ValueError, match='fcu_url'):
        Bridge(BridgeConfig(fcu_url='bogus://x'))
    with pytest.raises(ValueError, match='signing_key_file'):
        Bridge(BridgeConfig(fcu_url='udpin:127.0.0.1:0', signing_key_file='/nonexistent/key'))
    with pytest.raises(ValueError, match='fence'):
        BridgeConfig(fence_min=(1.0, 1.0, 1.0), fence_max=(0.0, 2.0, 2.0))


# ---------------------------------------------------------------- 100 000 frames of junk

class _FeedFile(mavutil.mavfile):
    """A mavfile reading given bytes (as a serial port would) and recording what is written."""

    def __init__(self, data: bytes, key: bytes | None = None):
        super().__init__(None, 'feed', source_system=1, source_component=191)
        self.mav = mav.MAVLink(self, srcSystem=1, srcComponent=191)
        self.mav.robust_parsing = True
        self.first_byte = False
        self.data, self.pos, self.written = data, 0, bytearray()
        if key is not None:
            self.setup_signing(key, sign_outgoing=True,
                               allow_unsigned_callback=lambda _m, _id: False)

    def recv(self, n=None):
        n = n or 1
        chunk = self.data[self.pos:self.pos + n]
        self.pos += len(chunk)
        return chunk

    def write(self, buf):
        self.written += bytes(buf)

    def close(self):
        pass


def _encoder(key: bytes | None = None, system=1, component=1):
    enc = mav.MAVLink(None, srcSystem=system, srcComponent=component)
    if key is not None:
        enc.signing.secret_key = key
        enc.signing.sign_outgoing = True
        enc.signing.link_id = 0
        enc.signing.timestamp = int((time.time() - 1420070400) * 100000)   # 10 us since 2015
    return enc


def _valid_frames(enc):
    """Messages that would change the bridge's state if they were accepted."""
    msgs = [mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR,
                                          mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 9, 4, 3),
            mav.MAVLink_local_position_ned_message(5000, 40.0, 30.0, -9.0, 5.0, 0.0, 0.0),
            mav.MAVLink_attitude_quaternion_message(5000, 0.0, 1.0, 0.0, 0.0, 0, 0, 0,
                                                    [0.0] * 4),
            mav.MAVLink_extended_sys_state_message(0, mav.MAV_LANDED_STATE_ON_GROUND),
            mav.MAVLink_command_ack_message(mav.MAV_CMD_DO_SET_MODE, 0, 0, 0, 1, 191),
            mav.MAVLink_statustext_message(6, b'fuzz')]
    return [bytes(m.pack(enc)) for m in msgs]


def _junk(rng: random.Random, frames: int, valid: list) -> bytes:
    out = bytearray()
    for k in range(frames):
        kind = k % 3
        if kind == 0:                                      # random, with a start byte
            out += bytes([rng.choice((0xFD, 0xFE))])
            out += rng.randbytes(rng.randrange(1, 60))
        elif kind == 1:                                    # one byte of a real frame changed
            frame = bytearray(rng.choice(valid))
            i = rng.randrange(len(frame))
            frame[i] = (frame[i] + rng.randrange(1, 256)) % 256
            out += frame
        else:                                              # truncated, or a byte dropped
            frame = bytearray(rng.choice(valid))
            if rng.random() < 0.5:
                del frame[rng.randrange(1, len(frame)):]
            else:
                del frame[rng.randrange(len(frame))]
            out += frame
    return bytes(out)


def _fuzz_bridge(data: bytes, key=None, key_file=None):
    """Make a bridge READY (GUIDED, armed, planner WAITING) on a frozen clock, then ``data``."""
    enc = _encoder(key)
    good = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR,
                                         mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                         mav.MAV_MODE_FLAG_SAFETY_ARMED, 4, 4, 3)
    feed = _FeedFile(bytes(good.pack(enc)), key)
    cfg = dict(fcu_url='udpin:127.0.0.1:0', position_rate_hz=0.0, attitude_rate_hz=0.0,
               extended_sys_state_rate_hz=0.0)
    if key_file:
        cfg['signing_key_file'] = key_file
    bridge = Bridge(BridgeConfig(**cfg), connection=feed, clock=lambda: 100.0)
    bridge.tick(0.0)
    bridge.on_planner_state('WAITING')
    assert bridge.gate.state.value == 'READY' and bridge.link.mode == 'GUIDED'
    feed.data, feed.pos, feed.written = data, 0, bytearray()
    return bridge, feed


def _assert_untouched(bridge, feed):
    assert feed.pos == len(feed.data)
    assert bridge.gate.state.value == 'READY' and bridge.link.mode == 'GUIDED'
    assert bridge.link.armed and (bridge.link.target_system, bridge.link.target_component) \
        == (1, 1)
    assert bridge.position is None and bridge.attitude is None
    assert bridge.landed_state == mav.MAV_LANDED_STATE_UNDEFINED
    out = mav.MAVLink(None)
    sent = [m.get_type() for m in out.parse_buffer(bytes(feed.written)) or []]
    assert 'SET_POSITION_TARGET_LOCAL_NED' not in sent and 'COMMAND_LONG' not in sent


def test_100000_frames_of_random_and_mutated_bytes():
    rng = random.Random(20240609)
    valid = _valid_frames(_encoder())
    bridge, feed = _fuzz_bridge(_junk(rng, 100_000, valid))
    ticks = 0
    while feed.pos < len(feed.data):
        bridge.tick(0.0)
        ticks += 1
    bridge.tick(0.0)
    _assert_untouched(bridge, feed)
    assert bridge.counters.values.get('bad_data', 0) > 50_000


def test_signing_on_unsigned_and_wrongly_signed_frames_dropped(tmp_path):
    key = os.urandom(32)
    path = tmp_path / 'key'
    path.write_text(key.hex())
    path.chmod(0o600)
    valid_unsigned = _valid_frames(_encoder())
    valid_wrong_key = _valid_frames(_encoder(os.urandom(32)))
    rng = random.Random(7)
    data = b''.join(valid_unsigned + valid_wrong_key) * 20 + _junk(rng, 10_000, valid_wrong_key)
    bridge, feed = _fuzz_bridge(data, key=key, key_file=str(path))
    while feed.pos < len(feed.data):
        bridge.tick(0.0)
    bridge.tick(0.0)
    _assert_untouched(bridge, feed)
    assert bridge.counters.values['rejected_signature'] >= 2 * 20 * len(valid_unsigned)


def test_signing_on_wrong_key_peer_cannot_command(key_file_pair, make_bridge):
    key, wrong = key_file_pair
    peer = FakeArduCopter(key=wrong)         # an autopilot (or spoofer) with another key
    try:
        rec = make_bridge(peer, signing_key_file=str(key))
        rec.run_for(1.5)
        assert not rec.bridge.link.up and rec.bridge.link.target_system is None
        assert rec.bridge.counters.values.get('rejected_signature', 0) >= 1
        assert peer.commands == []               # and it ignores ours (wrong key)
    finally:
        peer.close()


@pytest.fixture
def key_file_pair(tmp_path):
    path = tmp_path / 'bridge.key'
    path.write_text(os.urandom(32).hex())
    path.chmod(0o600)
    return path, os.urandom(32)


def test_gate_never_forwards_outside_forwarding(peer, make_bridge):
    """Every refusal names its reason; the counts say nothing slipped through."""
    rec = make_bridge(peer, setpoint_timeout=5.0)
    rec.connect()
    here = sp((0.0, 0.0, 0.0))
    ok, why = rec.bridge.on_setpoint(here)
    assert not ok and 'not GUIDED' in why                       # BLOCKED
    peer.hover_guided()
    assert rec.run_until(lambda: rec.bridge.gating_ok, 3.0)
    ok, why = rec.bridge.on_setpoint(sp(peer.enu_position()))
    assert not ok and 'bridge started' in why                   # INTERRUPTED at start
    rec.bridge.on_planner_state('IDLE')
    ok, why = rec.bridge.on_setpoint(sp(peer.enu_position()))
    assert not ok and 'no maneuver running' in why              # READY
    assert rec.bridge.status().guided
    assert np.all(np.isfinite(peer.enu_position())) and peer.setpoints == []
