"""The paddle-foot experiment's parameters, read from a params file the way the nodes read it.

Node names in the file (and in the graph): ``paddle_foot_plant`` declares the groups ``plant.``,
``ground.``, ``terrain.``, ``walking.`` (and the plant timing of :class:`LoopParams`); ``icem_controller``
declares ``controller.`` and ``walking.`` (and :class:`ResponderParams`). Values of the ``/**`` section
apply to every node that declares them (``walking.*`` is set there once, so plant and controller plan the
same walk). The section ``analysis`` (no node has that name; nodes ignore it) holds the ``metrics.*``
thresholds of the analysis. Unknown names are errors, also in ``/**``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from hadamard_contact_ros.foot import topics as T
from hadamard_contact_ros.foot.params import (
    FootMetricsParams,
    FootPlantParams,
    FootSimConfig,
    GroundParams,
    IcemControllerParams,
    TerrainParams,
    WalkingParams,
)
from hadamard_contact_ros.lockstep.params import LoopParams, ResponderParams
from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import from_mapping, specs, to_mapping
from hadamard_contact_ros.params.yaml_file import check_node_names, load_params_file, node_section

PLANT = 'paddle_foot_plant'
CONTROLLER = 'icem_controller'
ANALYSIS = 'analysis'

NODE_GROUPS: dict[str, tuple[str, ...]] = {
    PLANT: ('plant', 'ground', 'terrain', 'walking'),
    CONTROLLER: ('controller', 'walking'),
    ANALYSIS: ('metrics',),
}
NODE_LEVEL: dict[str, type | None] = {PLANT: LoopParams, CONTROLLER: ResponderParams, ANALYSIS: None}
"""Timing parameters each node declares besides its model's (not used offline, but checked)."""

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'paddle_foot.yaml'

GROUP_TYPES: dict[str, type] = {
    'plant': FootPlantParams, 'ground': GroundParams, 'terrain': TerrainParams, 'walking': WalkingParams,
    'controller': IcemControllerParams, 'metrics': FootMetricsParams}


def _known(node: str) -> tuple[set[str], set[str]]:
    model = {f'{g}.{s.name}' for g in NODE_GROUPS[node] for s in specs(GROUP_TYPES[g])}
    level = NODE_LEVEL[node]
    timing = {s.name for s in specs(level)} if level is not None else set()
    return model, timing


def node_values(sections: dict[str, dict[str, Any]], node: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The values of ``node``'s model parameters and of its timing parameters; unknown names are errors."""
    model, timing = _known(node)
    merged, unknown = node_section(sections, node, model | timing)
    if unknown:
        raise ParameterError(f'{node}: unknown parameter(s) {", ".join(unknown)}; its groups: '
                             f'{", ".join(g + "." for g in NODE_GROUPS[node])}'
                             + (f' and {", ".join(sorted(timing))}' if timing else ''))
    return ({k: v for k, v in merged.items() if k in model}, {k: v for k, v in merged.items() if k in timing})


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """``[NODE.]GROUP.NAME=VALUE`` strings (YAML scalars) to ``{section: {GROUP.NAME: value}}``.

    Without a node (``controller.kp=3000``) the value goes to the section of every node that declares the
    group (``walking.*`` to both nodes, ``metrics.*`` to the analysis), so it wins over the params file's
    node sections as well as its ``/**``. Timing parameters need their node
    (``paddle_foot_plant.real_time_factor=1.0``)."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, raw = item.partition('=')
        key = key.strip()
        head, dot, rest = key.partition('.')
        if not sep or not dot:
            raise ParameterError(f'--set {item!r}: expected [NODE.]GROUP.NAME=VALUE, e.g. controller.kp=3000')
        value = yaml.safe_load(raw)
        if head in NODE_GROUPS or head == '**':
            out.setdefault(head, {})[rest] = value
            continue
        nodes = [n for n, groups in NODE_GROUPS.items() if head in groups]
        if not nodes:
            raise ParameterError(f'--set {item!r}: unknown group {head!r}; use one of '
                                 f'{", ".join(g for g in GROUP_TYPES)}, or NODE.NAME with NODE one of '
                                 f'{", ".join(NODE_GROUPS)}')
        for n in nodes:
            out.setdefault(n, {})[key] = value
    return out


def load_sections(path: str | Path | None = None, overrides: dict[str, dict[str, Any]] | None = None
                  ) -> dict[str, dict[str, Any]]:
    sections = load_params_file(path or DEFAULT_CONFIG)
    check_node_names(sections, [*NODE_GROUPS, ANALYSIS], f'params file {path or DEFAULT_CONFIG}')
    for node, vals in (overrides or {}).items():
        sections.setdefault(node, {}).update(vals)
    return sections


def config_of(sections: dict[str, dict[str, Any]]) -> FootSimConfig:
    """The :class:`FootSimConfig` the nodes of ``sections`` would run (checked like the nodes check it)."""
    everyone: set[str] = set()
    values: dict[str, Any] = {}
    per_node = {}
    for node in NODE_GROUPS:
        model, timing = node_values(sections, node)
        known_model, known_timing = _known(node)
        everyone |= known_model | known_timing
        level = NODE_LEVEL[node]
        if level is not None:
            from_mapping(level, timing)
        per_node[node] = model
        values.update(model)
    stray = sorted(set(sections.get('**', {})) - everyone - {'use_sim_time'})
    if stray:
        raise ParameterError(f'/**: unknown parameter(s) {", ".join(stray)} (declared by no node)')
    walk_p = {k: v for k, v in per_node[PLANT].items() if k.startswith('walking.')}
    walk_c = {k: v for k, v in per_node[CONTROLLER].items() if k.startswith('walking.')}
    cfg_p, cfg_c = FootSimConfig.from_mapping(walk_p).walking, FootSimConfig.from_mapping(walk_c).walking
    if cfg_p != cfg_c:
        diff = [k for k in to_mapping(cfg_p) if to_mapping(cfg_p)[k] != to_mapping(cfg_c)[k]]
        raise ParameterError(f'walking.{diff[0]} differs between {PLANT} and {CONTROLLER}: both plan the same '
                             f'walk; set walking.* once in the /** section')
    return FootSimConfig.from_mapping(values)


def load_config(path: str | Path | None = None, overrides: dict[str, dict[str, Any]] | None = None
                ) -> FootSimConfig:
    """Parameters of every node from ``path`` (default ``config/paddle_foot.yaml``) plus ``overrides``."""
    return config_of(load_sections(path, overrides))


def nested(flat: dict[str, Any]) -> dict[str, Any]:
    """``{'plant.foot_mass': 1.5}`` -> ``{'plant': {'foot_mass': 1.5}}`` (the params-file layout)."""
    out: dict[str, Any] = {}
    for key, v in flat.items():
        *heads, last = key.split('.')
        d = out
        for h in heads:
            d = d.setdefault(h, {})
        d[last] = v
    return out


def params_document(sections: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Sections (flat names) as a params file: ``{node: {'ros__parameters': nested values}}``."""
    return {name: {'ros__parameters': nested(vals)} for name, vals in sections.items()}


def _typed(name: str, value: Any) -> Any:
    """A value as its parameter declares it (a YAML ``3000`` for a float parameter becomes ``3000.0``, which
    rclpy needs; the offline code accepts both)."""
    group, dot, field = name.partition('.')
    cls = GROUP_TYPES.get(group) if dot else None
    pool = specs(cls) if cls is not None else specs(LoopParams) + specs(ResponderParams)
    key = field if cls is not None else name
    for s in pool:
        if s.name == key:
            return s.check(value)
    return value


def effective_sections(config: Path, sets: list[str]) -> dict[str, dict[str, Any]]:
    """The run's params file (flat names per section): ``config`` with the overrides and the graph's own
    settings merged in, every value typed as declared. Checked like the nodes check it."""
    sections = load_sections(config, parse_overrides(sets))
    config_of(sections)  # a bad value fails here, before any process starts
    sections.setdefault(PLANT, {})
    sections.setdefault(CONTROLLER, {})
    sections[PLANT]['use_sim_time'] = False
    sections[PLANT].setdefault('min_subscribers', 2)  # the controller and the recorder
    sections[CONTROLLER]['use_sim_time'] = False  # it never reads the ROS clock (answers carry their step)
    typed = {sec: {k: _typed(k, v) for k, v in vals.items()} for sec, vals in sections.items()}
    for sec in (PLANT, CONTROLLER):  # every loop input's one publisher: a foreign one fails the run
        typed[sec].setdefault('expected_publishers', [f'{T.COMMAND}={CONTROLLER}'] + [
            f'{t}={PLANT}' for t in (T.JOINT_STATES, T.CORNER_GAPS, T.CORNER_FORCES)])
    return typed


def flat_parameters(cfg: FootSimConfig) -> dict[str, Any]:
    """Every parameter of a configuration, ``group.name -> value`` (for metrics.json)."""
    out: dict[str, Any] = {}
    for name in ('plant', 'ground', 'terrain', 'walking', 'controller', 'metrics'):
        out.update(to_mapping(getattr(cfg, name), prefix=name + '.'))
    return out
