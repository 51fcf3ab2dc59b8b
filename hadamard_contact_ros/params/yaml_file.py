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


class _UniqueKeyLoader(yaml.SafeLoader):  # type: ignore[misc]  # yaml is untyped here: SafeLoader is Any
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (YAML would keep the last one
    silently, so a value meant to be changed may not be the one used)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'key {key!r} given twice (lines {seen[key]} and {line})', key_node.start_mark)
            seen[key] = line
        mapping: dict[Any, Any] = super().construct_mapping(node, deep)
        return mapping


def parse_yaml(text: str, what: str) -> Any:
    """``text`` parsed as YAML with every key unique; :class:`ParameterError` with one line otherwise."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as e:
        where = f' at line {e.problem_mark.line + 1}, column {e.problem_mark.column + 1}' if e.problem_mark else ''
        why = ' '.join(str(x) for x in (e.context, e.problem) if x)
        raise ParameterError(f'{what} is not valid YAML{where}: {" ".join(why.split())}') from None
    except yaml.YAMLError as e:
        raise ParameterError(f'{what} is not valid YAML: {" ".join(str(e).split())}') from None


def load_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """All node sections of a params file as ``{node_name: {param: value}}`` (names without ``/``)."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise ParameterError(f'params file {path} does not exist') from None
    except IsADirectoryError:
        raise ParameterError(f'params file {path} is a directory') from None
    except UnicodeDecodeError as e:
        raise ParameterError(f'params file {path} is not UTF-8 text (byte {e.start}: {e.reason})') from None
    except OSError as e:
        raise ParameterError(f'params file {path} cannot be read: {e.strerror}') from None
    doc = parse_yaml(text, f'params file {path}')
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
