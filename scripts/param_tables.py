"""Print the Markdown tables of every node's parameters (for README.md), from the declarations themselves.

    .venv/bin/python scripts/param_tables.py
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

if __name__ == '__main__':
    for title, cls in SECTIONS:
        print(f'#### {title}\n')
        print(describe(cls))
        print()
