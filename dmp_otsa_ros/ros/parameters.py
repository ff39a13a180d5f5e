"""
ROS parameters from spec tables: descriptors, declaration, validated reading, guards.

A node describes its parameters once, as a table of
:class:`dmp_otsa_ros.core.params.ParamSpec` (the planner's is
:data:`~dmp_otsa_ros.core.params.PLANNER_PARAM_SPECS`). From the table this module
builds the ``rcl_interfaces/ParameterDescriptor`` of each parameter (type,
``FloatingPointRange`` / ``IntegerRange``, description with the unit, the allowed
values as ``additional_constraints``), declares them, reads them into a validated
object, and guards runtime changes. Besides the core kinds (``'float'``,
``'int'``, ``'choice'``, ``'vector3'``) a node's own table may use ``'bool'`` and
``'string'``.

Typical use in a node::

    self._params = NodeParameters(self, SPECS, factory=MyConfig.from_mapping,
                                  on_change=self._on_params)
    cfg = self._params.value        # the validated object

Start-up: a value outside its range (from a parameter file or an override)
raises ``ValueError`` naming the parameter, the value and the allowed range.
Runtime: ``set_parameters`` with such a value is refused (``successful=False``)
with the same kind of reason; accepted changes reach ``on_change`` after rclpy
stored them.
"""

from __future__ import annotations

import re
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from dmp_otsa_ros.core.params import PLANNER_PARAM_SPECS, ParamSpec

__all__ = [
    'range_text', 'validate_value', 'descriptor_from_spec', 'planner_descriptors',
    'declare_from_specs', 'read_from_specs', 'NodeParameters',
]

_TYPES = {
    'float': ParameterType.PARAMETER_DOUBLE,
    'int': ParameterType.PARAMETER_INTEGER,
    'choice': ParameterType.PARAMETER_STRING,
    'string': ParameterType.PARAMETER_STRING,
    'bool': ParameterType.PARAMETER_BOOL,
    'vector3': ParameterType.PARAMETER_DOUBLE_ARRAY,
}
_TYPE_WORDS = {
    'float': 'a double (write 2.0, not 2)', 'int': 'an integer', 'choice': 'a string',
    'string': 'a string', 'bool': 'a bool', 'vector3': 'a list of 3 doubles (write 0.0, not 0)',
}


def range_text(spec: ParamSpec) -> str:
    """Return the allowed values of ``spec`` in words (:meth:`ParamSpec.range_text`)."""
    return spec.range_text()


def validate_value(spec: ParamSpec, value: Any) -> Any:
    """Return ``value`` normalised, or raise ValueError naming parameter, value and range."""
    return spec.validate(value)


def descriptor_from_spec(spec: ParamSpec, read_only: bool = False) -> ParameterDescriptor:
    """Build the ParameterDescriptor of ``spec``: type, range, description, constraints."""
    if spec.kind not in _TYPES:
        raise ValueError(f'parameter {spec.name!r} has unknown kind {spec.kind!r}')
    description = spec.description + (f' [{spec.unit}]' if spec.unit else '')
    desc = ParameterDescriptor(
        name=spec.name, type=_TYPES[spec.kind], description=description,
        additional_constraints='allowed: ' + range_text(spec), read_only=read_only)
    if spec.kind == 'float':
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    elif spec.kind == 'int':
        desc.integer_range = [IntegerRange(
            from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return desc


def planner_descriptors() -> Dict[str, ParameterDescriptor]:
    """Descriptors of every planner parameter of docs/interface.md."""
    return {name: descriptor_from_spec(spec) for name, spec in PLANNER_PARAM_SPECS.items()}


def _default(spec: ParamSpec) -> Any:
    if spec.kind == 'vector3':
        return [float(v) for v in spec.default]
    if spec.kind == 'float':
        return float(spec.default)
    return spec.default


def declare_from_specs(node, specs: Iterable[ParamSpec]) -> None:
    """
    Declare every spec on ``node`` (one at a time, so an error names its parameter).

    Raises ValueError naming the parameter, the value and the allowed range when
    an override is out of range or of the wrong type.
    """
    for spec in specs:
        try:
            node.declare_parameter(spec.name, _default(spec), descriptor_from_spec(spec))
        except InvalidParameterValueException as exc:
            # rclpy's message reads 'Invalid parameter value (<value>) for parameter. ...'
            found = re.search(r'value \((.*?)\) for parameter', str(exc))
            value = found.group(1) if found else '?'
            raise ValueError(f'parameter {spec.name!r} = {value} is out of range: allowed '
                             f'{range_text(spec)}') from None
        except InvalidParameterTypeException as exc:
            # rclpy's message reads "Trying to set parameter 'b' to 'yes' of type ..."
            found = re.search(r"parameter '[^']*' to (.*?) of type", str(exc))
            value = f' = {found.group(1)}' if found else ''
            raise ValueError(f'parameter {spec.name!r}{value} has the wrong type: expected '
                             f'{_TYPE_WORDS[spec.kind]}, allowed {range_text(spec)}') from None


def read_from_specs(node, specs: Iterable[ParamSpec]) -> Dict[str, Any]:
    """Read and validate every spec's parameter; ValueError names the first bad one."""
    return {spec.name: validate_value(spec, node.get_parameter(spec.name).value)
            for spec in specs}


class NodeParameters:
    """
    Declare a spec table on a node, hold the validated object, guard changes.

    Parameters
    ----------
    node : rclpy.node.Node
    specs : iterable of ParamSpec
    factory : callable(dict) -> object, optional
        Builds the validated object from ``{name: value}`` (cross-field checks
        belong here and raise ValueError); default: the dict itself.
    on_change : callable(object, set of names), optional
        Called after rclpy stored an accepted runtime change.

    """

    def __init__(self, node, specs: Iterable[ParamSpec],
                 factory: Optional[Callable[[Dict[str, Any]], Any]] = None,
                 on_change: Optional[Callable[[Any, set], None]] = None):
        self._node = node
        self._specs: Mapping[str, ParamSpec] = {s.name: s for s in specs}
        self._factory = factory or dict
        self._on_change = on_change
        declare_from_specs(node, self._specs.values())
        self._values = read_from_specs(node, self._specs.values())
        self.value = self._factory(dict(self._values))
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._applied)

    @property
    def values(self) -> Dict[str, Any]:
        """The current validated values, by name (a copy)."""
        return dict(self._values)

    def _candidate(self, params: List[Parameter]) -> Dict[str, Any]:
        values = dict(self._values)
        for param in params:
            spec = self._specs.get(param.name)
            if spec is not None:
                values[param.name] = validate_value(spec, param.value)
        return values

    def _check(self, params: List[Parameter]) -> SetParametersResult:
        try:
            self._factory(self._candidate(params))
        except ValueError as exc:
            self._node.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _applied(self, params: List[Parameter]) -> None:
        changed = {p.name for p in params if p.name in self._specs}
        if not changed:
            return
        self._values = self._candidate(params)
        self.value = self._factory(dict(self._values))
        if self._on_change is not None:
            self._on_change(self.value, changed)
