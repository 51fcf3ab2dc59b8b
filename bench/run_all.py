"""Every benchmark, one after another (never in parallel), and a JSON summary.

    python -m bench.run_all [--out bench/results/summary.json] [--quick]

1. floor: cross-process ping-pong of sensor_msgs/JointState over qos.LOOP, both executors (and raw CDR);
2. lockstep graph, every node its own process (with the recorder, as the experiment script runs it, and
   without): steps/s, real-time factor at Ts = 1 ms, ratio to the floor's round trips/s;
3. the same graph all in one process;
4. free-running at 1 kHz for 60 s: step period median/p99/max, late steps and inputs, CPU and RSS per node;
5. simulate (one scenario) and simulate_batch (1000 scenarios);
6. the recorder: lossless messages/s to mcap and sqlite3, RSS over a soak run.

``--quick`` shortens every run (a smoke test of the benchmarks, not figures to quote). Each benchmark
prints its figures and the ratio it is judged by; the summary adds the machine (nproc, CPU model, Python,
load average) and the targets with pass/fail.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

from bench.common import REPO, sigterm_raises


def machine() -> dict:
    model = ''
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    t = time.perf_counter()
    s = 0
    for i in range(2_000_000):
        s += i
    loop = time.perf_counter() - t
    return {'nproc': os.cpu_count(), 'cpu_model': model, 'python': platform.python_version(),
            'load_avg_1min': os.getloadavg()[0], 'python_loop_ns_per_iter': loop / 2e6 * 1e9,
            'rclpy': _version('ros-jazzy-rclpy') or _version('rclpy'), 'time_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ',
                                                                                                     time.gmtime())}


def _version(dist: str) -> str | None:
    try:
        from importlib.metadata import version
        return version(dist)
    except Exception:  # noqa: BLE001
        return None


def _say(text: str) -> None:
    print(text, flush=True)


def _graph_line(name: str, r: dict, floor: float) -> str:
    return (f"{name}: {r['steps_per_s']:.0f} steps/s, real-time factor {r['real_time_factor']:.2f}, "
            f"ratio to floor {r['steps_per_s'] / floor:.2f} (target >= 0.5); CPU per step "
            f"{r['cpu_us_per_step_total']:.0f} us")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', type=Path, default=REPO / 'bench' / 'results' / 'summary.json')
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--lockstep-duration', type=float, default=10.0)
    ap.add_argument('--free-duration', type=float, default=60.0)
    ap.add_argument('--soak-seconds', type=float, default=300.0)
    ap.add_argument('--repeat', type=int, default=3, help='lockstep and floor runs per configuration (median)')
    a = ap.parse_args(argv)
    sigterm_raises()
    if a.quick:
        a.lockstep_duration, a.free_duration, a.soak_seconds, a.repeat = 2.0, 3.0, 10.0, 1
    import numpy as np

    from bench import graph, pingpong, recorder, sim
    summary: dict = {'machine': machine(), 'command': ' '.join(['python -m bench.run_all'] + list(argv or sys.argv[1:]))}
    _say(f"machine: {summary['machine']}")

    def save() -> None:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(summary, indent=1, default=float) + '\n')

    def median_of(runs: list[dict], key: str) -> float:
        return float(np.median([r[key] for r in runs]))

    # 1. floor
    floor = {}
    for ex in ('events', 'single'):
        runs = [pingpong.run(ex, 3.0 if a.quick else 5.0) for _ in range(a.repeat)]
        floor[ex] = {'runs': runs, 'round_trips_per_s': median_of(runs, 'round_trips_per_s'),
                     'median_us': median_of(runs, 'median_us'), 'p99_us': median_of(runs, 'p99_us')}
        _say(f"floor ({ex}): {floor[ex]['round_trips_per_s']:.0f} round trips/s, median {floor[ex]['median_us']:.0f} us, "
             f"p99 {floor[ex]['p99_us']:.0f} us")
    runs = [pingpong.run('events', 3.0 if a.quick else 5.0, raw=True) for _ in range(a.repeat)]
    floor['events_raw'] = {'runs': runs, 'round_trips_per_s': median_of(runs, 'round_trips_per_s'),
                           'median_us': median_of(runs, 'median_us'), 'p99_us': median_of(runs, 'p99_us')}
    _say(f"floor (events, raw CDR): {floor['events_raw']['round_trips_per_s']:.0f} round trips/s")
    summary['floor'] = floor
    save()

    # 2./3. lockstep
    lock = {}
    for name, mode, ex, rec in (('multi_process_events_recorded', 'lockstep', 'events', 'yes'),
                                ('multi_process_events_no_recorder', 'lockstep', 'events', 'no'),
                                ('multi_process_single_no_recorder', 'lockstep', 'single', 'no'),
                                ('all_in_one_events_recorded', 'all_in_one', 'events', 'yes'),
                                ('all_in_one_events_no_recorder', 'all_in_one', 'events', 'no')):
        runs = [graph.run(mode, a.lockstep_duration, ex, rec) for _ in range(a.repeat)]
        best = sorted(runs, key=lambda r: r['steps_per_s'])[len(runs) // 2]
        floor_ref = floor[ex]['round_trips_per_s']
        lock[name] = {'steps_per_s': best['steps_per_s'], 'real_time_factor': best['real_time_factor'],
                      'ratio_to_floor': best['steps_per_s'] / floor_ref, 'floor_executor': ex,
                      'cpu_us_per_step_total': best['cpu_us_per_step_total'],
                      'steps_per_s_runs': [r['steps_per_s'] for r in runs], 'median_run': best}
        _say(_graph_line(name, best, floor_ref))
    summary['lockstep'] = lock
    save()

    # 4. free-running
    fr = graph.run('free_running', a.free_duration, 'events', 'yes')
    t = fr['timing']['master_plant']
    ts_slave = fr['timing']['slave_plant']
    summary['free_running'] = fr
    save()
    late_pct = 100.0 * max(t['late_steps'], ts_slave['late_steps']) / max(1, t['steps'])
    _say(f"free-running 1 kHz, {a.free_duration:g} s: master period median {t['period_ms']['median']:.3f} p99 "
         f"{t['period_ms']['p99']:.3f} max {t['period_ms']['max']:.3f} ms (slave p99 {ts_slave['period_ms']['p99']:.3f}); "
         f"late steps {late_pct:.2f} % (target < 0.1 %), skipped periods {t.get('skipped_periods', 0)}; RSS MB " +
         ', '.join(f"{n} {p['rss_peak_mb']:.0f}" for n, p in fr['procs'].items()) + '; CPU % ' +
         ', '.join(f"{n} {p['cpu_percent']:.0f}" for n, p in fr['procs'].items()))

    # 5. simulate
    s = sim.run(1000, 2 if a.quick else 5)
    summary['simulate'] = s
    save()
    _say(f"simulate: {s['simulate_real_time_factor']:.0f} x real time (target >= 100); simulate_batch: "
         f"{s['batch_scenario_steps_per_s']:.3g} scenario-steps/s for 1000 scenarios (target >= 1e6)")

    # 6. recorder
    r = recorder.run(a.soak_seconds)
    summary['recorder'] = r
    for tp in r['throughput']:
        _say(f"recorder {tp['storage']}: {tp['lossless_messages_per_s']:.0f} messages/s with no loss")
    soak = r['soak']
    _say(f"recorder soak {soak['duration_s']:.0f} s (11 topics x 1 kHz): RSS {soak['rss_first_mb']} -> {soak['rss_last_mb']} MB, "
         f"slope {soak['rss_slope_mb_per_min']:.2f} MB/min, lost {soak['lost']}")

    rss_all = [p['rss_peak_mb'] for p in fr['procs'].values()]
    ls = lock['multi_process_events_recorded']
    summary['targets'] = {
        'lockstep_ratio_to_floor>=0.5': ls['ratio_to_floor'] >= 0.5,
        'lockstep_real_time_factor>=1': ls['real_time_factor'] >= 1.0,
        'free_running_p99_within_0.3ms': max(t['period_ms']['p99'], ts_slave['period_ms']['p99']) - 1.0 <= 0.3,
        'free_running_late_steps<0.1%': late_pct < 0.1,
        'simulate>=100x': s['simulate_real_time_factor'] >= 100,
        'batch>=1e6': s['batch_scenario_steps_per_s'] >= 1e6,
        'node_rss<100MB': max(rss_all) < 100,
        'recorder_rss_flat(<1MB/min)': abs(soak['rss_slope_mb_per_min']) < 1.0,
    }
    summary['machine']['load_avg_1min_end'] = os.getloadavg()[0]
    _say('targets: ' + ', '.join(f"{k} {'ok' if v else 'MISSED'}" for k, v in summary['targets'].items()))
    save()
    _say(f'wrote {a.out}')


if __name__ == '__main__':
    sys.exit(main())
