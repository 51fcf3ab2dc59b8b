"""Plain CLI options of the bag nodes, turned into parameter overrides.

A node's options before ``--ros-args`` are parsed by the runtime (``extra``); :func:`overrides` makes each
option that was given into a ``Parameter`` passed to the node's constructor, where it takes precedence
over ``--ros-args -p`` and params files. So the parameter always shows the value in use
(``ros2 param get``), whichever way it was set.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable

from rclpy.parameter import Parameter


def overrides(opts: argparse.Namespace | None, names: Iterable[str]) -> list[Parameter]:
    out: list[Parameter] = []
    for name in names:
        v = getattr(opts, name, None) if opts is not None else None
        if v is None:
            continue
        if isinstance(v, list):
            out.append(Parameter(name, Parameter.Type.STRING_ARRAY, [str(x) for x in v]))
        else:
            out.append(Parameter(name, value=v))
    return out
