"""The bridge core against the fake ArduCopter over real UDP on 127.0.0.1 (no ROS)."""

import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fake_ardupilot import FakeArduCopter, rogue_connection

from dmp_otsa_ros.mavlink import setpoint as spm
from dmp_otsa_ros.mavlink.protocol import mav
from dmp_otsa_ros.mavlink.setpoint import Setpoint


def sp(pos, vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), yaw=0.0):
    return Setpoint(np.array(pos, float), np.array(vel, float), np.array(acc, float), yaw)


def ready(rec, peer, position=(0.0, 0.0, 1.5)):
    """
    Peer hovering in GUIDED, armed, at ``position`` (ENU); bridge connected, forwarding.

    The gate opens for a new maneuver only: planner/state WAITING (gate READY), then
    LANDING (FORWARDING).
    """
    peer.hover_guided(position)
    rec.connect()
    rec.bridge.on_planner_state('WAITING')
    assert rec.run_until(lambda: rec.bridge.status().guided, 3.0), rec.events
    assert rec.bridge.gate.state.value == 'READY'
    rec.bridge.on_planner_state('LANDING')
    assert rec.bridge.gate.state.value == 'FORWARDING'


def test_streams_requested_targets_learnt_odometry_enu(peer, make_bridge):
    rec = make_bridge(peer)
    peer.hover_guided((2.0, 1.0, 1.5), yaw=0.0)          # ENU: east 2, north 1, up 1.5
    rec.connect()
    assert (rec.bridge.link.target_system, rec.bridge.link.target_component) == (1, 1)
    streams = (mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
               mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
    assert rec.run_until(lambda: all(m in peer.intervals for m in streams), 3.0), peer.intervals
    assert peer.intervals[mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED] == pytest.approx(0.02)
    assert peer.intervals[mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION] == pytest.approx(0.02)
    assert peer.intervals[mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE] == pytest.approx(0.2)
    assert rec.run_until(lambda: rec.bridge.status().landed_state == 'IN_AIR', 2.0)
    sample = rec.odometry[-1]
    assert_allclose(sample.position, [2.0, 1.0, 1.5], atol=0.02)     # ENU
    assert_allclose(sample.orientation, [0, 0, 0, 1], atol=1e-3)     # facing east = ENU yaw 0
    assert all(b.stamp >= a.stamp for a, b in zip(rec.odometry, rec.odometry[1:]))
    assert rec.statuses[-1].mode == 'GUIDED' and rec.statuses[-1].armed


@pytest.mark.parametrize('send_acceleration, mask', [(True, 0x0800), (False, 0x09C0)])
def test_setpoint_type_mask_and_fields_over_udp(peer, make_bridge, send_acceleration, mask):
    rec = make_bridge(peer, send_acceleration=send_acceleration)
    ready(rec, peer)
    ok, why = rec.bridge.on_setpoint(sp((0.2, 0.1, 1.4), (0.1, -0.2, -0.3),
                                        (0.05, 0.0, -0.1), 0.3))
    assert ok, why
    assert rec.run_until(lambda: peer.setpoints, 2.0)
    msg = peer.setpoints[-1][1]
    assert (msg.target_system, msg.target_component) == (1, 1)
    assert msg.coordinate_frame == mav.MAV_FRAME_LOCAL_NED
    assert msg.type_mask == mask
    for bit in range(12):    # bit by bit: only yaw_rate (and acceleration when off) ignored
        ignored = bool(msg.type_mask & (1 << bit))
        expect = bit == 11 or (not send_acceleration and bit in (6, 7, 8))
        assert ignored == expect, f'type_mask bit {bit}'
    assert (msg.x, msg.y, msg.z) == pytest.approx((0.1, 0.2, -1.4), abs=1e-6)
    assert (msg.vx, msg.vy, msg.vz) == pytest.approx((-0.2, 0.1, 0.3), abs=1e-6)
    acc = (0.0, 0.05, 0.1) if send_acceleration else (0.0, 0.0, 0.0)
    assert (msg.afx, msg.afy, msg.afz) == pytest.approx(acc, abs=1e-6)
    assert msg.yaw == pytest.approx(math.pi / 2 - 0.3, abs=1e-6)
    assert peer.rejected == []


def test_not_forwarded_unless_guided_and_armed(peer, make_bridge):
    rec = make_bridge(peer)
    rec.connect()                                  # the peer starts in STABILIZE, disarmed
    ok, why = rec.bridge.on_setpoint(sp((0, 0, 1)))
    assert not ok and 'mode is STABILIZE, not GUIDED' in why
    peer.hover_guided()
    with peer.lock:
        peer.armed = False
    assert rec.run_until(lambda: rec.bridge.link.mode == 'GUIDED', 2.0)
    ok, why = rec.bridge.on_setpoint(sp((0, 0, 1.5)))
    assert not ok and 'not armed' in why
    rec.run_for(0.2)
    assert peer.setpoints == [] and rec.bridge.counters.values['refused_gating'] == 2


def test_non_finite_and_out_of_limit_setpoints(peer, make_bridge):
    rec = make_bridge(peer, max_speed_xy=1.0, limit_action='refuse')
    ready(rec, peer)
    ok, why = rec.bridge.on_setpoint(sp((0, 0, math.nan)))
    assert not ok and 'non-finite position' in why
    ok, why = rec.bridge.on_setpoint(sp((0, 0, 1.5), vel=(2.0, 0.0, 0.0)))
    assert not ok and 'max_speed_xy' in why
    ok, why = rec.bridge.on_setpoint(sp((0, 0, 5.0)))
    assert not ok and 'max_setpoint_distance' in why
    rec.run_for(0.2)
    assert peer.setpoints == []


def test_link_loss_and_recovery_reported(peer, make_bridge):
    rec = make_bridge(peer, link_timeout=0.8)
    rec.connect()
    requests = len(peer.commands)
    peer.link_down = True
    assert rec.run_until(lambda: not rec.bridge.link.up, 3.0)
    assert any('link lost' in t for t in rec.texts('error'))
    assert rec.statuses[-1].link is False and rec.statuses[-1].mode == 'NO_LINK'
    peer.link_down = False
    assert rec.run_until(lambda: rec.bridge.link.up, 3.0)
    assert any('link recovered' in t for t in rec.texts('info'))
    assert rec.statuses[-1].link is True
    # an autopilot that comes back may have rebooted: the streams are requested again
    assert rec.run_until(lambda: len(peer.commands) >= requests + 3, 2.0)


def test_link_loss_interrupts_a_stream(peer, make_bridge):
    rec = make_bridge(peer, link_timeout=0.8, setpoint_timeout=5.0)
    ready(rec, peer)
    assert rec.bridge.on_setpoint(sp((0, 0, 1.5)))[0]
    peer.link_down = True
    assert rec.run_until(lambda: not rec.bridge.link.up, 3.0)
    peer.link_down = False
    assert rec.run_until(lambda: rec.bridge.link.up, 3.0)
    ok, why = rec.bridge.on_setpoint(sp((0, 0, 1.5)))
    assert not ok and 'link lost' in why


def test_watchdog_holds_when_setpoints_stop(peer, make_bridge):
    # the bridge counts time in ticks: a stall of this loaded machine while setpoints
    # still flow cannot trip the watchdog (0.5 s = 50 ticks without a setpoint)
    rec = make_bridge(peer, setpoint_timeout=0.5, tick_clock=True)
    ready(rec, peer)
    start = peer.enu_position()
    t = [0.0]

    def stream():             # 0.8 m/s east, advancing with the ticks (not the wall clock)
        t[0] += 0.01
        rec.bridge.on_setpoint(sp(start + [0.8 * t[0], 0, 0], vel=(0.8, 0.0, 0.0)))

    speed = lambda: float(np.linalg.norm(peer.vehicle.velocity))  # noqa: E731
    assert rec.run_until(lambda: speed() > 0.4, 10.0, each=stream)   # it is moving
    assert rec.run_until(lambda: rec.bridge.holding, 2.0)
    assert any('setpoint watchdog' in t and 'holding at' in t for t in rec.texts('warn'))
    assert any('FORWARDING -> HOLDING' in t for t in rec.texts())
    target = rec.bridge.watchdog.target
    assert np.all(target.velocity == 0.0)
    assert rec.run_until(lambda: peer.setpoints[-1][1].type_mask == spm.MASK_POS_VEL_YAW, 1.0)
    hold = peer.setpoints[-1][1]
    assert (hold.vx, hold.vy, hold.vz) == (0.0, 0.0, 0.0)
    held = np.array([hold.y, hold.x, -hold.z])             # ENU
    assert_allclose(held, target.position, atol=1e-5)
    assert held[0] > start[0]                               # ahead: the stopping point
    # well before GUID_TIMEOUT (3 s) would have stopped the old velocity
    assert rec.run_until(lambda: speed() < 0.05, 5.0)
    # the fake's controller settles on the target; 0.5 m: its overshoot when the
    # loaded machine makes its physics take long steps (0.301 m seen with 0.3)
    assert np.linalg.norm(peer.enu_position() - held) < 0.5
    ok, why = rec.bridge.on_setpoint(sp(peer.enu_position()))
    assert not ok and 'interrupted' in why
    rec.bridge.on_planner_state('ABORTED')                 # the old maneuver's hold: refused
    assert not rec.bridge.on_setpoint(sp(peer.enu_position()))[0]
    rec.bridge.on_planner_state('WAITING')                 # no maneuver: READY for a new one
    rec.bridge.on_planner_state('LANDING')                 # a new maneuver is forwarded
    assert rec.bridge.on_setpoint(sp(peer.enu_position()))[0]


def test_pilot_mode_change_interrupts_until_new_state(peer, make_bridge):
    rec = make_bridge(peer, setpoint_timeout=5.0)
    ready(rec, peer)
    rec.bridge.on_planner_state('LANDING')
    assert rec.bridge.on_setpoint(sp(peer.enu_position()))[0]
    peer.pilot_set_mode('LOITER')
    assert rec.run_until(lambda: rec.bridge.status().mode == 'LOITER', 2.0)
    status = rec.bridge.status()
    assert not status.guided and 'LOITER' in status.interrupted
    peer.pilot_set_mode('GUIDED')                          # back, mid-maneuver
    assert rec.run_until(lambda: rec.bridge.link.mode == 'GUIDED', 2.0)
    n = len(peer.setpoints)
    ok, why = rec.bridge.on_setpoint(sp(peer.enu_position()))
    assert not ok and 'interrupted' in why and len(peer.setpoints) == n


def test_nan_and_implausible_local_position_dropped(peer, make_bridge):
    rec = make_bridge(peer)
    ready(rec, peer)
    before = rec.bridge.counters.values.get('dropped_position', 0)
    for bad in ((math.nan, 0.0, -1.0, 0, 0, 0), (0.0, 0.0, -1.0, 0, math.inf, 0),
                (1.0e6, 0.0, -1.0, 0, 0, 0)):
        peer.send(mav.MAVLink_local_position_ned_message(peer.boot_ms(), *bad))
    assert rec.run_until(
        lambda: rec.bridge.counters.values.get('dropped_position', 0) >= before + 3, 2.0)
    rec.run_for(0.2)
    assert all(np.all(np.isfinite(s.position)) and np.all(np.isfinite(s.linear_body))
               for s in rec.odometry)
    assert all(np.linalg.norm(s.position) < 10.0 for s in rec.odometry)
    assert any('non-finite' in t for t in rec.texts('warn'))


def test_refused_command_ack_reported_by_name(peer, make_bridge):
    rec = make_bridge(peer)
    rec.connect()
    peer.refuse[mav.MAV_CMD_COMPONENT_ARM_DISARM] = mav.MAV_RESULT_DENIED
    proc = rec.bridge.takeoff(1.0)
    assert rec.run_until(proc.done.is_set, 5.0)
    assert not proc.ok
    assert 'MAV_CMD_COMPONENT_ARM_DISARM refused: MAV_RESULT_DENIED' in proc.message
    assert any('MAV_RESULT_DENIED' in t for t in rec.texts('error'))
    assert not peer.armed


def test_command_without_ack_retried_then_timeout(peer, make_bridge):
    rec = make_bridge(peer, command_timeout=0.2, command_retries=2)
    rec.connect()
    peer.ignore_commands = True
    n = len(peer.commands)
    proc = rec.bridge.land()
    assert rec.run_until(proc.done.is_set, 3.0) and not proc.ok
    assert 'no COMMAND_ACK after 3 tries' in proc.message
    sent = [m for _, m in peer.commands[n:] if m.command == mav.MAV_CMD_DO_SET_MODE]
    assert [m.confirmation for m in sent] == [0, 1, 2]


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / 'mavlink.key'
    path.write_text(os.urandom(32).hex())
    path.chmod(0o600)
    return path


def test_signing_unsigned_commands_ignored(key_file, make_bridge):
    key = bytes.fromhex(key_file.read_text())
    peer = FakeArduCopter(key=key)
    try:
        signed = make_bridge(peer, signing_key_file=str(key_file))
        signed.connect()
        handles = signed.bridge.streams.handles            # its stream requests: accepted
        assert signed.run_until(lambda: len(handles) == 3
                                and all(h.ok for h in handles.values()), 3.0)
        assert peer.intervals and peer.commands
        signed.bridge.close()
        n = len(peer.commands)
        unsigned = make_bridge(peer, command_timeout=0.2, command_retries=1)
        assert unsigned.run_until(lambda: unsigned.bridge.link.up, 3.0)
        proc = unsigned.bridge.land()
        assert unsigned.run_until(proc.done.is_set, 3.0) and not proc.ok
        assert 'no COMMAND_ACK' in proc.message
        assert len(peer.commands) == n and peer.mode != 9   # ignored: not LAND
    finally:
        peer.close()


def test_signing_bridge_drops_unsigned_spoofs(key_file, make_bridge):
    key = bytes.fromhex(key_file.read_text())
    peer = FakeArduCopter(key=key)
    try:
        rec = make_bridge(peer, signing_key_file=str(key_file))
        ready(rec, peer)
        rogue = rogue_connection(rec.bridge.conn.port.getsockname()[1])
        for _ in range(3):                                 # a spoofed LAND mode heartbeat
            rogue.mav.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                     mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 9,
                                     mav.MAV_STATE_ACTIVE)
        assert rec.run_until(
            lambda: rec.bridge.counters.values.get('rejected_signature', 0) >= 3, 2.0)
        assert rec.bridge.link.mode == 'GUIDED'
        rogue.close()
    finally:
        peer.close()


def test_peer_rejects_position_and_accel_without_velocity(peer, make_bridge):
    """The fake behaves as ArduPilot: such a target is refused and the vehicle holds."""
    rec = make_bridge(peer)
    ready(rec, peer)
    msg = mav.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mav.MAV_FRAME_LOCAL_NED, spm.VELOCITY_IGNORE | spm.YAW_RATE_IGNORE,
        1.0, 0.0, -1.5, 0, 0, 0, 0.5, 0, 0, 0, 0)
    rec.bridge.conn.mav.send(msg)
    assert rec.run_until(lambda: peer.rejected, 2.0)
    assert peer.rejected[-1][2] == 'position+acceleration without velocity'
    with pytest.raises(ValueError):                 # and the bridge never builds one
        spm.check_type_mask(msg.type_mask)


def test_on_done_disarm_waits_for_ground(peer, make_bridge):
    rec = make_bridge(peer, on_done='disarm', touchdown_timeout=8.0)
    ready(rec, peer, position=(0.0, 0.0, 0.1))
    rec.bridge.on_planner_state('LANDING')
    pad = sp((0.0, 0.0, 0.0))

    def stream():
        assert rec.bridge.on_setpoint(pad)[0]

    assert rec.run_until(lambda: peer.enu_position()[2] < 0.02, 3.0, each=stream)
    rec.run_until(lambda: False, 1.3, each=stream)
    assert not peer.landed            # at the pad's height, thrust not at its limit
    rec.bridge.on_planner_state('DONE')
    proc = rec.bridge.procedure
    assert proc is not None and 'touchdown' in proc.name
    assert rec.run_until(proc.done.is_set, 8.0), rec.events
    assert proc.ok, proc.message
    assert not peer.armed and rec.bridge.status().landed_state == 'ON_GROUND'
    descent = [m for _, m in peer.setpoints if m.type_mask == spm.MASK_VEL_YAW]
    assert descent and all(m.vz > 0.0 for m in descent)       # NED: down


def test_on_done_land_switches_to_land(peer, make_bridge):
    rec = make_bridge(peer)
    ready(rec, peer, position=(0.0, 0.0, 0.4))
    rec.bridge.on_planner_state('LANDING')
    assert rec.bridge.on_setpoint(sp(peer.enu_position()))[0]
    rec.bridge.on_planner_state('DONE')
    assert rec.run_until(lambda: rec.bridge.link.mode == 'LAND', 3.0)
    assert rec.run_until(lambda: not peer.armed, 4.0)     # LAND disarms on touchdown


def test_mocap_forwarded_as_vision_position_estimate(peer, make_bridge):
    rec = make_bridge(peer, mocap_max_rate_hz=0.0)
    rec.connect()
    q = (0.0, 0.0, math.sin(0.25), math.cos(0.25))     # ENU yaw 0.5 rad
    assert rec.bridge.on_mocap(10.0, (1.0, 2.0, 0.5), q, 'map')[0]
    ok, why = rec.bridge.on_mocap(10.01, (1.0, 2.0, 0.5), q, 'odom')
    assert not ok and "frame_id 'odom'" in why
    ok, why = rec.bridge.on_mocap(10.0, (1.0, 2.0, 0.5), q, 'map')
    assert not ok and 'not newer' in why
    assert rec.run_until(lambda: peer.vision, 2.0)
    msg = peer.vision[-1][1]
    assert (msg.x, msg.y, msg.z) == pytest.approx((2.0, 1.0, -0.5))
    assert msg.yaw == pytest.approx(math.pi / 2 - 0.5) and msg.usec == 10_000_000


def test_pilot_takeover_not_undone_by_the_old_maneuver(peer, make_bridge):
    """
    Issue 9 hole 1: LANDING -> ABORTED must not clear a pilot take-over.

    Before the gate this forwarded 136 setpoints of the old maneuver's hold after
    GUIDED returned and the vehicle flew back to the abort point.
    """
    rec = make_bridge(peer, setpoint_timeout=5.0)
    ready(rec, peer)
    abort_point = peer.enu_position()
    assert rec.bridge.on_setpoint(sp(abort_point))[0]
    peer.pilot_set_mode('LOITER')
    assert rec.run_until(lambda: rec.bridge.link.mode == 'LOITER', 2.0)
    assert rec.bridge.gate.state.value == 'INTERRUPTED'
    with peer.lock:                                   # the pilot flies it 1.2 m east
        peer.vehicle.set_target(abort_point + [1.2, 0.0, 0.0])
    assert rec.run_until(lambda: np.linalg.norm(peer.enu_position() - abort_point) > 1.15, 8.0)
    rec.bridge.on_planner_state('ABORTED')            # the planner holds at the abort point
    peer.pilot_set_mode('GUIDED')
    assert rec.run_until(lambda: rec.bridge.link.mode == 'GUIDED', 2.0)
    left = peer.enu_position()
    n = len(peer.setpoints)
    hold = sp(abort_point)
    rec.run_until(lambda: False, 1.5, each=lambda: rec.bridge.on_setpoint(hold))
    assert len(peer.setpoints) == n, "the old maneuver's hold was forwarded"
    assert np.linalg.norm(peer.enu_position() - left) < 0.3
    # The planner gave the maneuver up (ABORTED): READY for a new one, the old stream
    # still refused; a new planner/start (LANDING) is forwarded without a new take-off.
    assert rec.bridge.gate.state.value == 'READY'
    assert rec.bridge.status().guided
    assert any('LANDING -> ABORTED: the interrupted maneuver is over' in t
               for t in rec.texts())
    rec.bridge.on_planner_state('LANDING')
    assert rec.bridge.gate.state.value == 'FORWARDING'
    assert rec.bridge.on_setpoint(sp(left))[0]


def test_takeoff_refused_until_the_ekf_has_a_position(make_bridge):
    # ArduPilot SITL streams no LOCAL_POSITION_NED (and refuses to arm) until EKF3 has a
    # position, ~40 s after boot (docs/sitl.md); the fake does the same for ekf_delay s.
    peer = FakeArduCopter(ekf_delay=1.5)
    try:
        rec = make_bridge(peer)
        assert rec.run_until(lambda: rec.bridge.link.up, 3.0), rec.events
        early = rec.bridge.takeoff(1.0)
        assert early.done.is_set() and not early.ok
        assert 'no fresh LOCAL_POSITION_NED' in early.message
        assert not rec.odometry and not peer.armed
        assert rec.run_until(lambda: rec.odometry, 5.0), 'no odometry once the EKF is ready'
        proc = rec.bridge.takeoff(1.0)
        assert rec.run_until(lambda: proc.done.is_set(), 20.0), rec.events
        assert proc.ok, proc.message
        assert peer.armed and peer.vehicle.position[2] > 0.9
    finally:
        peer.close()


def test_a_stall_of_the_bridge_itself_is_not_a_dead_planner(peer, make_bridge):
    # One process, one executor (companion, landing_sim --autopilot sitl): a stall stops
    # the bridge's ticks and the planner's setpoints alike. The watchdog counts each gap
    # between its own ticks at most counted_gap() (50 ms here), so a 1 s stall while the
    # stream flows does not trip it; the stream then stopping with the ticks going on does.
    rec = make_bridge(peer, setpoint_timeout=0.3, tick_clock=True)
    ready(rec, peer)
    here = peer.enu_position()
    rec.run_until(lambda: False, 0.2, each=lambda: rec.bridge.on_setpoint(sp(here)))
    rec.ticks_time += 1.0                                  # the whole process stalled 1 s
    rec.bridge.tick()
    assert rec.bridge.gate.state.value == 'FORWARDING', rec.texts()
    # the stream goes on (its first setpoint may wait for a fresh position after the stall)
    assert rec.run_until(lambda: rec.bridge.on_setpoint(sp(here))[0], 1.0), rec.texts()
    assert rec.bridge.gate.state.value == 'FORWARDING', rec.texts()
    assert rec.run_until(lambda: rec.bridge.holding, 2.0)  # now the setpoints stop
    assert any('setpoint watchdog' in t for t in rec.texts('warn'))
