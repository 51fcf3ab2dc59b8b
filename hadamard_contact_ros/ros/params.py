"""Declare a parameter dataclass on an rclpy node, with descriptors, ranges and validation.

Every field of the dataclass (see :mod:`hadamard_contact_ros.params.spec`) becomes a ROS parameter whose
descriptor carries the description, unit and range, so ``ros2 param describe`` shows what is accepted.
A bad value at start-up raises :class:`ParameterError` with a one-line message (the runtime prints it and
exits 2). A bad value set at run time is refused with the reason; a good one is held as *pending* and the
node takes it at its next step (:meth:`DeclaredParams.take_pending`), so a step never sees a half-applied
change.
"""

from __future__ import annotations

import dataclasses
import sys
from typing import TYPE_CHECKING, Generic, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import Spec, specs, validate

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

T = TypeVar('T', bound='DataclassInstance')

_TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
          bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
          tuple: ParameterType.PARAMETER_STRING_ARRAY}
_INT_LIMIT = 2**62


def descriptor(s: Spec, name: str) -> ParameterDescriptor:
    unit = f' [{s.unit}]' if s.unit else ''
    d = ParameterDescriptor(name=name, type=_TYPES[s.kind], read_only=s.read_only,
                            description=f'{s.description}{unit}',
                            additional_constraints=f'accepts {s.range_text()}')
    if s.kind is float and (s.low is not None or s.high is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=-sys.float_info.max if s.low is None else float(s.low),
            to_value=sys.float_info.max if s.high is None else float(s.high), step=0.0)]
    elif s.kind is int and (s.low is not None or s.high is not None):
        d.integer_range = [IntegerRange(
            from_value=-_INT_LIMIT if s.low is None else int(s.low),
            to_value=_INT_LIMIT if s.high is None else int(s.high), step=1)]
    return d


class DeclaredParams(Generic[T]):
    """A parameter dataclass bound to a node: ``value`` is what the node uses now."""

    def __init__(self, node: Node, cls: type[T], prefix: str = '') -> None:
        self._node = node
        self._cls = cls
        self._prefix = prefix
        self._specs = {prefix + s.name: s for s in specs(cls)}
        kwargs = {}
        for name, s in self._specs.items():
            default = s.default
            if s.kind is tuple:
                # rclpy cannot infer string[] from an empty list: declare the type instead (value NOT_SET).
                default = list(s.default) if s.default else Parameter.Type.STRING_ARRAY
            try:
                p = node.declare_parameter(name, default, descriptor(s, name))
            except InvalidParameterValueException as e:
                raise ParameterError(f'{name}={_value_of(e)}: out of range, expected {s.range_text()}') from None
            except InvalidParameterTypeException:
                hint = {float: ' (write a float such as 900.0, not 900)',
                        tuple: " (write a list such as \"['/a', '/b']\")"}.get(s.kind, '')
                raise ParameterError(f'{name}: wrong type, expected {s.range_text()}{hint}') from None
            try:
                kwargs[name[len(prefix):]] = s.check(p.value)
            except ParameterError as e:
                raise ParameterError(self._named(name, s, e)) from None
        self.value: T = validate(cls(**kwargs))
        self._pending: T | None = None
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        changes = {}
        for p in params:
            s = self._specs.get(p.name)
            if s is None:
                continue
            if s.read_only:
                return SetParametersResult(successful=False, reason=f'{p.name} is read-only after start')
            try:
                changes[p.name[len(self._prefix):]] = s.check(p.value)
            except ParameterError as e:
                return SetParametersResult(successful=False, reason=self._named(p.name, s, e))
        if not changes:
            return SetParametersResult(successful=True)
        base = self._pending if self._pending is not None else self.value
        try:
            candidate = validate(dataclasses.replace(base, **changes))
        except ParameterError as e:
            return SetParametersResult(successful=False, reason=str(e))
        self._pending = candidate
        self._node.get_logger().info(f'parameters accepted, applied at the next step: {changes}')
        return SetParametersResult(successful=True)

    @staticmethod
    def _named(name: str, s: Spec, e: ParameterError) -> str:
        """The check's message with the parameter's full (prefixed) name."""
        text = str(e)
        return name + text[len(s.name):] if name != s.name and text.startswith(s.name) else text

    def take_pending(self) -> bool:
        """Apply a change accepted since the last call; True if ``value`` changed."""
        if self._pending is None:
            return False
        self.value, self._pending = self._pending, None
        return True


def _value_of(e: InvalidParameterValueException) -> str:
    text = str(e)
    start, end = text.find('('), text.find(') for parameter')
    return text[start + 1:end] if 0 <= start < end else '?'


def refuse_changes(node: Node, prefixes: tuple[str, ...], reason: str) -> None:
    """Refuse, at run time, any change of the parameters whose names start with one of ``prefixes``.

    Call it after the :class:`DeclaredParams` of those names: rclpy calls the callback added last first, so
    the refusal comes before any of them holds the change as pending."""
    def check(params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name.startswith(prefixes):
                return SetParametersResult(successful=False, reason=f'{p.name} cannot change at run time: {reason}')
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(check)
