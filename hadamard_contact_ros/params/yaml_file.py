"""Read ROS 2 params files (``--params-file``) without ROS, for offline runs that must match the graph.

The format is ``{node_name: {ros__parameters: {...}}}``; nested mappings flatten to dotted names, and a
``/**`` section applies to every node, as in rcl's parser. Node names may carry a leading ``/``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.params.errors import ParameterError

TOOL_NODES = ('bag_recorder', 'bag_player')
"""Nodes that may have a section in an experiment's params file besides the experiment's own."""


def _flatten(d: dict[str, Any], prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def load_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """All node sections of a params file as ``{node_name: {param: value}}`` (names without ``/``)."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f'params file {path} does not exist') from None
    except yaml.YAMLError as e:
        raise ParameterError(f'params file {path} is not valid YAML: {e}') from None
    if not isinstance(doc, dict):
        raise ParameterError(f'params file {path}: expected a mapping of node names at the top')
    out: dict[str, dict[str, Any]] = {}
    for node, section in doc.items():
        if not isinstance(section, dict) or 'ros__parameters' not in section:
            raise ParameterError(f'params file {path}: section {node!r} has no ros__parameters')
        out[str(node).lstrip('/')] = _flatten(section['ros__parameters'] or {})
    return out


def node_params(path: str | Path, node_name: str) -> dict[str, Any]:
    """Parameters that node ``node_name`` gets from ``path``: the ``/**`` section, then its own."""
    sections = load_params_file(path)
    merged = dict(sections.get('**', {}))
    merged.update(sections.get(node_name.lstrip('/'), {}))
    return merged


def node_section(sections: dict[str, dict[str, Any]], node: str, known: set[str]
                 ) -> tuple[dict[str, Any], list[str]]:
    """What node ``node`` gets from parsed params-file ``sections``, as rcl gives it: the ``/**`` values of
    the names it declares (``known``), then its own section over them; ``use_sim_time`` (rclpy's) left out.

    Returns the values and, sorted, the names in its own section that it does not declare (a typo in a
    params file must not pass silently; the caller says what the node accepts).
    """
    merged = {k: v for k, v in sections.get('**', {}).items() if k in known}
    merged.update(sections.get(node, {}))
    merged.pop('use_sim_time', None)
    return merged, sorted(set(merged) - known)


def check_node_names(sections: dict[str, dict[str, Any]], nodes: set[str] | list[str], what: str) -> None:
    """Refuse a section named for no node of the experiment (``master_plnt:``): rcl would hand it to no
    node, so the node meant would silently keep its defaults. Allowed: ``nodes``, ``/**`` and the bag
    tools (:data:`TOOL_NODES`)."""
    stray = sorted(set(sections) - set(nodes) - {'**'} - set(TOOL_NODES))
    if stray:
        raise ParameterError(f'{what}: section(s) {", ".join(stray)} name no node of this experiment; the '
                             f'sections are {", ".join(nodes)}, /** (every node) and {", ".join(TOOL_NODES)}')
