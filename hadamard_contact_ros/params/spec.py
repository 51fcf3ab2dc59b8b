"""Declarative parameters on plain dataclasses.

A parameter set is a frozen dataclass whose fields are made with :func:`param`; the field metadata holds
the unit, the range or the choices and a description. From that one declaration:

* the ROS adapter (:mod:`hadamard_contact_ros.ros.params`) declares each field as a ROS parameter with a
  ``ParameterDescriptor`` carrying the range, and validates values at start-up and on change;
* offline code (``simulate``, tests) builds the same dataclass from a YAML params file;
* :func:`validate` checks ranges and cross-field rules (a ``_check`` method on the dataclass) the same way
  in both places.

Kinds follow the default's type: ``float``, ``int``, ``bool``, ``str`` and ``tuple`` (a list of strings,
a ROS ``string[]`` parameter; the default is a tuple because dataclass defaults must be immutable, and
values given as lists are stored as tuples).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from hadamard_contact_ros.params.errors import ParameterError

T = TypeVar('T')


@dataclass(frozen=True)
class Spec:
    """What a parameter accepts. ``low``/``high`` are inclusive; ``choices`` applies to strings."""

    name: str
    default: Any
    kind: type
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False

    def range_text(self) -> str:
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        if self.kind is bool:
            return 'true or false'
        if self.kind is tuple:
            return "a list of strings, e.g. ['/a', '/b']"
        lo = '-inf' if self.low is None else f'{self.low:g}'
        hi = 'inf' if self.high is None else f'{self.high:g}'
        unit = f' {self.unit}' if self.unit else ''
        return f'{self.kind.__name__} in [{lo}, {hi}]{unit}'

    def check(self, value: Any) -> Any:
        """Coerce ``value`` to this parameter's type and check it; raise :class:`ParameterError`."""
        v = value
        if self.kind is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f'{self.name}={value!r}: expected {self.range_text()}')
            v = float(v)
            if not math.isfinite(v):
                raise ParameterError(f'{self.name}={value!r}: not finite; expected {self.range_text()}')
        elif self.kind is int:
            if isinstance(v, bool) or not isinstance(v, int):
                raise ParameterError(f'{self.name}={value!r}: expected {self.range_text()}')
        elif self.kind is bool:
            if not isinstance(v, bool):
                raise ParameterError(f'{self.name}={value!r}: expected true or false')
        elif self.kind is tuple:
            if v is None:  # a ROS string[] parameter set to [] arrives as NOT_SET
                return ()
            if isinstance(v, str) or not isinstance(v, (list, tuple)) or not all(isinstance(x, str) for x in v):
                raise ParameterError(f'{self.name}={value!r}: expected {self.range_text()}')
            return tuple(v)
        elif self.kind is str:
            if not isinstance(v, str):
                raise ParameterError(f'{self.name}={value!r}: expected a string, {self.range_text()}')
            if self.choices is not None and v not in self.choices:
                raise ParameterError(f'{self.name}={value!r}: expected {self.range_text()}')
            return v
        if (self.low is not None and v < self.low) or (self.high is not None and v > self.high):
            raise ParameterError(f'{self.name}={value!r}: out of range, expected {self.range_text()}')
        return v


def param(default: Any, description: str, *, unit: str = '', low: float | None = None,
          high: float | None = None, choices: tuple[str, ...] | None = None,
          read_only: bool = False) -> Any:
    """A dataclass field that is also a declared parameter."""
    return dataclasses.field(default=default, metadata={
        'hcr_spec': dict(description=description, unit=unit, low=low, high=high, choices=choices,
                         read_only=read_only)})


def specs(cls: type) -> list[Spec]:
    """The :class:`Spec` of every parameter field of dataclass ``cls``, in declaration order."""
    out = []
    for f in dataclasses.fields(cls):
        meta = f.metadata.get('hcr_spec')
        if meta is None:
            continue
        default = f.default
        out.append(Spec(name=f.name, default=default, kind=type(default), **meta))
    return out


def validate(obj: T) -> T:
    """Check every field of ``obj`` against its spec and the dataclass's own ``_check()`` rules."""
    for s in specs(type(obj)):
        s.check(getattr(obj, s.name))
    check = getattr(obj, '_check', None)
    if check is not None:
        check()
    return obj


def from_mapping(cls: type[T], values: Mapping[str, Any] | None = None, *, strict: bool = True,
                 prefix: str = '') -> T:
    """Build and validate ``cls`` from ``values`` (unset fields keep their defaults).

    With ``strict``, a key that is not a field of ``cls`` is an error (a typo in a params file must not
    pass silently). ``prefix`` selects keys ``prefix + name`` and ignores others.
    """
    values = dict(values or {})
    known = {s.name: s for s in specs(cls)}
    kwargs = {}
    for key, v in values.items():
        if prefix:
            if not key.startswith(prefix):
                continue
            key = key[len(prefix):]
        if key not in known:
            if strict:
                raise ParameterError(f'{prefix}{key}: unknown parameter; known: {", ".join(sorted(known))}')
            continue
        kwargs[key] = known[key].check(v)
    return validate(cls(**kwargs))


def to_mapping(obj: Any, prefix: str = '') -> dict[str, Any]:
    """The parameter fields of ``obj`` as a flat ``{prefix+name: value}`` dict."""
    return {prefix + s.name: getattr(obj, s.name) for s in specs(type(obj))}


def describe(cls: type) -> str:
    """A Markdown table of the parameters of ``cls`` (for the README and ``--help``)."""
    rows = ['| parameter | default | accepts | description |', '|---|---|---|---|']
    for s in specs(cls):
        cells = (f'`{s.name}`', f'`{s.default!r}`', s.range_text(), s.description)
        rows.append('| ' + ' | '.join(c.replace('|', '\\|') for c in cells) + ' |')
    return '\n'.join(rows)


def help_text(groups: Sequence[tuple[str, type]]) -> str:
    """The parameters of ``groups`` (``(prefix, dataclass)``, as a node declares them) as plain text for a
    node's ``--help``: one entry per parameter with its default, what it accepts and its description."""
    lines = ['parameters (--ros-args -p NAME:=VALUE, or a --params-file section):']
    for prefix, cls in groups:
        for s in specs(cls):
            ro = ', read-only' if s.read_only else ''
            lines.append(f'  {prefix}{s.name} (default {s.default!r}{ro}): {s.range_text()}')
            lines.append(f'      {s.description}')
    return '\n'.join(lines)
