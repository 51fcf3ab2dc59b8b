"""Free-running across two hosts against the same run on one host, side by side in interleaved rounds.

The two hosts are two network namespaces joined by a veth pair (``test/netns_helpers.py``, as in
``test/graph/test_two_hosts.py``): the master side (``experiments/bilateral.sh --side master``) in one, the
slave side with the recorder in the other, DDS over UDP on that link only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``,
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``), in the layout ``--processes`` gives (every node its own process,
or one process per side), and the one-host run beside it in the same layout (over shared memory). Both free-running at 1 kHz with the recorder,
``--realtime PRIO`` unless ``--realtime 0``. Per run and plant, from each side's ``run.json``: the stale share
(steps without a fresh input), the step period median / p99 / max and the master's loop latency (its state
sent -> the command computed from it applied); medians over the rounds at the end, against the targets of
``bench.free_running``. Needs root (``ip netns add``).

    .venv/bin/python -m bench.two_hosts [--duration 60] [--rounds 3] [--realtime 80]
        [--processes per-node|per-side] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench import wakeup
from bench.common import sigterm_raises
from bench.free_running import TARGETS, free_figures, graph_run, stall_total, stalls

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'test'))  # the two hosts of the tests (test/netns_helpers.py)
import netns_helpers as nh  # noqa: E402

PLANT_OF = {'master': 'master_plant', 'slave': 'slave_plant'}


def two_host_run(duration: float, realtime: int, processes: str) -> dict:
    """One free-running run across two fresh namespaces; ``free_figures`` of the two sides' timings."""
    from hadamard_contact_ros.experiment.domain import DomainLease
    out = Path(tempfile.mkdtemp(prefix='hcr-two-hosts-'))
    args = ['--timing', 'free_running', '--duration', repr(duration), '--allow-faults', '--processes', processes]
    args += ['--realtime', str(realtime)] if realtime else []
    hosts = nh.make_two_hosts()
    probe = wakeup.Probe().start()
    try:
        with DomainLease() as lease:
            # The slave side conducts the start and waits for the master's.
            procs = {side: hosts.start_side(side, lease.domain_id, out, *args, stderr=subprocess.STDOUT)
                     for side in ('slave', 'master')}
            for side, p in procs.items():
                text, _ = p.communicate(timeout=duration * 5 + 300)
                if p.returncode != 0:
                    raise RuntimeError(f'the {side} side exited {p.returncode}:\n{text[-2000:]}')
        plants = {}
        for side, plant in PLANT_OF.items():
            timing = json.loads((out / side / 'run.json').read_text())['loop_timing']
            plants[plant] = timing['plants'][plant] if 'plants' in timing else timing
        return free_figures({'loop_timing': {'plants': plants}, 'load_avg': os.getloadavg()[0],
                             'wakeup': probe.result()})
    finally:
        probe.stop()
        hosts.delete()
        shutil.rmtree(out, ignore_errors=True)


def line(mode: str, f: dict) -> str:
    lat = f['latency_command_ms'] or {}
    return (f"  {mode:9s}: stale {f['stale_percent']:.2f} % (master {f['plants']['master_plant']['stale_percent']:.2f}, "
            f"slave {f['plants']['slave_plant']['stale_percent']:.2f}); period median {f['period_median_ms']:.3f} "
            f"p99 {f['period_p99_ms']:.3f} max {f['period_max_ms']:.2f} ms; master loop latency median "
            f"{lat.get('median', float('nan')):.3f} p99 {lat.get('p99', float('nan')):.3f} max "
            f"{lat.get('max', float('nan')):.2f} ms; {stalls(f)} (load {f['load_avg']:.1f})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='free-running seconds per run')
    ap.add_argument('--rounds', type=int, default=3)
    ap.add_argument('--realtime', type=int, default=80, help='SCHED_FIFO priority of the node processes, 0: normal')
    ap.add_argument('--processes', choices=('per-node', 'per-side'), default='per-node',
                    help='every node its own process, or one process per side (both hosts and the one-host run)')
    ap.add_argument('--json', type=Path, default=None, help='write every figure to this file')
    a = ap.parse_args(argv)
    sigterm_raises()
    modes = {'two hosts': lambda: two_host_run(a.duration, a.realtime, a.processes),
             'one host': lambda: free_figures(graph_run(a.processes, 'free_running', a.duration, [],
                                                        realtime=a.realtime))}
    runs: dict[str, list[dict]] = {m: [] for m in modes}
    t0 = time.monotonic()
    for r in range(a.rounds):
        print(f'round {r + 1}/{a.rounds}', flush=True)
        order = list(modes) if r % 2 == 0 else list(modes)[::-1]
        for mode in order:
            try:
                f = modes[mode]()
            except nh.NetnsRefused as e:
                print(f'two_hosts: {e} (run as root)', file=sys.stderr)
                return 2
            except RuntimeError as e:
                print(f'two_hosts: {mode}: {e}', file=sys.stderr)
                return 1
            runs[mode].append(f)
            print(line(mode, f), flush=True)
    print(f'medians over {a.rounds} rounds ({time.monotonic() - t0:.0f} s), --processes {a.processes}, '
          f'--realtime {a.realtime}:')
    summary = {}
    for mode, fs in runs.items():
        med = {k: statistics.median(f[k] for f in fs) for k in ('stale_percent', 'period_p99_ms', 'period_max_ms')}
        held = all(med[k] <= TARGETS[k] if k != 'stale_percent' else med[k] < TARGETS[k] for k in med)
        med['wakeup_max_ms'] = statistics.median(f['wakeup_max_ms'] for f in fs)
        summary[mode] = med
        print(f"  {mode:9s}: stale {med['stale_percent']:.2f} % (target < {TARGETS['stale_percent']:g}), p99 "
              f"{med['period_p99_ms']:.3f} ms (<= {TARGETS['period_p99_ms']:g}), max {med['period_max_ms']:.2f} ms "
              f"(<= {TARGETS['period_max_ms']:g}): {'held' if held else 'NOT held'}; the machine's own wake-up "
              f"max beside it {med['wakeup_max_ms']:.2f} ms; {stall_total(fs)}")
    if a.json:
        a.json.write_text(json.dumps({'summary': summary, 'runs': runs}, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
