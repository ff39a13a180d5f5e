"""The bridge's /diagnostics statuses against the fake autopilot (ROS-free)."""

from dmp_otsa_ros.core.diagnostics import ERROR, OK, WARN
from dmp_otsa_ros.mavlink.diagnostics import BridgeDiagnostics
from dmp_otsa_ros.mavlink.protocol import mav

from test_mavlink_bridge import ready, sp


def _by_name(statuses):
    return {s.name.split(': ')[1]: s for s in statuses}


def test_link_rates_refused_command_and_watchdog_levels(peer, make_bridge):
    rec = make_bridge(peer, setpoint_timeout=0.3, tick_clock=True)
    diag = BridgeDiagnostics(rec.bridge)
    st = _by_name(diag.statuses(rec.ticks_time))
    assert st['link'].level == ERROR and 'no autopilot heartbeat' in st['link'].message
    assert st['mocap'].level == OK and st['link'].value('signing') == 'false'
    rec.connect()
    st = _by_name(diag.statuses(rec.ticks_time))
    assert st['link'].level == OK and st['link'].value('link') == 'true'
    assert float(st['link'].value('messages in (1/s)')) > 0.0
    assert int(st['link'].value('messages out')) > 0
    # a refused command: WARN once, then the figures keep it
    peer.refuse[mav.MAV_CMD_COMPONENT_ARM_DISARM] = mav.MAV_RESULT_DENIED
    proc = rec.bridge.takeoff(1.0)
    assert rec.run_until(proc.done.is_set, 5.0) and not proc.ok
    st = _by_name(diag.statuses(rec.ticks_time))
    assert st['autopilot'].level == WARN
    assert 'MAV_CMD_COMPONENT_ARM_DISARM refused: MAV_RESULT_DENIED' in st['autopilot'].message
    assert st['autopilot'].value('last refused MAV_RESULT') == 'MAV_RESULT_DENIED'
    st = _by_name(diag.statuses(rec.ticks_time))
    assert st['autopilot'].level == OK
    assert st['autopilot'].value('last refused command') == 'MAV_CMD_COMPONENT_ARM_DISARM'
    # a maneuver whose setpoints stop: the watchdog holds, ERROR
    del peer.refuse[mav.MAV_CMD_COMPONENT_ARM_DISARM]
    ready(rec, peer)
    assert rec.bridge.on_setpoint(sp(peer.enu_position()))[0]
    st = _by_name(diag.statuses(rec.ticks_time))
    assert st['setpoints'].level == OK and st['setpoints'].value('gate') == 'FORWARDING'
    assert rec.run_until(lambda: rec.bridge.holding, 3.0)
    st = _by_name(diag.statuses(rec.ticks_time))
    assert st['setpoints'].level == ERROR and 'watchdog hold' in st['setpoints'].message
    assert st['setpoints'].value('watchdog holding') == 'true'
    # a setpoint of the interrupted maneuver: refused, counted
    assert not rec.bridge.on_setpoint(sp(peer.enu_position()))[0]
    st = _by_name(diag.statuses(rec.ticks_time))
    assert '1 setpoints refused' in st['setpoints'].message
