"""The recorder: messages per second written with no loss, what it loses under load and under a flood, its
CPU per message with each executor, and its memory over a long run.

    python -m bench.recorder [--only throughput load flood cpu soak] [--soak-seconds 120] [--hogs 4]

Throughput: ``bag_recorder`` records 2 JointState topics from a publisher process (loop QoS) offered at
5k, 10k, 20k, 40k messages/s for 2 s each, to mcap and to sqlite3; the bag is read back and counted
(``lost`` = published - recorded); the figure is the highest rate written with no loss. Load: a graph's
traffic (10 loop topics and /clock at 1 kHz) beside ``--hogs`` busy-looping processes, /clock offered as
it was (volatile, depth 100) and as now, the recorder at nice 0 and at :data:`NICE`, runs interleaved.
Flood: a 1 kHz publisher and a flood publisher on one topic. CPU: the recorder's CPU per message with the
EventsExecutor, the SingleThreadedExecutor, and rclpy's TimeSource taking /clock. Soak: 11 topics at
1 kHz for ``--soak-seconds``; the recorder's resident memory is sampled every 2 s and the slope of the
last two thirds reported (flat = no growth).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import PY, REPO, cpu_seconds, rss_mb, sigterm_raises, stop

PUBLISHER = REPO / 'test' / 'helpers' / 'publisher.py'
NICE = -10
"""The recorder's nice value in the experiments (``experiment/runner.py``)."""


def _recorder(out: Path, name: str, storage: str, topics: list[str], env: dict, log: Path,
              params: tuple[str, ...] = ()) -> subprocess.Popen:
    from hadamard_contact_ros.experiment.graph import executable, ros_value
    args = [executable('bag_recorder'), '--ros-args', '-p', f'output_dir:={out}', '-p', f'bag_name:={name}',
            '-p', f'storage:={storage}', '-p', f'topics:={ros_value(topics)}', '-p',
            f'wait_for_topics:={ros_value(topics)}']
    for p in params:
        args += ['-p', p]
    with open(log, 'w') as fh:  # a file, not a pipe: a full pipe would block the recorder's logging
        return subprocess.Popen(args, env=env, stdout=fh, stderr=subprocess.STDOUT, cwd=REPO)


def _wait_line(p: subprocess.Popen, log: Path, text: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in log.read_text(errors='replace'):
            return
        if p.poll() is not None:
            raise RuntimeError(f'bag_recorder exited (code {p.poll()}) before printing {text!r}')
        time.sleep(0.05)
    raise RuntimeError(f'no {text!r} from bag_recorder within {timeout} s')


def _wait_idle(pid: int, timeout: float = 30.0) -> None:
    """Until the recorder has taken what is queued for it: its CPU time grows by < 10 ms in 0.3 s."""
    end = time.monotonic() + timeout
    last = cpu_seconds(pid)
    while last is not None and time.monotonic() < end:
        time.sleep(0.3)
        now = cpu_seconds(pid)
        if now is None or now - last < 0.01:
            return
        last = now


def _count(bag: Path) -> dict[str, int]:
    from hadamard_contact_ros.bag.reader import open_bag
    out: dict[str, int] = {}
    with open_bag(bag) as b:
        for m in b.messages():
            out[m.topic] = out.get(m.topic, 0) + 1
    return out


def _session(storage: str, topics: list[str], count: int, rate: float, sample: float | None = None,
             env: dict | None = None, params: tuple[str, ...] = (), clock: bool = False) -> dict:
    from hadamard_contact_ros.experiment.domain import DomainLease
    out = Path(tempfile.mkdtemp(prefix='hcr-bench-rec-'))
    try:
        with DomainLease() as lease:
            extra = env or {}
            env = lease.env()
            env['PYTHONPATH'] = str(REPO)
            env.update(extra)
            log = out / 'recorder.log'
            rec = _recorder(out, 'bag', storage, topics, env, log, params)
            rss = []
            cpu0 = 0.0
            try:
                pub = subprocess.Popen([PY, str(PUBLISHER), '--topics', *topics, '--count', str(count),
                                        '--rate', str(rate), '--timeout', '60', *(['--clock'] if clock else [])],
                                       env=env, stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True, cwd=REPO)
                _wait_line(rec, log, 'recording ', 60.0)
                cpu0 = cpu_seconds(rec.pid) or 0.0
                t0 = time.monotonic()
                while pub.poll() is None:
                    if sample:
                        m = rss_mb(rec.pid)
                        if m:
                            rss.append((time.monotonic() - t0, m[0]))
                    time.sleep(sample or 0.1)
                pub_out, pub_err = pub.communicate()
                if pub.returncode != 0:
                    raise RuntimeError(f'publisher failed: {pub_err[-500:]}')
            finally:
                peak = (rss_mb(rec.pid) or (0, 0))[1]
                _wait_idle(rec.pid)
                cpu = (cpu_seconds(rec.pid) or 0.0) - cpu0
                code = stop(rec, grace=60.0)
                tail = log.read_text(errors='replace').strip().splitlines()
        # 'published N in S s', the last such line (Fast DDS may log to stdout too)
        last = [ln for ln in pub_out.splitlines() if ln.startswith('published ')][-1].split()
        published, send_s = int(last[1]), float(last[3])
        counts = _count(out / 'bag')
        recorded = sum(counts.values())
        r = {'storage': storage, 'topics': len(topics), 'published': published, 'recorded': recorded,
             'lost': published - recorded, 'send_s': send_s, 'messages_per_s': recorded / send_s,
             'recorder_exit': code, 'recorder_last_line': tail[-1] if tail else '',
             'recorder_reports_lost': sum('message(s) lost' in t for t in tail),
             'bag_bytes': sum(f.stat().st_size for f in (out / 'bag').iterdir()), 'rss_peak_mb': peak,
             'recorder_cpu_us_per_message': 1e6 * (cpu or 0.0) / max(recorded, 1)}
        if sample:
            r['rss_mb'] = [(round(t, 1), round(v, 1)) for t, v in rss]
        return r
    finally:
        shutil.rmtree(out, ignore_errors=True)


def throughput(storage: str, seconds: float = 2.0, rates=(5000, 10000, 20000, 40000)) -> dict:
    """Offer 2 topics at rising rates (messages/s in all) for ``seconds`` each; the highest rate written
    with no loss is the figure (unpaced, the publisher outruns the recorder and samples are lost)."""
    steps = []
    best = None
    for rate in rates:
        r = _session(storage, ['/bench/a', '/bench/b'], int(rate / 2 * seconds), rate / 2)
        steps.append({k: r[k] for k in ('published', 'recorded', 'lost', 'send_s', 'messages_per_s',
                                         'recorder_exit', 'recorder_reports_lost', 'rss_peak_mb')} | {'offered': rate})
        if r['lost'] == 0 and r['recorder_exit'] == 0:
            best = r
        else:
            break
    return {'storage': storage, 'lossless_messages_per_s': best['messages_per_s'] if best else 0.0,
            'steps': steps, 'lost': 0 if best else steps[0]['lost'],
            'published': best['published'] if best else steps[0]['published']}


def soak(storage: str, seconds: float) -> dict:
    import numpy as np
    topics = [f'/bench/t{i}' for i in range(11)]
    r = _session(storage, topics, int(seconds * 1000), 1000.0, sample=2.0)
    pts = r['rss_mb']
    tail = pts[len(pts) // 3:]
    if len(tail) >= 3:
        t, v = np.array(tail).T
        slope = float(np.polyfit(t, v, 1)[0])
    else:
        slope = float('nan')
    r.update(duration_s=seconds, rss_first_mb=pts[0][1] if pts else None, rss_last_mb=pts[-1][1] if pts else None,
             rss_max_mb=max(v for _, v in pts) if pts else None, rss_slope_mb_per_min=slope * 60)
    return r


def _loss_run(topics: list[str], publishers: list[list[str]], params: tuple[str, ...] = (), hogs: int = 0,
              timeout: float = 120.0) -> dict:
    """One recorder of ``topics`` and one publisher process per argument list (started together), with
    ``hogs`` busy-looping processes beside them; messages recorded per (topic, joint name), and the
    recorder's own loss count."""
    from hadamard_contact_ros.bag import read_messages
    from hadamard_contact_ros.experiment.domain import DomainLease
    out = Path(tempfile.mkdtemp(prefix='hcr-bench-loss-'))
    hog_procs: list[subprocess.Popen] = []
    try:
        with DomainLease() as lease:
            env = lease.env()
            env['PYTHONPATH'] = str(REPO)
            log = out / 'recorder.log'
            rec = _recorder(out, 'bag', 'mcap', topics, env, log, params)
            pubs: list[subprocess.Popen] = []
            try:
                hog_procs = [subprocess.Popen([PY, '-c', 'while True: pass']) for _ in range(hogs)]
                # Each publisher starts once it is matched to the recorder (the recorder is ready once it
                # has seen a publisher of every topic).
                pubs = [subprocess.Popen([PY, str(PUBLISHER), *args, '--timeout', '60'], env=env,
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
                        for args in publishers]
                _wait_line(rec, log, 'recording ', 60.0)
                results = [p.communicate(timeout=timeout) for p in pubs]
                for p, (_, err) in zip(pubs, results):
                    if p.returncode != 0:
                        raise RuntimeError(f'publisher failed: {err[-500:]}')
            finally:
                for h in hog_procs:
                    h.kill()
                    h.wait()
                for p in pubs:
                    stop(p)
                code = stop(rec, grace=60.0)
                tail = log.read_text(errors='replace').strip().splitlines()
        counts: dict[str, int] = {}
        for topic, _, _, msg in read_messages(out / 'bag'):
            key = topic if topic == '/clock' else f'{topic}:{msg.name[0]}'
            counts[key] = counts.get(key, 0) + 1
        last = tail[-1] if tail else ''
        reported = int(last.rsplit('(lost ', 1)[1].rstrip(')')) if '(lost ' in last else None
        return {'recorded': counts, 'recorder_lost': reported, 'recorder_exit': code}
    finally:
        for h in hog_procs:
            if h.poll() is None:
                h.kill()
        shutil.rmtree(out, ignore_errors=True)


LOAD_VARIANTS = {
    'clock volatile depth 100, nice 0': (100, 'volatile', 0),
    'clock as qos.CLOCK, nice 0': (None, None, 0),
    'clock as qos.CLOCK, nice NICE': (None, None, NICE),
}
"""Side by side under load: /clock as it was offered (volatile, depth 100), as :data:`qos.CLOCK` offers it
now, and that with the recorder at the experiments' nice value."""


def loss_under_load(seconds: float = 10.0, hogs: int = 4, repeats: int = 3) -> dict:
    """A graph's traffic (10 loop topics and /clock at 1 kHz, paced) with ``hogs`` busy-looping processes
    beside it, for each of :data:`LOAD_VARIANTS`, ``repeats`` times interleaved (the load of a shared
    machine drifts): messages lost per run."""
    from hadamard_contact_ros.ros.qos import CLOCK
    n = int(seconds * 1000)
    topics = [f'/bench/t{i}' for i in range(10)]
    rows: dict[str, list[dict]] = {k: [] for k in LOAD_VARIANTS}
    for _ in range(repeats):
        for name, (depth, durability, nice) in LOAD_VARIANTS.items():
            clock = ['--clock', '--clock-depth', str(depth or CLOCK.depth)]
            if durability:
                clock += ['--clock-durability', durability]
            r = _loss_run(topics + ['/clock'], [['--topics', *topics, '--count', str(n), '--rate', '1000', *clock]],
                          (f'nice:={nice}',), hogs)
            got = r['recorded']
            rows[name].append({'clock_lost': n - got.get('/clock', 0),
                               'loop_lost': sum(n - got.get(f'{t}:x', 0) for t in topics),
                               'recorder_lost': r['recorder_lost']})
    return {'seconds': seconds, 'hogs': hogs, 'published_per_topic': n, 'variants': rows}


def loss_under_flood(seconds: float = 5.0, flood_rates=(10000, 20000, 40000)) -> dict:
    """A graph's topic at 1 kHz (joint name ``graph``) and a second publisher on the same topic (``flood``)
    offering ``flood_rates`` messages/s for as long: messages of each lost, the recorder at :data:`NICE`."""
    n = int(seconds * 1000)
    rows = []
    for rate in flood_rates:
        m = int(rate * seconds)
        r = _loss_run(['/bench/f'], [['--topics', '/bench/f', '--count', str(n), '--rate', '1000', '--name', 'graph'],
                                     ['--topics', '/bench/f', '--count', str(m), '--rate', str(rate),
                                      '--name', 'flood']], (f'nice:={NICE}',))
        got = r['recorded']
        rows.append({'flood_rate': rate, 'graph_published': n, 'graph_lost': n - got.get('/bench/f:graph', 0),
                     'flood_published': m, 'flood_lost': m - got.get('/bench/f:flood', 0),
                     'recorder_lost': r['recorder_lost']})
    return {'seconds': seconds, 'rows': rows}


def cpu_per_message(repeats: int = 3) -> dict:
    """The recorder's CPU per recorded message (after its start-up, until it has taken everything), 2
    topics x 5 kHz for 2 s: with the EventsExecutor and the SingleThreadedExecutor (the public route that
    needs neither the sweep nor polled event statuses), and with sim time from a /clock it does not record
    (rclpy's TimeSource takes every tick: the cost of the second delivery the recorder avoids when it
    records /clock)."""
    variants = {'events': ({'HCR_EXECUTOR': 'events'}, ()), 'single': ({'HCR_EXECUTOR': 'single'}, ()),
                'events + time source': ({'HCR_EXECUTOR': 'events'}, ('use_sim_time:=true',))}
    out: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(repeats):
        for name, (env, params) in variants.items():
            r = _session('mcap', ['/bench/a', '/bench/b'], 10000, 5000.0, env=env, params=params, clock=True)
            out[name].append(round(r['recorder_cpu_us_per_message'], 1))
    return out


SECTIONS = ('throughput', 'load', 'flood', 'cpu', 'soak')


def run(soak_seconds: float = 120.0, soak_storage: str = 'mcap', only: tuple[str, ...] = SECTIONS,
        load_seconds: float = 10.0, hogs: int = 4, repeats: int = 3) -> dict:
    out: dict = {}
    if 'throughput' in only:
        out['throughput'] = [throughput(s) for s in ('mcap', 'sqlite3')]
    if 'load' in only:
        out['load'] = loss_under_load(load_seconds, hogs, repeats)
    if 'flood' in only:
        out['flood'] = loss_under_flood()
    if 'cpu' in only:
        out['cpu'] = cpu_per_message()
    if 'soak' in only and soak_seconds > 0:
        out['soak'] = soak(soak_storage, soak_seconds)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--only', nargs='+', choices=SECTIONS, default=list(SECTIONS), help='sections to run')
    ap.add_argument('--soak-seconds', type=float, default=120.0)
    ap.add_argument('--soak-storage', choices=('mcap', 'sqlite3'), default='mcap')
    ap.add_argument('--load-seconds', type=float, default=10.0, help='length of each run under load')
    ap.add_argument('--hogs', type=int, default=4, help='busy-looping processes beside the runs under load')
    ap.add_argument('--repeats', type=int, default=3, help='runs of each variant under load, interleaved')
    a = ap.parse_args(argv)
    sigterm_raises()
    r = run(a.soak_seconds, a.soak_storage, tuple(a.only), a.load_seconds, a.hogs, a.repeats)
    for t in r.get('throughput', []):
        print(f"recorder {t['storage']}: {t['lossless_messages_per_s']:.0f} messages/s written with no loss "
              f"(offered " + ', '.join(f"{s['offered']}: lost {s['lost']}" for s in t['steps']) + ')')
    if 'load' in r:
        g = r['load']
        print(f"under load ({g['hogs']} busy processes, 10 loop topics + /clock at 1 kHz, "
              f"{g['published_per_topic']} messages each, per run):")
        for name, runs in g['variants'].items():
            print(f"  {name.replace('NICE', str(NICE)):36s} /clock lost " +
                  ', '.join(str(x['clock_lost']) for x in runs) + '; loop topics lost ' +
                  ', '.join(str(x['loop_lost']) for x in runs))
    if 'flood' in r:
        f = r['flood']
        print(f"under a flood (a 1 kHz publisher and a flood on one topic, {f['seconds']:g} s, nice {NICE}):")
        for x in f['rows']:
            print(f"  flood {x['flood_rate']:6d}/s: graph lost {x['graph_lost']} of {x['graph_published']}, "
                  f"flood lost {x['flood_lost']} of {x['flood_published']} (recorder counted {x['recorder_lost']})")
    if 'cpu' in r:
        cpu = '; '.join(f"{k} {', '.join(map(str, v))}" for k, v in r['cpu'].items())
        print(f'recorder CPU per message (us, per run): {cpu}')
    if 'soak' in r:
        s = r['soak']
        print(f"recorder soak ({s['storage']}, 11 topics x 1 kHz, {s['duration_s']:.0f} s): RSS {s['rss_first_mb']} -> "
              f"{s['rss_last_mb']} MB (max {s['rss_max_mb']}), slope {s['rss_slope_mb_per_min']:.2f} MB/min, "
              f"lost {s['lost']}")
    print(json.dumps(r))


if __name__ == '__main__':
    sys.exit(main())
