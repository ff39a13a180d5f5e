"""The setpoint gate's transition table, entry by entry, without sockets (issue 9)."""

import pytest

from dmp_otsa_ros.mavlink.gate import (CLEAR, GUIDED_STATES, MANEUVER, TRANSITIONS,
                                       GateEvent, GateState, SetpointGate)

S, E = GateState, GateEvent


def gate_in(state: GateState, vehicle_ok: bool):
    log = []
    gate = SetpointGate(lambda: vehicle_ok, lambda *args: log.append(args))
    gate.state = state
    return gate, log


def expected(target, vehicle_ok: bool) -> GateState:
    if target == CLEAR:
        return S.READY if vehicle_ok else S.BLOCKED
    if target == MANEUVER:
        return S.FORWARDING if vehicle_ok else S.INTERRUPTED
    return target


@pytest.mark.parametrize('vehicle_ok', [True, False])
@pytest.mark.parametrize('state', list(GateState))
@pytest.mark.parametrize('event', list(GateEvent))
def test_every_state_and_event_follows_the_table_and_is_logged(state, event, vehicle_ok):
    gate, log = gate_in(state, vehicle_ok)
    target = TRANSITIONS.get((state, event))
    changed = gate.feed(event, 'because')
    want = state if target is None else expected(target, vehicle_ok)
    assert gate.state is want
    assert changed == (want is not state)
    assert log == ([(state, want, event, 'because')] if changed else [])
    if changed:
        assert gate.reason == 'because'


def test_starts_interrupted_and_guided_only_when_ready_or_forwarding():
    gate = SetpointGate(lambda: True)
    assert gate.state is S.INTERRUPTED and 'bridge started' in gate.interrupted
    assert not gate.guided
    assert GUIDED_STATES == {S.READY, S.FORWARDING}
    for state in GateState:
        gate.state = state
        assert gate.guided == (state in (S.READY, S.FORWARDING))
        assert gate.forwarding == (state is S.FORWARDING)


def test_no_event_but_a_new_maneuver_or_takeoff_reopens_after_an_interruption():
    """The rule: from INTERRUPTED only NEW_MANEUVER forwards; NO_MANEUVER only readies."""
    for event in GateEvent:
        gate, _ = gate_in(S.INTERRUPTED, True)
        gate.feed(event, 'x')
        if event is E.NEW_MANEUVER:
            assert gate.state is S.FORWARDING
        else:
            assert gate.state is not S.FORWARDING, event
    gate, _ = gate_in(S.PROCEDURE, True)
    gate.feed(E.TAKEOFF_DONE, 'takeoff done')
    assert gate.state is S.READY
    gate.feed(E.NEW_MANEUVER, 'x')
    assert gate.state is S.FORWARDING
