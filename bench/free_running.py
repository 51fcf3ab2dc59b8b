"""The bilateral graph free-running at 1 kHz, every node its own process, one process per side, and all in
one, side by side (interleaved rounds), with the recorder on; and lockstep against the DDS floor.

Free-running, per run and plant (the plants' own timing summaries, ``run.json`` ``loop_timing.plants``):
the stale share (steps that had no fresh value of some input), the step period median / p99 / max, the
periods the clock skipped, the loop latency (the master's state sent -> the command computed from it
applied; the slave's state -> the environment's force) and how far apart the two plants' first periods
were; and the CPU the run's node processes used, in cores (their CPU seconds over the run's duration,
start-up included), beside the machine's CPU count. Lockstep, per round: steps/s of the graph with the
recorder and the floor measured right before it (:mod:`bench.pingpong`: a cross-process JointState
ping-pong, reliable, depth 10), their ratio; medians over the rounds at the end.

    python -m bench.free_running [--duration 60] [--rounds 3] [--processes per-node,per-side,one]
        [--lockstep-duration 5] [--lockstep-processes per-node,per-side,one] [--set NODE.PARAM=VALUE ...]
        [--json FILE]

Every run goes through :func:`hadamard_contact_ros.experiment.bilateral.run_graph`, as
``experiments/bilateral.sh --timing free_running --processes ...`` runs it.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench import wakeup
from bench.common import sigterm_raises

PLANTS = ('master_plant', 'slave_plant')
TARGETS = {'stale_percent': 1.0, 'period_p99_ms': 1.5, 'period_max_ms': 10.0, 'lockstep_ratio': 0.5}


def graph_run(processes: str, timing: str, duration: float, sets: list[str], nice: int = 0,
              realtime: int = 0, probe_wakeup: bool = True) -> dict:
    """One run of the bilateral graph with the recorder; the run summary (``run.json``). Free-running with
    ``probe_wakeup``, the machine's own wake-up lateness (:class:`bench.wakeup.Probe`) is measured beside
    it, under ``wakeup``. ``cpu_cores``: the CPU seconds of the run's node processes (the runner's children,
    reaped before the probe's) per second of ``duration``. A run that fails keeps its directory (the logs)
    and says where."""
    from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG
    from hadamard_contact_ros.experiment import bilateral as B
    out = Path(tempfile.mkdtemp(prefix=f'hcr-free-{processes}-'))
    every = [f'**.duration={duration!r}'] + [f'{n}.timing={timing}' for n in B.PLANTS + B.RESPONDERS]
    probe = wakeup.Probe().start() if timing == 'free_running' and probe_wakeup else None
    try:
        before = children_cpu_s()
        s = B.run_graph(DEFAULT_CONFIG, 'modal', every + list(sets), out / 'run', 'mcap', processes, 'events',
                        timeout=duration * 5 + 120, nice=nice, realtime=realtime)
        s['cpu_cores'] = (children_cpu_s() - before) / duration
        if probe is not None:
            s['wakeup'] = probe.result()
    except BaseException:
        print(f'the run failed; its logs are kept in {out / "run" / "logs"}', file=sys.stderr, flush=True)
        raise
    else:
        shutil.rmtree(out, ignore_errors=True)
    finally:
        if probe is not None:
            probe.stop()
    s['load_avg'] = os.getloadavg()[0]
    return s


def children_cpu_s() -> float:
    """User and system CPU seconds of this process's children that have ended and been waited for."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def free_figures(s: dict) -> dict:
    """The figures of one free-running run: per plant and the worst over the plants."""
    plants = (s.get('loop_timing') or {}).get('plants') or {}
    per = {}
    for name in PLANTS:
        t = plants.get(name)
        if t is None:
            raise RuntimeError(f'no timing summary of {name} in the run')
        lat = {k: {q: v.get(f'{q}_ms') for q in ('median', 'p99', 'max')} for k, v in t.get('latency', {}).items()}
        closed = t.get('loop_closed') or {'step': t['steps'], 'late_steps_before': t['late_steps']}
        after = t['steps'] - closed['step']
        long = t.get('long_periods') or []
        stalls = wakeup.coinciding(long, s['wakeup']) if s.get('wakeup') else None
        per[name] = {'steps': t['steps'], 'stale_percent': 100.0 * t['late_steps'] / max(1, t['steps']),
                     'long_periods': len(long), 'long_periods_in_machine_stalls': stalls,
                     'loop_closed_at_step': closed['step'],
                     'stale_percent_after_start': 100.0 * (t['late_steps'] - closed['late_steps_before']) / max(1, after),
                     'period_ms': t['period_ms'], 'skipped_periods': t.get('skipped_periods'),
                     'latency_ms': lat, 'first_tick_ns': t.get('first_tick_ns'), 'cpu_s': t.get('cpu_s')}
    ticks = [p['first_tick_ns'] for p in per.values() if p['first_tick_ns'] is not None]
    probe = s.get('wakeup')
    return {'plants': per, 'stale_percent': max(p['stale_percent'] for p in per.values()),
            'stale_percent_after_start': max(p['stale_percent_after_start'] for p in per.values()),
            'loop_closed_at_step': max(p['loop_closed_at_step'] for p in per.values()),
            'period_median_ms': max(p['period_ms']['median'] for p in per.values()),
            'period_p99_ms': max(p['period_ms']['p99'] for p in per.values()),
            'period_max_ms': max(p['period_ms']['max'] for p in per.values()),
            'start_skew_ms': (max(ticks) - min(ticks)) / 1e6 if len(ticks) == len(per) else None,
            'latency_command_ms': per['master_plant']['latency_ms'].get('command'),
            'wakeup_max_ms': None if probe is None else probe['max_ms'],
            'wakeup_policy': None if probe is None else probe['policy'],
            'wakeup_over_1ms': None if probe is None else sum(c['over_1ms'] for c in probe['cpus']),
            'long_periods': sum(p['long_periods'] for p in per.values()),
            'long_periods_in_machine_stalls': (None if probe is None else
                                               sum(p['long_periods_in_machine_stalls'] for p in per.values())),
            'cpu_cores': s.get('cpu_cores'), 'cpus': os.cpu_count(), 'load_avg': s['load_avg']}


def free_line(mode: str, f: dict) -> str:
    lat = f['latency_command_ms'] or {}
    return (f"  free-running {mode:8s}: stale {f['stale_percent']:.2f} % (master "
            f"{f['plants']['master_plant']['stale_percent']:.2f}, slave {f['plants']['slave_plant']['stale_percent']:.2f}), "
            f"{f['stale_percent_after_start']:.2f} % after the loop closed (step {f['loop_closed_at_step']}); "
            f"period median {f['period_median_ms']:.3f} p99 {f['period_p99_ms']:.3f} max {f['period_max_ms']:.2f} ms; "
            f"skipped {sum(p['skipped_periods'] or 0 for p in f['plants'].values())}; master loop latency median "
            f"{fmt(lat.get('median'), '.3f')} p99 {fmt(lat.get('p99'), '.3f')} max {fmt(lat.get('max'), '.3f')} ms; "
            f"start skew {fmt(f['start_skew_ms'])} ms; {stalls(f)}; node processes' CPU {fmt(f.get('cpu_cores'))} "
            f"cores of {f.get('cpus')} (load {f['load_avg']:.1f})")


def fmt(v: float | None, spec: str = '.2f') -> str:
    return 'n/a' if v is None else format(v, spec)


def stall_total(fs: list[dict]) -> str:
    """Over the rounds: the plants' periods longer than 4 Ts, and how many of them were in a stall of the
    machine's own."""
    n = sum(f['long_periods'] for f in fs)
    m = [f['long_periods_in_machine_stalls'] for f in fs]
    return f'periods > 4 Ts in all rounds: {n}' + ('' if None in m else f', {sum(m)} of them in a stall of the machine')


def stalls(f: dict) -> str:
    """The plants' periods longer than 4 Ts, how many of them the machine's own stalls explain, and the
    largest wake-up lateness of a probe beside the run (:mod:`bench.wakeup`)."""
    if f.get('wakeup_max_ms') is None:
        return f"periods > 4 Ts: {f['long_periods']}"
    return (f"periods > 4 Ts: {f['long_periods']}, {f['long_periods_in_machine_stalls']} of them in a stall of the "
            f"machine's own (wake-up probe at {f['wakeup_policy']}: max {f['wakeup_max_ms']:.2f} ms, "
            f"{f['wakeup_over_1ms']} wake-ups > 1 ms late)")


def lockstep_round(processes: list[str], duration: float) -> dict:
    from bench import pingpong
    floor = pingpong.run('events', min(duration, 5.0))['round_trips_per_s']
    out = {'floor_round_trips_per_s': floor, 'load_avg': os.getloadavg()[0]}
    for mode in processes:
        s = graph_run(mode, 'lockstep', duration, [])
        out[mode] = {'steps_per_s': s['steps_per_second'], 'ratio': s['steps_per_second'] / floor}
    return out


def medians(rows: list[dict], key_path: tuple[str, ...]) -> float | None:
    vals = []
    for r in rows:
        v = r
        for k in key_path:
            v = v.get(k) if isinstance(v, dict) else None
        if v is not None:
            vals.append(v)
    return statistics.median(vals) if vals else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='free-running seconds per run')
    ap.add_argument('--rounds', type=int, default=3)
    ap.add_argument('--processes', default='per-node,per-side,one')
    ap.add_argument('--lockstep-duration', type=float, default=5.0, help='0: no lockstep rounds')
    ap.add_argument('--lockstep-processes', default='per-node,per-side,one')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='e.g. master_plant.free_running_clock=timer (both plants: give both)')
    ap.add_argument('--nice', type=int, default=0, help='free-running runs: the node processes\' nice and '
                    'autogroup nice (experiments/bilateral.sh --nice)')
    ap.add_argument('--realtime', default='0', help='comma-separated SCHED_FIFO priorities of the node '
                    'processes to compare, 0 = normal scheduling (experiments/bilateral.sh --realtime), e.g. 0,80')
    ap.add_argument('--wakeup-probe', default='on', help="free-running runs: 'on' (the machine's own wake-up "
                    "lateness measured beside each run, bench.wakeup), 'off', or 'on,off' to compare")
    ap.add_argument('--json', type=Path, default=None, help='write every figure to this file')
    a = ap.parse_args(argv)
    sigterm_raises()
    probes = [x for x in a.wakeup_probe.split(',') if x]
    if not probes or set(probes) - {'on', 'off'}:
        ap.error("--wakeup-probe takes 'on', 'off' or 'on,off'")
    layouts = [m for m in a.processes.split(',') if m]
    prios = [int(x) for x in a.realtime.split(',') if x]
    modes = [(f'{m}@rt{p}' if p else m) + ('' if w == 'on' or len(probes) == 1 else '-probe-off')
             for w in probes for p in prios for m in layouts]
    lock_modes = [m for m in a.lockstep_processes.split(',') if m]
    free: dict[str, list[dict]] = {m: [] for m in modes}
    lock: list[dict] = []
    t0 = time.monotonic()
    for r in range(a.rounds):
        print(f'round {r + 1}/{a.rounds}', flush=True)
        shift = r % len(modes) if modes else 0
        order = modes[shift:] + modes[:shift]  # a different mode first in each round
        for mode in order:
            name, off, _ = mode.partition('-probe-off')
            layout, _, prio = name.partition('@rt')
            f = free_figures(graph_run(layout, 'free_running', a.duration, a.set, a.nice, int(prio or 0),
                                       probe_wakeup=not off and probes != ['off']))
            free[mode].append(f)
            print(free_line(mode, f), flush=True)
        if a.lockstep_duration > 0:
            lr = lockstep_round(lock_modes, a.lockstep_duration)
            lock.append(lr)
            print(f"  lockstep: floor {lr['floor_round_trips_per_s']:.0f} round trips/s; " +
                  ', '.join(f"{m} {lr[m]['steps_per_s']:.0f} steps/s (ratio {lr[m]['ratio']:.2f})" for m in lock_modes)
                  + f" (load {lr['load_avg']:.1f})", flush=True)
    print(f'medians over {a.rounds} rounds ({time.monotonic() - t0:.0f} s):')
    summary: dict = {'free_running': {}, 'lockstep': {}, 'targets': TARGETS}
    for mode in modes:
        m = {k: medians(free[mode], (k,)) for k in ('stale_percent', 'stale_percent_after_start', 'period_median_ms', 'period_p99_ms',
                                                     'period_max_ms', 'start_skew_ms', 'wakeup_max_ms', 'cpu_cores')}
        m.update({f'latency_{q}_ms': medians(free[mode], ('latency_command_ms', q)) for q in ('median', 'p99', 'max')})
        summary['free_running'][mode] = m
        print(f"  free-running {mode:13s}: stale {m['stale_percent']:.2f} % (target < 1; "
              f"{m['stale_percent_after_start']:.2f} % after the loop closed), period median "
              f"{m['period_median_ms']:.3f} p99 {m['period_p99_ms']:.3f} (<= 1.5) max {m['period_max_ms']:.2f} "
              f"(<= 10) ms, the machine's own wake-up max {fmt(m['wakeup_max_ms'])} ms beside it; master loop "
              f"latency median {m['latency_median_ms']} p99 {m['latency_p99_ms']} max {m['latency_max_ms']} ms; "
              f"{stall_total(free[mode])}; node processes' CPU {fmt(m['cpu_cores'])} cores")
    if lock:
        floor = medians(lock, ('floor_round_trips_per_s',))
        summary['lockstep']['floor_round_trips_per_s'] = floor
        for mode in lock_modes:
            rate, ratio = medians(lock, (mode, 'steps_per_s')), medians(lock, (mode, 'ratio'))
            summary['lockstep'][mode] = {'steps_per_s': rate, 'ratio': ratio}
            print(f'  lockstep {mode:8s}: {rate:.0f} steps/s against a floor of {floor:.0f} round trips/s: '
                  f'ratio {ratio:.2f} (target >= 0.5)')
    if a.json is not None:
        a.json.write_text(json.dumps({'summary': summary, 'free_running': free, 'lockstep': lock}, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
