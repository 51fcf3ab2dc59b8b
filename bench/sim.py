"""Offline simulation speed: ``simulate`` for one scenario and ``simulate_batch`` for a parameter sweep.

    python -m bench.sim [--scenarios 1000] [--repeat 5]

One scenario: the default experiment (``config/bilateral.yaml``, 3 s at Ts = 1 ms), steps per second and
the real-time factor, best of ``--repeat``. Batch: a sweep of ``kp`` x wall stiffness over ``--scenarios``
parameter sets, in scenario-steps per second; scenario 0 is checked against ``simulate``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time


def _best(f, repeat: int) -> tuple[float, object]:
    best, out = float('inf'), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def sweep(n: int):
    import numpy as np

    from hadamard_contact_ros.bilateral.config import load_config, with_values
    base = load_config()
    side = int(np.ceil(np.sqrt(n)))
    kps = np.linspace(400.0, 1600.0, side)
    kes = np.geomspace(1000.0, 40000.0, side)
    cfgs = []
    for kp in kps:
        for ke in kes:
            if len(cfgs) == n:
                break
            cfgs.append(with_values(with_values(base, 'bilateral_controller', kp=float(kp)), 'environment',
                                    stiffness=float(ke)))
    return base, cfgs


def run(scenarios: int = 1000, repeat: int = 5) -> dict:
    import numpy as np

    from hadamard_contact_ros.bilateral.simulate import simulate, simulate_batch
    base, cfgs = sweep(scenarios)
    steps = base.steps
    ts = base.master.ts
    simulate(base)  # warm up (imports, scipy's first expm)
    t1, _ = _best(lambda: simulate(base), repeat)
    tb, batch = _best(lambda: simulate_batch(cfgs), max(1, repeat // 2))
    ref = simulate(cfgs[-1])
    err = max(float(np.max(np.abs(batch.run(len(cfgs) - 1).arrays()[k] - v))) for k, v in ref.arrays().items())
    del batch
    few = ('x_m', 'x_s', 'f_h', 'f_e')
    tf, _ = _best(lambda: simulate_batch(cfgs, record=few), max(1, repeat // 2))
    return {'batch_recorded_4_signals_s': tf, 'batch_recorded_4_signals_scenario_steps_per_s': len(cfgs) * steps / tf,
            'steps': steps, 'simulate_s': t1, 'simulate_steps_per_s': steps / t1,
            'simulate_real_time_factor': steps * ts / t1, 'batch_scenarios': len(cfgs), 'batch_s': tb,
            'batch_scenario_steps_per_s': len(cfgs) * steps / tb, 'batch_max_abs_diff_vs_simulate': err}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenarios', type=int, default=1000)
    ap.add_argument('--repeat', type=int, default=5)
    a = ap.parse_args(argv)
    r = run(a.scenarios, a.repeat)
    print(f"simulate: {r['simulate_steps_per_s']:.0f} steps/s = {r['simulate_real_time_factor']:.0f} x real time "
          f"(target >= 100); simulate_batch: {r['batch_scenario_steps_per_s']:.3g} scenario-steps/s for "
          f"{r['batch_scenarios']} scenarios (target >= 1e6; "
          f"{r['batch_recorded_4_signals_scenario_steps_per_s']:.3g} recording 4 of 22 signals), max |batch - simulate| = "
          f"{r['batch_max_abs_diff_vs_simulate']:.1e}")
    print(json.dumps(r))


if __name__ == '__main__':
    sys.exit(main())
