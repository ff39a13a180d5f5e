"""
mavlink_bridge_node's ``/diagnostics`` statuses, from the :class:`~.bridge.Bridge` (no ROS).

=====================================  ================================================
status                                 level
=====================================  ================================================
``mavlink_bridge_node: link``          ERROR without the autopilot's heartbeat; WARN
                                       when messages failed the signature check or
                                       did not parse since the last report
``mavlink_bridge_node: autopilot``     WARN when a command was refused (or went
                                       unanswered) since the last report; the last
                                       one and its MAV_RESULT are figures
``mavlink_bridge_node: setpoints``     ERROR while the watchdog holds (the planner's
                                       setpoints stopped mid-maneuver); WARN while the
                                       gate is INTERRUPTED or when setpoints were
                                       refused or clamped since the last report
``mavlink_bridge_node: mocap``         WARN when poses were dropped since the last
                                       report; OK (off) with ``mocap_message: none``
=====================================  ================================================
"""

from __future__ import annotations

from typing import List

from dmp_otsa_ros.core.diagnostics import ERROR, OK, WARN, Delta, Findings, Status, figures
from dmp_otsa_ros.mavlink.protocol import landed_state_name, result_name

__all__ = ['BridgeDiagnostics']


class BridgeDiagnostics:
    """The bridge's four statuses (module docstring); ``statuses(now)`` once a second."""

    def __init__(self, bridge, node: str = 'mavlink_bridge_node'):
        self.bridge = bridge
        self.node = node
        self._deltas = {}
        self._refused_seen = None

    def _delta(self, key: str, now: float, count: float):
        return self._deltas.setdefault(key, Delta()).read(now, count)

    def _count(self, key: str) -> int:
        return self.bridge.counters.values.get(key, 0)

    def statuses(self, now: float) -> List[Status]:
        """Return the statuses at ``now`` (s, any clock that advances)."""
        return [self._link(now), self._autopilot(), self._setpoints(now), self._mocap(now)]

    def _link(self, now: float) -> Status:
        b = self.bridge
        c = b.connection
        _, rate_in = self._delta('in', now, c.received)
        _, rate_out = self._delta('out', now, c.sent)
        bad_sig, _ = self._delta('signature', now, self._count('rejected_signature'))
        bad_data, _ = self._delta('bad', now, self._count('bad_data'))
        found = Findings()
        found.add(ERROR, 'no autopilot heartbeat' + ('' if c.is_open else ' (connection closed)'),
                  not b.link.up)
        found.add(WARN, f'{bad_sig:g} messages failed the signature check', bad_sig > 0)
        found.add(WARN, f'{bad_data:g} messages did not parse', bad_data > 0)
        return Status(f'{self.node}: link', found.level, found.message('autopilot heard'),
                      figures((('link', b.link.up), ('fcu_url', b.config.fcu_url),
                               ('target system', b.link.target_system),
                               ('messages in (1/s)', rate_in), ('messages out (1/s)', rate_out),
                               ('messages in', c.received), ('messages out', c.sent),
                               ('link losses', b.link.losses), ('connection drops', c.drops),
                               ('signing', b.signing),
                               ('rejected signatures', self._count('rejected_signature')),
                               ('bad data', self._count('bad_data')),
                               ('foreign messages', self._count('foreign_messages')))))

    def _autopilot(self) -> Status:
        b = self.bridge
        last = b.commands.last_refused
        fresh = last is not None and last is not self._refused_seen
        self._refused_seen = last
        result = '-' if last is None else \
            (result_name(last.result) if last.result is not None else 'no COMMAND_ACK')
        level = WARN if fresh else OK
        message = (f'{last.name} refused: {result}' if fresh else
                   f'{b.link.mode if b.link.up else "NO_LINK"}, '
                   f'{"armed" if b.link.armed else "disarmed"}')
        procedure = b.procedure
        return Status(f'{self.node}: autopilot', level, message, figures((
            ('mode', b.link.mode if b.link.up else 'NO_LINK'), ('armed', b.link.armed),
            ('landed state', landed_state_name(b.landed_state)),
            ('procedure', procedure.name if procedure is not None else '-'),
            ('last refused command', '-' if last is None else last.name),
            ('last refused MAV_RESULT', result),
            ('last refused message', '-' if last is None else last.message))))

    def _setpoints(self, now: float) -> Status:
        b = self.bridge
        refused = sum(n for k, n in b.counters.values.items() if k.startswith('refused_'))
        refused_now, _ = self._delta('refused', now, refused)
        clamped_now, _ = self._delta('clamped', now, self._count('clamped'))
        _, rate = self._delta('forwarded', now, self._count('forwarded'))
        gate = b.gate.state.value
        found = Findings()
        found.add(ERROR, f'watchdog hold ({b.config.watchdog_action}): {b.gate.reason}',
                  b.holding)
        found.add(WARN, f'interrupted: {b.gate.reason}', gate == 'INTERRUPTED')
        found.add(WARN, f'{refused_now:g} setpoints refused since the last report',
                  refused_now > 0)
        found.add(WARN, f'{clamped_now:g} setpoints clamped since the last report',
                  clamped_now > 0)
        pairs = [('gate', gate), ('gate reason', b.gate.reason), ('watchdog holding', b.holding),
                 ('watchdog action', b.config.watchdog_action),
                 ('forward rate (Hz)', rate), ('forwarded', self._count('forwarded')),
                 ('clamped', self._count('clamped')), ('refused', refused)]
        pairs += [(k.replace('_', ' '), n) for k, n in sorted(b.counters.values.items())
                  if k.startswith('refused_')]
        return Status(f'{self.node}: setpoints', found.level, found.message(f'gate {gate}'),
                      figures(pairs))

    def _mocap(self, now: float) -> Status:
        b = self.bridge
        kind = b.config.mocap_message
        dropped, _ = self._delta('mocap_dropped', now, self._count('dropped_mocap'))
        _, rate = self._delta('mocap_sent', now, self._count('mocap_sent'))
        pairs = (('mocap_message', kind), ('send rate (Hz)', rate),
                 ('sent', self._count('mocap_sent')), ('dropped', self._count('dropped_mocap')),
                 ('priming the velocity (odometry)', self._count('mocap_priming')))
        if kind == 'none':
            return Status(f'{self.node}: mocap', OK, 'off (mocap_message: none)', figures(pairs))
        level = WARN if dropped else OK
        text = f'{dropped:g} poses dropped since the last report' if dropped else \
            f'forwarding as {kind}'
        return Status(f'{self.node}: mocap', level, text, figures(pairs))
