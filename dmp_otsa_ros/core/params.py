"""
Planner parameters: the one source of names, defaults, ranges and descriptions.

Defaults are the paper's Table I (DMP side) and Section IV-B (the demonstration).
``config/planner.yaml`` repeats them for ROS users; a test keeps the two equal.
The ROS parameter descriptors are built from :data:`PLANNER_PARAM_SPECS`, so a
range is written once, here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

__all__ = [
    'ParamSpec',
    'PLANNER_PARAM_SPECS',
    'PlannerParams',
    'check_finite_vector',
    'check_known',
    'check_number',
]


@dataclass(frozen=True)
class ParamSpec:
    """
    Name, default, closed range and meaning of one parameter.

    ``kind`` is ``'float'``, ``'int'``, ``'choice'``, ``'vector3'``, ``'bool'`` or
    ``'string'``. For ``'choice'`` the allowed values are ``choices``; for
    ``'vector3'`` the range bounds every component; a ``'string'`` may be empty only
    when its default is (empty then means "none"), and is one of ``choices`` if any.
    """

    name: str
    default: Any
    kind: str
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    unit: str = ''

    def range_text(self) -> str:
        """Return the allowed values in words."""
        if self.kind == 'bool':
            return 'true or false'
        if self.kind == 'string':
            if self.choices:
                return 'one of ' + ', '.join(repr(c) for c in self.choices)
            return 'a string' if self.default == '' else 'a non-empty string'
        if self.kind == 'choice':
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        text = f'[{self.low:g}, {self.high:g}]'
        if self.kind == 'vector3':
            text = f'3 finite numbers, each in {text}'
        return text

    def validate(self, value: Any) -> Any:
        """Return ``value`` normalised to the spec's type, or raise ValueError."""
        if self.kind == 'bool':
            if not isinstance(value, bool):
                raise ValueError(
                    f'parameter {self.name!r} = {value!r} is invalid: allowed {self.range_text()}')
            return value
        if self.kind == 'string':
            if not isinstance(value, str) or (not value.strip() and self.default != '') or \
                    (self.choices and value not in self.choices):
                raise ValueError(
                    f'parameter {self.name!r} = {value!r} is invalid: allowed {self.range_text()}')
            return value
        if self.kind == 'choice':
            if not isinstance(value, str) or value.lower() not in self.choices:
                raise ValueError(
                    f'parameter {self.name!r} = {value!r} is invalid: allowed {self.range_text()}')
            return value.lower()
        if self.kind == 'vector3':
            return check_finite_vector(f'parameter {self.name!r}', value, self.low, self.high)
        if self.kind == 'int':
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not float(value).is_integer():
                raise ValueError(
                    f'parameter {self.name!r} = {value!r} is invalid: allowed an integer in '
                    f'{self.range_text()}')
            value = int(value)
        return check_number(self.name, value, self.low, self.high,
                            integer=self.kind == 'int')


def check_known(what: str, values: Mapping[str, Any], specs: Mapping[str, ParamSpec]) -> None:
    """Raise ValueError naming the ``what`` parameters in ``values`` that ``specs`` lacks."""
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise ValueError(f'unknown {what} parameter(s) {unknown}; known: {sorted(specs)}')


def check_number(name: str, value: Any, low: float, high: float, integer: bool = False):
    """Check ``low <= value <= high`` and finiteness; raise a ValueError naming all three."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'parameter {name!r} = {value!r} is invalid: allowed a number in '
                         f'[{low:g}, {high:g}]')
    if not math.isfinite(value) or not (low <= value <= high):
        raise ValueError(f'parameter {name!r} = {value!r} is out of range: allowed '
                         f'[{low:g}, {high:g}]')
    return int(value) if integer else float(value)


def check_finite_vector(name: str, value: Any, low: float | None = None,
                        high: float | None = None) -> tuple[float, float, float]:
    """Return ``value`` as a 3-tuple of floats; raise ValueError naming ``name`` if not."""
    try:
        items = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ValueError(f'{name} = {value!r} is invalid: expected 3 finite numbers') from None
    if len(items) != 3 or not all(math.isfinite(v) for v in items):
        raise ValueError(f'{name} = {value!r} is invalid: expected 3 finite numbers')
    if low is not None and not all(low <= v <= high for v in items):
        raise ValueError(f'{name} = {value!r} is out of range: allowed each in '
                         f'[{low:g}, {high:g}]')
    return tuple(items)


_SPECS: Sequence[ParamSpec] = (
    ParamSpec('alpha_y', 25.0, 'float', 'DMP spring gain alpha_y (eq. 1, 17)', 0.01, 1000.0),
    ParamSpec('beta_y', 6.25, 'float',
              'DMP damping ratio term beta_y; alpha_y = 4 beta_y is critically damped',
              0.001, 1000.0),
    ParamSpec('alpha_x', 4.6052, 'float',
              'canonical system decay alpha_x (eq. 3, 20); ln(100) puts s = 0.01 at t = tau',
              0.01, 100.0),
    ParamSpec('n_basis', 300, 'int', 'number N of Gaussian basis functions (eq. 4-5)', 2, 2000),
    ParamSpec('kappa_tau', 10.0, 'float',
              'rate kappa_tau at which tau follows tau_g (eq. 21)', 0.01, 1000.0, unit='1/s'),
    ParamSpec('k_c', 150.0, 'float',
              'error gain k_c of the OTSA law: tau_g += k_c e_t^2 (eq. 22)', 0.0, 10000.0,
              unit='s/m^2'),
    ParamSpec('alpha_e', 0.98, 'float',
              'low-pass factor alpha_e of the tracking error, per 1/rate_hz step (eq. 23)',
              0.0, 0.9999),
    ParamSpec('tau_g_max', 8.0, 'float',
              'upper bound on the goal distance ||g - y0|| used by the distance term of '
              'tau_g (eq. 16, 22)', 0.001, 1000.0, unit='m'),
    ParamSpec('tau_g_min', 1.732, 'float',
              'lower bound on the goal distance ||g - y0|| used by the distance term of '
              'tau_g (eq. 16, 22)', 0.001, 1000.0, unit='m'),
    ParamSpec('rate_hz', 100.0, 'float', 'planner integration and setpoint rate', 1.0, 1000.0,
              unit='Hz'),
    ParamSpec('s_end', 0.01, 'float', 'the maneuver ends when the phase s falls to s_end',
              1e-6, 0.999),
    ParamSpec('mode', 'otsa', 'choice',
              "'otsa': DMP-OTSA; 'noa': the baseline without error adaptation; "
              "'robust': DMP-OTSA-R, OTSA with lag compensation and a bounded tau "
              '(docs/robust.md)',
              choices=('otsa', 'noa', 'robust')),
    ParamSpec('demo_start', (0.0, 0.0, 0.0), 'vector3',
              'start y0_d of the prescribed demonstration (Section IV-B)', -1000.0, 1000.0,
              unit='m'),
    ParamSpec('demo_goal', (1.0, 1.0, 1.0), 'vector3',
              'goal g_d of the prescribed demonstration (Section IV-B)', -1000.0, 1000.0,
              unit='m'),
    ParamSpec('demo_duration', 4.83, 'float', 'duration T = tau_d of the demonstration',
              0.01, 1000.0, unit='s'),
    ParamSpec('demo_tm_ratio', 0.5, 'float',
              'T_m / T: when x and y of the demonstration arrive (eq. 24-25)', 0.001, 0.999),
    ParamSpec('demo_ts_ratio', 0.1, 'float',
              'T_s / T: when z of the demonstration starts (eq. 26)', 0.001, 0.998),
    ParamSpec('tau_max', 60.0, 'float',
              'ceiling: a tau above this ends the maneuver with outcome CEILING', 0.1, 1.0e5,
              unit='s'),
    ParamSpec('duration_max', 120.0, 'float',
              'ceiling: a maneuver longer than this ends with outcome CEILING', 0.1, 1.0e5,
              unit='s'),
    ParamSpec('max_step', 0.1, 'float',
              'the longest time one tick integrates (at least 1 / rate_hz); the rest of a '
              'longer gap (a stalled machine, a clock jump) pauses the maneuver instead of '
              'jumping the setpoint', 0.001, 1.0, unit='s'),
    ParamSpec('lag_time', 3.0, 'float',
              "mode 'robust': time constant T_b of the horizontal lag estimate b, "
              "b' = (y_s - y)_xy / T_b; the position setpoint is y - b", 0.1, 100.0, unit='s'),
    ParamSpec('lag_max', 0.5, 'float',
              "mode 'robust': the largest lag compensation |b| (horizontal)", 0.0, 5.0,
              unit='m'),
    ParamSpec('lag_error_max', 0.5, 'float',
              "mode 'robust': b integrates only while the horizontal residual |y_s - y| is "
              'at most this (a push is not a lag)', 0.0, 10.0, unit='m'),
    ParamSpec('lag_gain', 0.5, 'float',
              "mode 'robust': proportional part K_b of the lag compensation, "
              'b + K_b (y_s - y)_xy', 0.0, 5.0),
    ParamSpec('transient_time', 4.0, 'float',
              "mode 'robust': time constant T_r of the slow part of the residual; tau "
              'adapts to |r - LP(r)| only (the transient part)', 0.1, 100.0, unit='s'),
    ParamSpec('tau_growth_max', 3.0, 'float',
              "mode 'robust': tau_g is at most this times its distance term (eq. 22), so "
              'a maneuver lasts at most about this times its nominal duration', 1.0, 100.0),
    ParamSpec('max_residual', 1.0, 'float',
              "mode 'robust': a horizontal residual |y_s - y| above this ends the maneuver "
              'as OFF_TRACK (abort to the hold) instead of landing off the pad', 0.05, 100.0,
              unit='m'),
    ParamSpec('yaw_mode', 'hold', 'choice',
              "'hold': keep the yaw of the start; 'pad': turn smoothly to the pad's heading",
              choices=('hold', 'pad')),
)

PLANNER_PARAM_SPECS: Mapping[str, ParamSpec] = {spec.name: spec for spec in _SPECS}


def _default(name: str):
    return field(default=PLANNER_PARAM_SPECS[name].default)


@dataclass(frozen=True)
class PlannerParams:
    """
    Validated planner parameters (paper Table I defaults).

    Every field is checked against :data:`PLANNER_PARAM_SPECS` on construction;
    cross-field rules: ``tau_g_min <= tau_g_max``, ``demo_ts_ratio <
    demo_tm_ratio`` (the paper's T > T_m > T_s), ``demo_goal != demo_start``.
    """

    alpha_y: float = _default('alpha_y')
    beta_y: float = _default('beta_y')
    alpha_x: float = _default('alpha_x')
    n_basis: int = _default('n_basis')
    kappa_tau: float = _default('kappa_tau')
    k_c: float = _default('k_c')
    alpha_e: float = _default('alpha_e')
    tau_g_max: float = _default('tau_g_max')
    tau_g_min: float = _default('tau_g_min')
    rate_hz: float = _default('rate_hz')
    s_end: float = _default('s_end')
    mode: str = _default('mode')
    demo_start: tuple = _default('demo_start')
    demo_goal: tuple = _default('demo_goal')
    demo_duration: float = _default('demo_duration')
    demo_tm_ratio: float = _default('demo_tm_ratio')
    demo_ts_ratio: float = _default('demo_ts_ratio')
    tau_max: float = _default('tau_max')
    duration_max: float = _default('duration_max')
    max_step: float = _default('max_step')
    lag_time: float = _default('lag_time')
    lag_max: float = _default('lag_max')
    lag_error_max: float = _default('lag_error_max')
    lag_gain: float = _default('lag_gain')
    transient_time: float = _default('transient_time')
    tau_growth_max: float = _default('tau_growth_max')
    max_residual: float = _default('max_residual')
    yaw_mode: str = _default('yaw_mode')

    def __post_init__(self):
        for spec in _SPECS:
            object.__setattr__(self, spec.name, spec.validate(getattr(self, spec.name)))
        if self.tau_g_min > self.tau_g_max:
            raise ValueError(f'parameter tau_g_min = {self.tau_g_min!r} is out of range: '
                             f'allowed at most tau_g_max = {self.tau_g_max!r}')
        if self.demo_ts_ratio >= self.demo_tm_ratio:
            raise ValueError(f'parameter demo_ts_ratio = {self.demo_ts_ratio!r} is out of range:'
                             f' allowed below demo_tm_ratio = {self.demo_tm_ratio!r} '
                             '(the paper needs T > T_m > T_s)')
        if self.demo_goal == self.demo_start:
            raise ValueError(f'parameter demo_goal = {self.demo_goal!r} is invalid: '
                             'it must differ from demo_start')

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> 'PlannerParams':
        """Build from a mapping (a YAML dict); unknown names raise ValueError."""
        check_known('planner', values, PLANNER_PARAM_SPECS)
        return cls(**dict(values))

    def replace(self, **changes) -> 'PlannerParams':
        """Return a validated copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        """Plain dict with lists for vectors (as in a ROS parameter file)."""
        out = dataclasses.asdict(self)
        for spec in _SPECS:
            if spec.kind == 'vector3':
                out[spec.name] = list(out[spec.name])
        return out
