"""TCP and serial links that drop are reopened with back-off; the maneuver is not resumed."""

import pytest

from relays import PtyRelay, TcpRelay
from test_mavlink_bridge import ready, sp


def _drop_and_reconnect(rec, peer, relay, kind: str):
    bridge = rec.bridge
    ready(rec, peer)
    assert bridge.on_setpoint(sp(peer.enu_position()))[0]
    relay.cut()
    assert rec.run_until(lambda: not bridge.connection.is_open, 3.0), rec.events
    assert any(f'MAVLink connection {bridge.connection.url.device} lost' in t
               for t in rec.texts('error'))
    assert rec.statuses[-1].link is False and rec.statuses[-1].mode == 'NO_LINK'
    assert bridge.gate.state.value == 'INTERRUPTED' and 'link lost' in bridge.gate.reason
    # reopening fails while the port is gone: 0.5 s, then 1, 2 s between tries
    assert rec.run_until(lambda: sum('reopen failed' in t for t in rec.texts()) >= 2, 6.0)
    waits = [t.rsplit('next try in ', 1)[1] for t in rec.texts() if 'reopen failed' in t]
    assert waits[:2] == ['1 s', '2 s'], waits
    relay.restore()
    assert rec.run_until(lambda: bridge.link.up, 8.0), rec.events
    assert any('reopened' in t for t in rec.texts('info'))
    assert any('link recovered' in t for t in rec.texts('info'))
    assert bridge.connection.reopens == 1
    # not resumed from the stale state: the old stream stays refused
    n = len(peer.setpoints)
    ok, why = bridge.on_setpoint(sp(peer.enu_position()))
    assert not ok and 'interrupted' in why and not bridge.status().guided
    rec.run_for(0.2)
    assert len(peer.setpoints) == n
    bridge.on_planner_state('WAITING')              # a new maneuver is forwarded again
    bridge.on_planner_state('LANDING')
    assert bridge.on_setpoint(sp(peer.enu_position()))[0]
    assert rec.run_until(lambda: len(peer.setpoints) > n, 2.0), kind


def test_tcp_drop_reopened_with_backoff(peer, make_bridge):
    relay = TcpRelay(peer.port)
    try:
        rec = make_bridge(peer, fcu_url=relay.url, link_timeout=1.0, setpoint_timeout=5.0)
        _drop_and_reconnect(rec, peer, relay, 'tcp')
        assert relay.accepted == 2
    finally:
        relay.close()


def test_serial_port_gone_reopened_with_backoff(peer, make_bridge, tmp_path):
    pytest.importorskip('serial')
    relay = PtyRelay(peer.port, str(tmp_path))
    try:
        rec = make_bridge(peer, fcu_url=relay.url, link_timeout=1.0, setpoint_timeout=5.0)
        _drop_and_reconnect(rec, peer, relay, 'serial')
    finally:
        relay.close()
