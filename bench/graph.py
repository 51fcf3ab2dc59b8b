"""The bilateral node graph as a benchmark: lockstep (every node its own process, or all in one) and
free-running at 1 kHz. The plants measure themselves: at the end each logs ``timing {json}`` with its
steps, wall time, steps/s, the wall-clock step period (median/p99/max) and late inputs/steps; this script
adds CPU and resident memory per node process sampled from /proc.

    python -m bench.graph [--mode lockstep|all_in_one|free_running] [--duration 3] [--executor events]
                          [--recorder auto|yes|no] [--storage mcap] [--set NODE.PARAM=VALUE ...]

``--recorder auto`` records when the ``bag_recorder`` executable is installed (as the experiment script
does); without it, the plants wait for one subscriber less.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import yaml

from bench.common import ProcSampler, sigterm_raises

PLANTS = ('master_plant', 'slave_plant')


def have_recorder() -> bool:
    from hadamard_contact_ros.experiment.graph import executable
    try:
        executable('bag_recorder')
        return True
    except Exception:  # noqa: BLE001
        return False


def _timing_lines(log: Path) -> dict[str, dict]:
    out = {}
    for line in log.read_text(errors='replace').splitlines():
        if '] timing {' in line or ']: timing {' in line:
            node = line.split('] [', 2)[-1].split(']', 1)[0] if '] [' in line else 'plant'
            out[node] = json.loads(line[line.index('timing {') + len('timing '):])
    return out


def run(mode: str = 'lockstep', duration: float = 3.0, executor: str = 'events', recorder: str = 'auto',
        storage: str = 'mcap', sets: list[str] | None = None, rtf: float | None = None, timeout: float = 600.0,
        keep: Path | None = None, profile: str | None = None, patch: list[str] | None = None) -> dict:
    from hadamard_contact_ros.bilateral.config import DEFAULT_CONFIG
    from hadamard_contact_ros.experiment import bilateral as B
    from hadamard_contact_ros.experiment.domain import DomainLease
    from hadamard_contact_ros.experiment.errors import ExperimentError
    from hadamard_contact_ros.experiment.supervisor import Supervisor

    record = have_recorder() if recorder == 'auto' else recorder == 'yes'
    all_in_one = mode == 'all_in_one'
    sets = list(sets or []) + [f'**.duration={duration!r}']
    if mode == 'free_running':
        sets += [f'{n}.timing=free_running' for n in PLANTS + B.RESPONDERS]
    if rtf is not None:
        sets += [f'{n}.real_time_factor={rtf!r}' for n in PLANTS]
    if not record:
        sets += [f'{n}.min_subscribers={1 if all_in_one else 2}' for n in PLANTS]
    out = keep or Path(tempfile.mkdtemp(prefix=f'hcr-bench-{mode}-'))
    out.mkdir(parents=True, exist_ok=True)
    params_file = out / 'params.yaml'
    eff = B.effective_params(DEFAULT_CONFIG, sets)
    for item in patch or []:  # after the runner's own settings (use_sim_time ...), for experiments
        key, _, val = item.partition('=')
        node, _, name = key.partition('.')
        eff.setdefault(node, {'ros__parameters': {}})['ros__parameters'][name] = yaml.safe_load(val)
    for node in (*PLANTS, *B.RESPONDERS):  # managed nodes, started here without the runner: autostart
        eff.setdefault(node, {'ros__parameters': {}})['ros__parameters']['autostart'] = True
    params_file.write_text(yaml.safe_dump(eff, sort_keys=False))
    sampler = ProcSampler()
    result: dict = {'mode': mode, 'executor': executor, 'duration_s': duration, 'recorder': record,
                    'storage': storage if record else None}
    with DomainLease() as lease:
        sup = Supervisor(out / 'logs', lease.env())
        answering, finishing_specs = B.graph_specs(params_file, 'one' if all_in_one else 'per-node', executor)
        specs = answering + finishing_specs
        finishing = tuple(s.name for s in finishing_specs)
        try:
            if record:
                sup.start(B.RECORDER, B.recorder_spec(out / 'bag', storage).argv())
            for s in specs:
                if s.name not in finishing:
                    sup.start(s.name, s.argv())
            if record and not all_in_one:  # as the runner: all in one, the graph itself has the topics
                sup.wait_for_line(B.RECORDER, 'recording', timeout=60.0)
            for s in specs:
                if s.name in finishing:
                    sup.start(s.name, s.argv())
            for n, p in sup.procs.items():
                sampler.add(n, p.pid)
            if profile:
                spies = _start_profilers(sup, profile, out)
            deadline = time.monotonic() + timeout
            first = finishing[0]
            based = False
            while True:
                if not based and 'starting:' in sup.procs[first].log.read_text(errors='replace'):
                    sampler.rebase()
                    based = True
                sampler.sample()
                failed = sup.failed()
                if failed:
                    raise ExperimentError(f'{failed[0].name} failed: {failed[0].log_tail()}')
                if all(sup.procs[n].poll() == 0 for n in finishing):
                    break
                if time.monotonic() > deadline:
                    raise ExperimentError(f'no finish within {timeout} s')
                time.sleep(0.25)
        finally:
            sup.stop([n for n in sup.procs if n != B.RECORDER])
            if B.RECORDER in sup.procs:
                sup.stop([B.RECORDER], grace=30.0)
            for s in spies if profile else []:
                s.wait(timeout=60)
        timing = {}
        for n in finishing:
            timing.update(_timing_lines(sup.procs[n].log))
    m = timing.get('master_plant') or next(iter(timing.values()))
    ts = 0.001
    procs = sampler.summary()
    steps = m['steps']
    for name, pr in procs.items():
        if name in timing:
            pr['cpu_s'] = timing[name]['cpu_s']
        pr['cpu_us_per_step'] = 1e6 * pr['cpu_s'] / steps if steps else None
        pr['wakeups_per_step'] = pr['wakeups'] / steps if steps else None
    if all_in_one:
        procs['bilateral_graph']['cpu_us_per_step'] = 1e6 * procs['bilateral_graph']['cpu_s'] / steps
    result['cpu_us_per_step_total'] = sum(p['cpu_us_per_step'] for n, p in procs.items())
    result['load_avg'] = os.getloadavg()[0]
    result.update(timing=timing, procs=procs, steps=m['steps'], steps_per_s=m.get('steps_per_s'),
                  real_time_factor=(m.get('steps_per_s') or 0) * ts, out=str(out))
    if keep is None and profile is None:
        shutil.rmtree(out, ignore_errors=True)
    return result


def _start_profilers(sup, profile: str, out: Path) -> list:
    """py-spy record on the named processes (comma separated) for the run; raw output in ``out``."""
    import subprocess
    spies = []
    for name in profile.split(','):
        pid = sup.procs[name].pid
        spies.append(subprocess.Popen([str(Path(sys.executable).parent / 'py-spy'), 'record', '--pid', str(pid),
                                       '--format', 'raw', '--rate', '500', '--nonblocking', *(['--native'] if os.environ.get('HCR_PYSPY_NATIVE') else []), '-o',
                                       str(out / f'{name}.pyspy.txt')], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
    return spies


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--mode', choices=('lockstep', 'all_in_one', 'free_running'), default='lockstep')
    ap.add_argument('--duration', type=float, default=3.0)
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--recorder', choices=('auto', 'yes', 'no'), default='auto')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--real-time-factor', type=float, default=None)
    ap.add_argument('--set', action='append', default=[])
    ap.add_argument('--patch', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='set a parameter after the runner\'s own settings (e.g. use_sim_time)')
    ap.add_argument('--keep', type=Path, default=None, help='keep logs and bag in this folder')
    ap.add_argument('--profile', default=None, help='py-spy these nodes (comma separated); needs --keep')
    a = ap.parse_args(argv)
    sigterm_raises()
    r = run(a.mode, a.duration, a.executor, a.recorder, a.storage, a.set, a.real_time_factor, keep=a.keep,
            profile=a.profile, patch=a.patch)
    print(json.dumps(r, indent=1))
    t = r['timing'].get('master_plant', {})
    if a.mode == 'free_running':
        pm = t.get('period_ms', {})
        print(f"free-running master period median {pm.get('median', 0):.3f} p99 {pm.get('p99', 0):.3f} max "
              f"{pm.get('max', 0):.3f} ms; late steps {t.get('late_steps')} of {t.get('steps')}, skipped periods "
              f"{t.get('skipped_periods')}")
    print(f"{a.mode} ({a.executor}, recorder {r['recorder']}): {r['steps']} steps at {r['steps_per_s']:.0f} steps/s, "
          f"real-time factor {r['real_time_factor']:.2f}; CPU per step " +
          ', '.join(f"{n} {p['cpu_us_per_step']:.0f}" for n, p in r['procs'].items()) +
          f" = {r['cpu_us_per_step_total']:.0f} us; wake-ups per step " +
          ', '.join(f"{p['wakeups_per_step']:.1f}" for n, p in r['procs'].items()) +
          f" (load {r['load_avg']:.1f})")


if __name__ == '__main__':
    sys.exit(main())
