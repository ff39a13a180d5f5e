"""
Scenario files (YAML under ``config/scenarios/``): loading and validation.

A scenario says where the vehicle hovers, how the pad moves, when the landing
starts, what disturbs it, how noisy the pad measurement is and how many seeded
runs to make. The ROS-free runner (:mod:`.runner`) and the ROS graph
(``landing_sim``, ``dynamics_node``) read the same files through
:func:`load_scenario`. A bad file is refused with a :class:`ScenarioError` naming
the file, the field and what was expected.

Format (every length in m, time in s, angle in rad unless the key says ``_deg``)::

    name: ivb_impulse                  # required, text
    description: ...                   # required, text
    paper: {section: IV-B, ...}        # optional, free mapping: the paper's figures
    vehicle:
      start: [0.0, 0.0, 2.0]           # required, hover position
      yaw: 0.0                         # optional
    pad:
      start: [-2.0, 2.0, 0.0]          # required, centre of the pad top at t = 0
      velocity: [0.0, 0.0, 0.0]        # optional constant velocity (m/s), or
      segments:                        # optional constant-velocity pieces
        - {duration: 5.0, velocity: [0.2, 0.0, 0.0]}
      after: stop                      # optional: stop | continue (after the segments)
      length: 0.9                      # optional, along the pad's yaw
      width: 0.6
      yaw: 0.0
      max_speed: 0.2                   # optional bound the path must respect (m/s)
    trigger:                           # optional, default immediate
      type: pad_reaches                # immediate | time | pad_reaches | pad_within
      position: [-1.0, 0.0, 0.0]       # pad_reaches: pad within `tolerance`, not nearing
      tolerance: 0.02
      # time: 3.0                      # time: seconds after the simulation starts
      # distance: 1.0                  # pad_within: horizontal pad-vehicle distance
      timeout: 60.0                    # longest wait before the run is aborted
    disturbances:                      # optional list
      - type: impulse
        force: [-1.0, 1.0, 0.0]        # N; or magnitude + direction, below
        # magnitude: [15.0, 25.0]      # N, a number or a [low, high] uniform draw
        # direction: random_horizontal # or a 3-vector
        duration: 3.0
        start_phase: 0.2               # or [low, high]; or start_time: (after start)
      - type: tether                   # a rope pulled by a hand (Section V-D/V-E)
        pull_force: [15.0, 25.0]       # N, largest spring tension of the pull
        anchor_distance: [2.0, 3.0]    # m, hand's horizontal distance from anchor_around
        anchor_direction_deg: [-180.0, 180.0]   # bearing from east (default: any)
        anchor_height: 1.0             # m above the ground
        anchor_around: pad_start       # or vehicle_start (their x, y)
        # anchor: [2.0, 0.0, 1.0]      # or a fixed hand position relative to pad.start
        duration: 2.0                  # s, the pull window
        start_phase: [0.1, 0.8]        # or start_time: as for the impulse
        stiffness: 1000.0              # N/m, rope and arm
        damping: 10.0                  # N s/m
        slack: 0.1                     # m of slack when the pull starts
        haul_speed: 1.0                # m/s hauled in
        haul_length: 0.4               # m hauled in at most (> slack)
      - type: wind                     # Appendix A, eq. 28-30
        force_ratio: 0.2               # F/mg; or speed: v_mag (m/s) or [low, high]
        direction: random              # or direction_deg: 45.0 (blowing towards)
        a_v: 0.1
        a_phi_deg: 30.0
        period: 30.0
        c_f: 1.0
        clock: simulation              # or maneuver: blows from the sim / maneuver start
        time_offset: [0.0, 30.0]       # s added to eq. 28-29's t: oscillation phase
    measurement: {rate_hz: 100.0, position_std: 0.0, yaw_std: 0.0,
                  dropout_probability: 0.0, dropout_duration: 0.0}
    runs: 1                            # seeded repetitions per method
    seed: 0
    sweep: {field: wind.force_ratio, values: [0.0, 0.2, 0.4]}   # optional
    limits: {hold_after_done: 5.0, max_time: 200.0}
    planner: {}                        # optional PlannerParams overrides (not mode)
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import yaml

from ..core.params import PLANNER_PARAM_SPECS, PlannerParams
from .disturbances import TETHER_MAX_STIFFNESS, DisturbanceModel, ImpulseForce, Tether, Wind
from .pad import PAD_LENGTH, PAD_WIDTH, LandingPad, MeasurementNoise, PadPath, PadPoseSensor

__all__ = ['ScenarioError', 'Trigger', 'Scenario', 'load_scenario', 'scenario_from_mapping',
           'scenario_dir', 'list_scenarios']


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names file, field and expectation."""


class _Reader:
    """Typed access to a YAML mapping with errors naming file and field."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, expected: str, value: Any = None, got: bool = True):
        tail = f', got {value!r}' if got else ''
        raise ScenarioError(f'{self.source}: field {path!r}: expected {expected}{tail}')

    def mapping(self, value, path: str, required=(), optional=()) -> dict:
        if not isinstance(value, Mapping):
            self.fail(path or '<top level>', 'a mapping', value)
        value = dict(value)
        for key in value:
            if not isinstance(key, str) or key not in required and key not in optional:
                known = ', '.join(sorted(set(required) | set(optional)))
                self.fail(_join(path, str(key)), f'no such field (known: {known})', got=False)
        for key in required:
            if key not in value:
                self.fail(_join(path, key), 'a value (the field is required)', got=False)
        return value

    def number(self, value, path: str, low=-math.inf, high=math.inf, integer=False) -> float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok and integer:
            ok = float(value).is_integer()
        if not ok or not math.isfinite(value) or not (low <= value <= high):
            kind = 'an integer' if integer else 'a finite number'
            self.fail(path, f'{kind} in [{low:g}, {high:g}]', value)
        return int(value) if integer else float(value)

    def vec3(self, value, path: str) -> tuple[float, float, float]:
        if not isinstance(value, (list, tuple)) or len(value) != 3 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in value):
            self.fail(path, '3 finite numbers [x, y, z]', value)
        return tuple(float(v) for v in value)

    def range_or_number(self, value, path: str, low: float, high: float):
        """Read a number, or a [low, high] pair for a seeded uniform draw."""
        if isinstance(value, (list, tuple)):
            if len(value) != 2:
                self.fail(path, f'a number or a [low, high] pair within [{low:g}, {high:g}]',
                          value)
            a = self.number(value[0], path + '[0]', low, high)
            b = self.number(value[1], path + '[1]', a, high)
            return (a, b)
        return self.number(value, path, low, high)

    def text(self, value, path: str, choices=None) -> str:
        if not isinstance(value, str) or (choices is not None and value not in choices):
            want = 'one of ' + ', '.join(repr(c) for c in choices) if choices else 'text'
            self.fail(path, want, value)
        return value


def _join(path: str, key: str) -> str:
    return f'{path}.{key}' if path else key


def _draw(value, rng: np.random.Generator) -> float:
    """Return a fixed number, or draw uniformly from a (low, high) pair."""
    if isinstance(value, tuple):
        return float(rng.uniform(value[0], value[1]))
    return float(value)


def _draw_start(d: Mapping, rng: np.random.Generator) -> tuple:
    """(start_phase, start_time) of a normalised impulse or tether entry, one drawn."""
    if d['start_phase'] is not None:
        return _draw(d['start_phase'], rng), None
    return None, _draw(d['start_time'], rng)


@dataclass(frozen=True)
class Trigger:
    """When the landing maneuver starts."""

    type: str = 'immediate'          # immediate | time | pad_reaches | pad_within
    time: float = 0.0                # s after the simulation start ('time')
    position: tuple | None = None    # m ('pad_reaches')
    tolerance: float = 0.02          # m ('pad_reaches')
    distance: float = 0.0            # m, horizontal ('pad_within')
    timeout: float = 60.0            # s, longest wait

    def fired(self, t: float, pad_position, vehicle_position, pad_velocity=None) -> bool:
        """
        Tell whether the start condition holds at sim time ``t``.

        ``pad_reaches`` holds when the pad is within ``tolerance`` of ``position``
        and no longer approaching it (it is there, or has just passed it).
        ``pad_within`` never holds here: it is the planner's own horizontal trigger
        (the supervisor's ``trigger: radius`` with ``trigger_radius = distance``, see
        :meth:`dmp_otsa_ros.sim.loop.RunRules.supervisor_values`), judged in one place.
        """
        if self.type == 'immediate':
            return True
        if self.type == 'time':
            return t >= self.time
        if self.type == 'pad_reaches':
            p = self.position
            if math.dist(pad_position, p) > self.tolerance:
                return False
            if pad_velocity is None:
                return True
            return sum((p[i] - pad_position[i]) * pad_velocity[i] for i in range(3)) <= 0.0
        return False


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see module doc for the file format)."""

    name: str
    description: str
    vehicle_start: tuple
    pad_start: tuple
    source: str = '<mapping>'
    vehicle_yaw: float = 0.0
    pad_segments: tuple = ()         # ((duration, (vx, vy, vz)), ...)
    pad_after: str = 'stop'
    pad_length: float = PAD_LENGTH
    pad_width: float = PAD_WIDTH
    pad_yaw: float = 0.0
    trigger: Trigger = Trigger()
    disturbances: tuple = ()         # normalised dicts, see _disturbance()
    measurement: MeasurementNoise = MeasurementNoise()
    runs: int = 1
    seed: int = 0
    sweep_field: str | None = None
    sweep_values: tuple = ()
    hold_after_done: float = 5.0
    max_time: float = 200.0
    planner: Mapping = field(default_factory=dict)
    paper: Mapping = field(default_factory=dict)

    # -- builders for the simulator and the ROS nodes ---------------------------------

    def make_pad(self) -> LandingPad:
        """Build the pad and its motion."""
        path = PadPath(self.pad_start, self.pad_segments, self.pad_after)
        return LandingPad(path, self.pad_length, self.pad_width, self.pad_yaw)

    def make_disturbances(self, seed: int | None = None, mass: float = 1.5,
                          gravity: float = 9.80665) -> DisturbanceModel:
        """
        Build the disturbances of one run; random choices are drawn from ``seed``.

        The same seed gives the same draws, so OTSA and NOA runs with one seed
        meet the same wind and pushes.
        """
        rng = np.random.default_rng(self.seed if seed is None else seed)
        items = []
        for d in self.disturbances:
            if d['type'] == 'impulse':
                if d['force'] is not None:
                    force = d['force']
                else:
                    magnitude = _draw(d['magnitude'], rng)
                    if d['direction'] == 'random_horizontal':
                        a = float(rng.uniform(-math.pi, math.pi))
                        u = (math.cos(a), math.sin(a), 0.0)
                    else:
                        v = d['direction']
                        n = math.sqrt(sum(c * c for c in v))
                        u = tuple(c / n for c in v)
                    force = tuple(magnitude * c for c in u)
                items.append(ImpulseForce(force, d['duration'], *_draw_start(d, rng)))
            elif d['type'] == 'tether':
                items.append(self._make_tether(d, rng))
            else:
                if d['direction'] == 'random':
                    phi = float(rng.uniform(-math.pi, math.pi))
                else:
                    phi = math.radians(d['direction'])
                kwargs = dict(a_v=d['a_v'], a_phi=math.radians(d['a_phi_deg']),
                              period=d['period'], mass=mass, c_f=d['c_f'], clock=d['clock'],
                              time_offset=_draw(d['time_offset'], rng))
                if d['force_ratio'] is not None:
                    ratio = _draw(d['force_ratio'], rng)
                    items.append(Wind.from_force_ratio(ratio, phi, gravity, **kwargs))
                else:
                    items.append(Wind(_draw(d['speed'], rng), phi, **kwargs))
        return DisturbanceModel(items)

    def tether_anchor(self, d: Mapping, rng: np.random.Generator) -> tuple:
        """Return the hand's position (m, ENU) of a tether entry ``d`` (draws: ``rng``)."""
        if d['anchor'] is not None:
            return tuple(self.pad_start[i] + d['anchor'][i] for i in range(3))
        distance = _draw(d['anchor_distance'], rng)
        bearing = math.radians(_draw(d['anchor_direction_deg'], rng))
        x, y, _ = self.vehicle_start if d['anchor_around'] == 'vehicle_start' else self.pad_start
        return (x + distance * math.cos(bearing), y + distance * math.sin(bearing),
                d['anchor_height'])

    def _make_tether(self, d: Mapping, rng: np.random.Generator) -> Tether:
        pull_force = _draw(d['pull_force'], rng)
        anchor = self.tether_anchor(d, rng)
        return Tether(anchor, pull_force, d['duration'], d['stiffness'], d['damping'],
                      d['slack'], d['haul_speed'], d['haul_length'], *_draw_start(d, rng))

    def make_sensor(self, pad: LandingPad, seed: int | None = None) -> PadPoseSensor:
        """Build a noisy pad-pose sensor for ``pad`` (seeded)."""
        return PadPoseSensor(pad, self.measurement, self.seed if seed is None else seed)

    def planner_params(self, mode: str) -> PlannerParams:
        """Table I parameters with this scenario's overrides, for ``mode``."""
        return PlannerParams.from_mapping({**dict(self.planner), 'mode': mode})

    def run_seeds(self) -> list[int]:
        """Return the seed of each repetition."""
        return [self.seed + i for i in range(self.runs)]

    def variants(self) -> list[tuple[Any, 'Scenario']]:
        """``[(value, scenario)]`` for each sweep value, or ``[(None, self)]``."""
        if self.sweep_field is None:
            return [(None, self)]
        return [(v, self.with_force_ratio(v)) for v in self.sweep_values]

    def with_force_ratio(self, ratio: float) -> 'Scenario':
        """Return a copy whose wind(s) have the mean force-to-weight ratio ``ratio``."""
        new = []
        for d in self.disturbances:
            if d['type'] == 'wind':
                d = {**d, 'force_ratio': float(ratio), 'speed': None}
            new.append(d)
        return dataclasses.replace(self, disturbances=tuple(new), sweep_field=None,
                                   sweep_values=(), name=f'{self.name}[F/mg={ratio:g}]')

    def with_runs(self, runs: int) -> 'Scenario':
        return dataclasses.replace(self, runs=int(runs))


_IMPULSE_KEYS = ('type', 'force', 'magnitude', 'direction', 'duration', 'start_phase',
                 'start_time')
_TETHER_KEYS = ('type', 'anchor', 'anchor_distance', 'anchor_direction_deg', 'anchor_height',
                'anchor_around', 'pull_force', 'duration', 'stiffness', 'damping', 'slack',
                'haul_speed', 'haul_length', 'start_phase', 'start_time')
_WIND_KEYS = ('type', 'force_ratio', 'speed', 'direction', 'direction_deg', 'a_v',
              'a_phi_deg', 'period', 'c_f', 'clock', 'time_offset')


def _start(r: _Reader, d: Mapping, path: str) -> dict:
    """Read the start of an impulse or a pull: exactly one of start_phase, start_time."""
    out = {'start_phase': None, 'start_time': None}
    if ('start_phase' in d) == ('start_time' in d):
        r.fail(path + '.start_phase', "exactly one of 'start_phase' and 'start_time'",
               got=False)
    if 'start_phase' in d:
        out['start_phase'] = r.range_or_number(d['start_phase'], path + '.start_phase',
                                               0.0, 1.0)
    else:
        out['start_time'] = r.range_or_number(d['start_time'], path + '.start_time',
                                              0.0, 1e4)
    return out


def _tether(r: _Reader, value, path: str) -> dict:
    """Read a 'type: tether' entry (see the module doc and :class:`Tether`)."""
    d = r.mapping(value, path, ('type', 'pull_force'), _TETHER_KEYS)
    p = path + '.'
    out = {'type': 'tether', 'anchor': None, 'anchor_distance': None,
           'pull_force': r.range_or_number(d['pull_force'], p + 'pull_force', 0.0, 1e3),
           'duration': r.number(d.get('duration', 2.0), p + 'duration', 0.0, 1e4),
           'stiffness': r.number(d.get('stiffness', 1000.0), p + 'stiffness', 1.0,
                                 TETHER_MAX_STIFFNESS),
           'damping': r.number(d.get('damping', 10.0), p + 'damping', 0.0, 1e3),
           'slack': r.number(d.get('slack', 0.1), p + 'slack', 0.0, 100.0),
           'haul_speed': r.number(d.get('haul_speed', 1.0), p + 'haul_speed', 0.01, 10.0),
           'haul_length': r.number(d.get('haul_length', 0.4), p + 'haul_length', 0.0, 100.0),
           'anchor_direction_deg': None, 'anchor_height': None, 'anchor_around': None}
    if out['haul_length'] <= out['slack']:
        r.fail(p + 'haul_length', f'more than slack = {out["slack"]:g} m (else the rope never '
               'goes taut)', d.get('haul_length', 0.4))
    drawn = ('anchor_distance', 'anchor_direction_deg', 'anchor_height', 'anchor_around')
    if 'anchor' in d:
        extra = [k for k in drawn if k in d]
        if extra:
            r.fail(p + extra[0], "no value with 'anchor' (give either 'anchor' or "
                   "'anchor_distance')", got=False)
        out['anchor'] = r.vec3(d['anchor'], p + 'anchor')
    else:
        if 'anchor_distance' not in d:
            r.fail(p + 'anchor', "a hand position [x, y, z] relative to the pad's start (m), "
                   "or 'anchor_distance'", got=False)
        out['anchor_distance'] = r.range_or_number(d['anchor_distance'], p + 'anchor_distance',
                                                   0.1, 100.0)
        out['anchor_direction_deg'] = r.range_or_number(
            d.get('anchor_direction_deg', [-180.0, 180.0]), p + 'anchor_direction_deg',
            -360.0, 360.0)
        out['anchor_height'] = r.number(d.get('anchor_height', 1.0), p + 'anchor_height',
                                        0.0, 100.0)
        out['anchor_around'] = r.text(d.get('anchor_around', 'pad_start'), p + 'anchor_around',
                                      ('pad_start', 'vehicle_start'))
    out.update(_start(r, d, path))
    return out


def _disturbance(r: _Reader, value, path: str) -> dict:
    if not isinstance(value, Mapping) or 'type' not in value:
        r.fail(path, "a mapping with 'type: impulse', 'type: tether' or 'type: wind'", value)
    kind = r.text(value['type'], path + '.type', ('impulse', 'tether', 'wind'))
    if kind == 'impulse':
        d = r.mapping(value, path, ('type', 'duration'), _IMPULSE_KEYS)
        out = {'type': 'impulse', 'force': None, 'magnitude': None, 'direction': None,
               'duration': r.number(d['duration'], path + '.duration', 0.0, 1e4)}
        if 'force' in d:
            if 'magnitude' in d or 'direction' in d:
                r.fail(path + '.force', "either 'force' or 'magnitude' with 'direction'",
                       got=False)
            out['force'] = r.vec3(d['force'], path + '.force')
        else:
            if 'magnitude' not in d:
                r.fail(path + '.force', "a force [x, y, z] (N), or 'magnitude' and "
                       "'direction'", got=False)
            out['magnitude'] = r.range_or_number(d['magnitude'], path + '.magnitude', 0.0,
                                                 1e4)
            direction = d.get('direction', 'random_horizontal')
            if isinstance(direction, str):
                out['direction'] = r.text(direction, path + '.direction',
                                          ('random_horizontal',))
            else:
                v = r.vec3(direction, path + '.direction')
                if not any(v):
                    r.fail(path + '.direction', 'a non-zero vector', direction)
                out['direction'] = v
        out.update(_start(r, d, path))
        return out
    if kind == 'tether':
        return _tether(r, value, path)
    d = r.mapping(value, path, ('type',), _WIND_KEYS)
    out = {'type': 'wind', 'force_ratio': None, 'speed': None,
           'a_v': r.number(d.get('a_v', 0.1), path + '.a_v', 0.0, 10.0),
           'a_phi_deg': r.number(d.get('a_phi_deg', 30.0), path + '.a_phi_deg', 0.0, 360.0),
           'period': r.number(d.get('period', 30.0), path + '.period', 1e-3, 1e6),
           'c_f': r.number(d.get('c_f', 1.0), path + '.c_f', 1e-6, 1e3),
           'clock': r.text(d.get('clock', 'maneuver'), path + '.clock',
                           ('maneuver', 'simulation')),
           'time_offset': r.range_or_number(d.get('time_offset', 0.0), path + '.time_offset',
                                            0.0, 1e6)}
    if ('force_ratio' in d) == ('speed' in d):
        r.fail(path + '.force_ratio', "exactly one of 'force_ratio' (F/mg) and 'speed' (m/s)",
               got=False)
    if 'force_ratio' in d:
        out['force_ratio'] = r.range_or_number(d['force_ratio'], path + '.force_ratio', 0.0,
                                               10.0)
    else:
        out['speed'] = r.range_or_number(d['speed'], path + '.speed', 0.0, 100.0)
    if 'direction' in d and 'direction_deg' in d:
        r.fail(path + '.direction', "either 'direction: random' or 'direction_deg'",
               got=False)
    if 'direction_deg' in d:
        out['direction'] = r.number(d['direction_deg'], path + '.direction_deg', -360.0,
                                    360.0)
    else:
        out['direction'] = r.text(d.get('direction', 'random'), path + '.direction',
                                  ('random',))
    return out


def scenario_from_mapping(data, source: str = '<mapping>') -> Scenario:
    """Validate a parsed YAML mapping into a :class:`Scenario` (``source`` names it)."""
    r = _Reader(source)
    top = r.mapping(data, '', ('name', 'description', 'vehicle', 'pad'),
                    ('paper', 'trigger', 'disturbances', 'measurement', 'runs', 'seed',
                     'sweep', 'limits', 'planner'))
    kw: dict[str, Any] = {'source': source}
    kw['name'] = r.text(top['name'], 'name')
    kw['description'] = r.text(top['description'], 'description')
    if 'paper' in top:
        if not isinstance(top['paper'], Mapping):
            r.fail('paper', 'a mapping (the paper\'s figures)', top['paper'])
        kw['paper'] = dict(top['paper'])

    veh = r.mapping(top['vehicle'], 'vehicle', ('start',), ('yaw',))
    kw['vehicle_start'] = r.vec3(veh['start'], 'vehicle.start')
    if kw['vehicle_start'][2] < 0.0:
        r.fail('vehicle.start', 'a start at or above the ground (z >= 0)', veh['start'])
    kw['vehicle_yaw'] = r.number(veh.get('yaw', 0.0), 'vehicle.yaw', -2 * math.pi,
                                 2 * math.pi)

    pad = r.mapping(top['pad'], 'pad', ('start',),
                    ('velocity', 'segments', 'after', 'length', 'width', 'yaw', 'max_speed'))
    kw['pad_start'] = r.vec3(pad['start'], 'pad.start')
    if kw['pad_start'][2] < 0.0:
        r.fail('pad.start', 'a pad top at or above the ground (z >= 0)', pad['start'])
    if 'velocity' in pad and 'segments' in pad:
        r.fail('pad.velocity', "either 'velocity' or 'segments', not both", got=False)
    segments = []
    if 'velocity' in pad:
        v = r.vec3(pad['velocity'], 'pad.velocity')
        if any(v):
            segments.append((math.inf, v))
    if 'segments' in pad:
        if not isinstance(pad['segments'], list) or not pad['segments']:
            r.fail('pad.segments', 'a non-empty list of {duration, velocity}', pad['segments'])
        for i, seg in enumerate(pad['segments']):
            path = f'pad.segments[{i}]'
            seg = r.mapping(seg, path, ('duration', 'velocity'))
            duration = seg['duration']
            if duration == 'inf' or duration == float('inf'):
                duration = math.inf
            else:
                duration = r.number(duration, path + '.duration', 1e-6, 1e6)
            if not math.isfinite(duration) and i != len(pad['segments']) - 1:
                r.fail(path + '.duration', 'a finite duration (only the last may be inf)',
                       seg['duration'])
            segments.append((duration, r.vec3(seg['velocity'], path + '.velocity')))
    kw['pad_segments'] = tuple(segments)
    kw['pad_after'] = r.text(pad.get('after', 'stop'), 'pad.after', ('stop', 'continue'))
    kw['pad_length'] = r.number(pad.get('length', PAD_LENGTH), 'pad.length', 0.01, 100.0)
    kw['pad_width'] = r.number(pad.get('width', PAD_WIDTH), 'pad.width', 0.01, 100.0)
    kw['pad_yaw'] = r.number(pad.get('yaw', 0.0), 'pad.yaw', -2 * math.pi, 2 * math.pi)
    if 'max_speed' in pad:
        vmax = r.number(pad['max_speed'], 'pad.max_speed', 0.0, 100.0)
        for i, (_, v) in enumerate(segments):
            if math.hypot(v[0], v[1]) > vmax + 1e-9:
                r.fail('pad.segments' if 'segments' in pad else 'pad.velocity',
                       f'a pad speed of at most pad.max_speed = {vmax:g} m/s '
                       f'(segment {i} has {math.hypot(v[0], v[1]):g} m/s)', got=False)

    trig = r.mapping(top.get('trigger', {'type': 'immediate'}), 'trigger', ('type',),
                     ('time', 'position', 'tolerance', 'distance', 'timeout'))
    ttype = r.text(trig['type'], 'trigger.type',
                   ('immediate', 'time', 'pad_reaches', 'pad_within'))
    needs = {'time': 'time', 'pad_reaches': 'position', 'pad_within': 'distance'}
    if ttype in needs and needs[ttype] not in trig:
        r.fail(f'trigger.{needs[ttype]}', f'a value (required by trigger.type {ttype!r})',
               got=False)
    kw['trigger'] = Trigger(
        type=ttype,
        time=r.number(trig.get('time', 0.0), 'trigger.time', 0.0, 1e4),
        position=r.vec3(trig['position'], 'trigger.position') if 'position' in trig else None,
        tolerance=r.number(trig.get('tolerance', 0.02), 'trigger.tolerance', 1e-6, 100.0),
        distance=r.number(trig.get('distance', 0.0), 'trigger.distance', 0.0, 1e4),
        timeout=r.number(trig.get('timeout', 60.0), 'trigger.timeout', 0.0, 1e4))

    dist = top.get('disturbances', [])
    if not isinstance(dist, list):
        r.fail('disturbances', 'a list of disturbances', dist)
    kw['disturbances'] = tuple(_disturbance(r, d, f'disturbances[{i}]')
                               for i, d in enumerate(dist))

    meas = r.mapping(top.get('measurement', {}), 'measurement', (),
                     ('rate_hz', 'position_std', 'yaw_std', 'dropout_probability',
                      'dropout_duration'))
    kw['measurement'] = MeasurementNoise(
        rate_hz=r.number(meas.get('rate_hz', 100.0), 'measurement.rate_hz', 1.0, 1000.0),
        position_std=r.number(meas.get('position_std', 0.0), 'measurement.position_std',
                              0.0, 10.0),
        yaw_std=r.number(meas.get('yaw_std', 0.0), 'measurement.yaw_std', 0.0, 10.0),
        dropout_probability=r.number(meas.get('dropout_probability', 0.0),
                                     'measurement.dropout_probability', 0.0, 1.0),
        dropout_duration=r.number(meas.get('dropout_duration', 0.0),
                                  'measurement.dropout_duration', 0.0, 1e3))

    kw['runs'] = r.number(top.get('runs', 1), 'runs', 1, 1000, integer=True)
    kw['seed'] = r.number(top.get('seed', 0), 'seed', 0, 2 ** 31, integer=True)

    if 'sweep' in top:
        sw = r.mapping(top['sweep'], 'sweep', ('field', 'values'))
        r.text(sw['field'], 'sweep.field', ('wind.force_ratio',))
        if not any(d['type'] == 'wind' for d in kw['disturbances']):
            r.fail('sweep.field', "a 'type: wind' entry under disturbances to sweep",
                   got=False)
        values = sw['values']
        if not isinstance(values, list) or not values:
            r.fail('sweep.values', 'a non-empty list of F/mg values', values)
        kw['sweep_field'] = sw['field']
        kw['sweep_values'] = tuple(r.number(v, f'sweep.values[{i}]', 0.0, 10.0)
                                   for i, v in enumerate(values))

    lim = r.mapping(top.get('limits', {}), 'limits', (), ('hold_after_done', 'max_time'))
    kw['hold_after_done'] = r.number(lim.get('hold_after_done', 5.0), 'limits.hold_after_done',
                                     0.0, 1e3)
    kw['max_time'] = r.number(lim.get('max_time', 200.0), 'limits.max_time', 1.0, 1e5)

    planner = top.get('planner', {})
    if not isinstance(planner, Mapping):
        r.fail('planner', 'a mapping of planner parameters', planner)
    for key in planner:
        if key not in PLANNER_PARAM_SPECS or key == 'mode':
            r.fail(f'planner.{key}', 'a planner parameter other than mode (known: '
                   + ', '.join(sorted(k for k in PLANNER_PARAM_SPECS if k != 'mode')) + ')',
                   got=False)
    try:
        PlannerParams.from_mapping(dict(planner))
    except ValueError as exc:
        raise ScenarioError(f'{source}: field \'planner\': {exc}') from None
    kw['planner'] = dict(planner)
    return Scenario(**kw)


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Read and validate a scenario file; :class:`ScenarioError` names what is wrong."""
    path = os.fspath(path)
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
    except OSError as exc:
        raise ScenarioError(f'{path}: cannot read the scenario file: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f'{path}: not valid YAML: {exc}') from None
    return scenario_from_mapping(data, path)


def scenario_dir() -> str:
    """``config/scenarios`` of the source tree, or of the installed share directory."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', '..', 'config', 'scenarios')]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory('dmp_otsa_ros'), 'config',
                                       'scenarios'))
    except Exception:   # no ament index (pip install): fine
        pass
    import sys
    candidates.append(os.path.join(sys.prefix, 'share', 'dmp_otsa_ros', 'config', 'scenarios'))
    for c in candidates:
        if os.path.isdir(c):
            return os.path.normpath(c)
    raise ScenarioError('config/scenarios: directory not found (looked in '
                        + ', '.join(os.path.normpath(c) for c in candidates) + ')')


def list_scenarios(directory: str | None = None) -> dict[str, str]:
    """``{name (file stem): path}`` of every ``*.yaml`` under ``directory``."""
    directory = directory or scenario_dir()
    out = {}
    for entry in sorted(os.listdir(directory)):
        if entry.endswith('.yaml'):
            out[entry[:-5]] = os.path.join(directory, entry)
    return out
