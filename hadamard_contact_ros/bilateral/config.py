"""The whole bilateral experiment's parameters, read from a params file the way the nodes read it.

Node names in the file (and in the graph): ``master_plant``, ``slave_plant``, ``bilateral_controller``,
``operator``, ``environment``. Values of the ``/**`` section apply to every node that declares them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hadamard_contact_ros.bilateral.params import ControllerParams, OperatorParams, PlantParams, WallParams
from hadamard_contact_ros.lockstep.params import LoopParams, ResponderParams
from hadamard_contact_ros.params.errors import ParameterError
from hadamard_contact_ros.params.spec import from_mapping, specs, to_mapping
from hadamard_contact_ros.params.yaml_file import check_node_names, load_params_file, node_section

NODES: dict[str, type] = {
    'master_plant': PlantParams,
    'slave_plant': PlantParams,
    'bilateral_controller': ControllerParams,
    'operator': OperatorParams,
    'environment': WallParams,
}

NODE_LEVEL: dict[str, type] = {
    'master_plant': LoopParams,
    'slave_plant': LoopParams,
    'bilateral_controller': ResponderParams,
    'operator': ResponderParams,
    'environment': ResponderParams,
}
"""Timing parameters each node declares besides its model's (not used offline, but checked)."""

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'bilateral.yaml'


@dataclass(frozen=True)
class BilateralConfig:
    master: PlantParams
    slave: PlantParams
    controller: ControllerParams
    operator: OperatorParams
    wall: WallParams

    def by_node(self) -> dict[str, Any]:
        return {'master_plant': self.master, 'slave_plant': self.slave, 'bilateral_controller': self.controller,
                'operator': self.operator, 'environment': self.wall}

    @property
    def steps(self) -> int:
        return self.master.steps


def _node_values(sections: dict[str, dict[str, Any]], node: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The values of ``node``'s model parameters and of its timing parameters; unknown names are errors."""
    model = {s.name for s in specs(NODES[node])}
    timing = {s.name for s in specs(NODE_LEVEL[node])}
    merged, unknown = node_section(sections, node, model | timing)
    if unknown:
        raise ParameterError(f'{node}: unknown parameter(s) {", ".join(unknown)}; known: '
                             f'{", ".join(sorted(model | timing))}')
    return ({k: v for k, v in merged.items() if k in model}, {k: v for k, v in merged.items() if k in timing})


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """``node.param=value`` strings (YAML scalars) to ``{node: {param: value}}``."""
    import yaml
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, raw = item.partition('=')
        node, dot, name = key.partition('.')
        if not sep or not dot or node not in NODES and node != '**':
            raise ParameterError(f'--set {item!r}: expected NODE.PARAM=VALUE with NODE one of '
                                 f'{", ".join(NODES)} or **')
        out.setdefault(node, {})[name] = yaml.safe_load(raw)
    return out


def load_config(path: str | Path | None = None, overrides: dict[str, dict[str, Any]] | None = None
                ) -> BilateralConfig:
    """Parameters of every node from ``path`` (default ``config/bilateral.yaml``) plus ``overrides``."""
    sections = load_params_file(path or DEFAULT_CONFIG)
    check_node_names(sections, list(NODES), f'params file {path or DEFAULT_CONFIG}')
    for node, vals in (overrides or {}).items():
        sections.setdefault(node, {}).update(vals)
    built: dict[str, Any] = {}
    for node, cls in NODES.items():
        model, timing = _node_values(sections, node)
        built[node] = from_mapping(cls, model)
        from_mapping(NODE_LEVEL[node], timing)
    cfg = BilateralConfig(built['master_plant'], built['slave_plant'], built['bilateral_controller'],
                          built['operator'], built['environment'])
    check_consistent(cfg)
    return cfg


def check_consistent(cfg: BilateralConfig) -> None:
    """The nodes must share one time grid: same ``ts`` everywhere, same ``duration`` on both plants."""
    ts = {name: p.ts for name, p in cfg.by_node().items()}
    if len(set(ts.values())) != 1:
        raise ParameterError(f'ts differs between nodes: {ts}; set it once in the /** section')
    if cfg.master.duration != cfg.slave.duration:
        raise ParameterError(f'duration differs: master {cfg.master.duration}, slave {cfg.slave.duration}')


def with_values(cfg: BilateralConfig, node: str, **values: Any) -> BilateralConfig:
    """A copy with some parameters of one node changed (validated)."""
    current = cfg.by_node()[node]
    merged = to_mapping(current) | values
    new = from_mapping(type(current), merged)
    field = {'master_plant': 'master', 'slave_plant': 'slave', 'bilateral_controller': 'controller',
             'operator': 'operator', 'environment': 'wall'}[node]
    return replace(cfg, **{field: new})
