"""Print docs/parameters.md: the Markdown tables of every node's parameters, from the declarations.

    .venv/bin/python scripts/param_tables.py > docs/parameters.md

``test/unit/test_docs.py`` checks that the file is current.
"""

from hadamard_contact_ros.bilateral.params import ControllerParams, OperatorParams, PlantParams, WallParams
from hadamard_contact_ros.lockstep.params import LoopParams, ResponderParams
from hadamard_contact_ros.params.spec import describe

SECTIONS = [
    ('`master_plant`, `slave_plant`: model', PlantParams),
    ('`master_plant`, `slave_plant`: timing', LoopParams),
    ('`bilateral_controller`', ControllerParams),
    ('`operator`', OperatorParams),
    ('`environment`', WallParams),
    ('`bilateral_controller`, `operator`, `environment`: timing', ResponderParams),
]

HEADER = """# Parameters of every node

Generated from the declarations (`.venv/bin/python scripts/param_tables.py > docs/parameters.md`); each is a
ROS parameter with this range in its descriptor, validated at start-up and on change. Defaults are set per
node in `config/bilateral.yaml`.
"""


def render() -> str:
    parts = [HEADER]
    for title, cls in SECTIONS:
        parts.append(f'#### {title}\n\n{describe(cls)}\n')
    return '\n'.join(parts)


if __name__ == '__main__':
    print(render(), end='')
