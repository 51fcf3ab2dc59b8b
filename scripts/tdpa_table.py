#!/usr/bin/env python3
"""The modal_tdpa table of docs/tdpa.md: per one-way delay and wall stiffness, on the default experiment.

Usage: scripts/tdpa_table.py [--delays-ms 0,10,...] [--stiffness 100,4000,40000] [--jitter-ms J] [--loss P]
                             [--seed S] [--controller modal_tdpa] [--set NAME=VALUE ...]

Prints a Markdown table (hadamard_contact_ros.bilateral.tdpa_study.Cell per row) and a one-line summary.
"""

from __future__ import annotations

import argparse
import sys

from hadamard_contact_ros.bilateral.config import load_config, parse_overrides
from hadamard_contact_ros.bilateral.tdpa_study import cell_config, measure
from hadamard_contact_ros.params.errors import ParameterError


def _mm(x: float | None) -> str:
    return '-' if x is None else f'{x * 1e3:.1f}'


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description='the modal_tdpa table of docs/tdpa.md')
    ap.add_argument('--delays-ms', default='0,10,30,50,100,200,300')
    ap.add_argument('--stiffness', default='100,4000,40000')
    ap.add_argument('--jitter-ms', type=float, default=0.0)
    ap.add_argument('--loss', type=float, default=0.0)
    ap.add_argument('--seed', type=int, default=0, help='channel_seed of the jitter and loss draws')
    ap.add_argument('--controller', default='modal_tdpa')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='a bilateral_controller parameter, e.g. tdpa_harvest_damping=0')
    a = ap.parse_args(argv)
    try:
        base = load_config(overrides=parse_overrides([f'bilateral_controller.{s}' for s in a.set]))
    except ParameterError as e:
        print(f'FAILED: {e}', file=sys.stderr)
        return 2
    print('| delay [ms] | Ke [N/m] | stable | min E [mJ] | PC dissipated [mJ] | min observer [uJ] | contact in hold '
          '| hold force [N] (undelayed modal) | drift in hold [mm] | free-motion error max [mm] '
          '| operator force free max [N] | speed end of long hold [mm/s] |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|')
    worst_e, worst_contact, worst_ratio = float('inf'), 1.0, float('inf')
    for ke in (float(s) for s in a.stiffness.split(',')):
        ref = measure(cell_config(base, 'modal', 0.0, ke)).hold_force
        for d in (float(s) for s in a.delays_ms.split(',')):
            c = measure(cell_config(base, a.controller, d / 1e3, ke, a.jitter_ms / 1e3, a.loss, a.seed))
            worst_e, worst_contact = min(worst_e, c.min_energy), min(worst_contact, c.contact_share)
            worst_ratio = min(worst_ratio, c.hold_force / ref)
            print(f'| {d:g} | {ke:g} | {"yes" if c.stable else "NO"} | {c.min_energy * 1e3:.2f} | '
                  f'{c.pc_dissipated * 1e3:.1f} | {c.min_observer * 1e6:.2f} | {c.contact_share:.0%} | '
                  f'{c.hold_force:.2f} ({ref:.2f}) | {_mm(c.hold_drift)} | {_mm(c.free_error_max)} | '
                  f'{"-" if c.operator_force_free_max is None else f"{c.operator_force_free_max:.2f}"} | '
                  f'{c.hold_speed * 1e3:.2f} |', flush=True)
    print(f'summary: {a.controller} {" ".join(a.set)}, jitter {a.jitter_ms:g} ms, loss {a.loss:g}, seed {a.seed}: '
          f'min E {worst_e * 1e3:.2f} mJ, '
          f'least contact in hold {worst_contact:.0%}, least hold force / undelayed {worst_ratio:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
