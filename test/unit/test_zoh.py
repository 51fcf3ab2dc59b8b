"""The closed-form zero-order-hold transition of core/plant.py equals the matrix exponential."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hadamard_contact_ros.core.plant import zoh_transition

expm = pytest.importorskip('scipy.linalg').expm


def by_expm(mass, damping, ts):
    m = np.zeros((3, 3))
    m[0, 1] = ts
    m[1, 1] = -damping / mass * ts
    m[1, 2] = ts / mass
    e = expm(m)
    return e[0, 0], e[0, 1], e[1, 0], e[1, 1], e[0, 2], e[1, 2]


@settings(deadline=None, max_examples=300)
@given(mass=st.floats(1e-4, 1e4), damping=st.one_of(st.just(0.0), st.floats(1e-9, 1e5)),
       ts=st.floats(1e-5, 0.1))
def test_closed_form_equals_expm(mass, damping, ts):
    got, ref = zoh_transition(mass, damping, ts), by_expm(mass, damping, ts)
    # relative to the size of each entry (Gamma can be tiny), plus rounding of expm itself
    for g, r in zip(got, ref):
        assert abs(g - r) <= 1e-12 * abs(r) + 1e-300


def test_the_plant_process_does_not_import_scipy():
    import subprocess
    import sys
    code = 'import sys, hadamard_contact_ros.sim_nodes.plant_node; print("scipy" in sys.modules)'
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == 'False'
