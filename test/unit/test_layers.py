"""Imports go only downward through the layers of docs/design.md ("Layers"), so the layering has no cycle:
core (``core``, ``lockstep``, ``params``, ``files``) <- systems (``bilateral``, ``foot``) <- ``ros`` <- nodes
(``nodes``, ``sim_nodes``, ``bag``) <- ``experiment`` <- ``cli``. Function-local imports count too."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PKG = 'hadamard_contact_ros'
LAYERS = {'core': 0, 'lockstep': 0, 'params': 0, 'files': 0, 'bilateral': 1, 'foot': 1, 'ros': 2,
          'nodes': 3, 'sim_nodes': 3, 'bag': 3, 'experiment': 4, 'cli': 5}
ALLOWED = {
    # A run as bag messages and back: the systems' bag_io modules write and read with the bag package and
    # decode with the ROS message layer (docs/design.md, "Layers").
    (f'{PKG}.bilateral.bag_io', 'bag'), (f'{PKG}.bilateral.bag_io', 'ros'),
    (f'{PKG}.foot.bag_io', 'bag'), (f'{PKG}.foot.bag_io', 'ros'),
}


def _part(module: str) -> str | None:
    """The layer name of a module of this repository (``hadamard_contact_ros.X...``)."""
    parts = module.split('.')
    if parts[0] == PKG and len(parts) > 1:
        return parts[1]
    return None


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted((REPO / PKG).rglob('*.py')):
        rel = path.relative_to(REPO).with_suffix('')
        name = '.'.join(rel.parts[:-1] if rel.name == '__init__' else rel.parts)
        out[name] = path
    return out


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found |= {f'{node.module}.{a.name}' for a in node.names}
    return found


def test_every_package_has_a_layer():
    parts = {_part(m) for m in _modules()} - {None, PKG}
    assert parts <= set(LAYERS), f'modules outside any layer: {sorted(parts - set(LAYERS))}; add them to LAYERS'


def test_imports_go_only_downward():
    upward = []
    for module, path in _modules().items():
        own = _part(module)
        if own not in LAYERS:
            continue
        for target in _imports(path):
            theirs = _part(target)
            if theirs in LAYERS and LAYERS[theirs] > LAYERS[own] and (module, theirs) not in ALLOWED:
                upward.append(f'{module} imports {target}')
    assert not upward, 'imports against the layering:\n' + '\n'.join(sorted(set(upward)))
