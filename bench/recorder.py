"""The recorder: messages per second written to mcap and to sqlite3 with no loss, and its memory over a
long run.

    python -m bench.recorder [--soak-seconds 120] [--soak-storage mcap]

Throughput: ``bag_recorder`` records 2 JointState topics from a publisher process (loop QoS) offered at
5k, 10k, 20k, 40k messages/s for 2 s each; the bag is read back and counted (``lost`` = published -
recorded); the figure is the highest rate written with no loss. Soak: the publisher sends 11 topics at 1 kHz each, like the
bilateral graph, for ``--soak-seconds``; the recorder's resident memory is sampled every 2 s and the
slope of the last two thirds reported (flat = no growth).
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

from bench.common import PY, REPO, rss_mb, sigterm_raises, stop

PUBLISHER = REPO / 'test' / 'helpers' / 'publisher.py'


def _recorder(out: Path, name: str, storage: str, topics: list[str], env: dict, log: Path) -> subprocess.Popen:
    from hadamard_contact_ros.experiment.graph import executable, ros_value
    args = [executable('bag_recorder'), '--ros-args', '-p', f'output_dir:={out}', '-p', f'bag_name:={name}',
            '-p', f'storage:={storage}', '-p', f'topics:={ros_value(topics)}', '-p',
            f'wait_for_topics:={ros_value(topics)}']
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


def _count(bag: Path) -> dict[str, int]:
    from hadamard_contact_ros.bag.reader import open_bag
    out: dict[str, int] = {}
    with open_bag(bag) as b:
        for m in b.messages():
            out[m.topic] = out.get(m.topic, 0) + 1
    return out


def _session(storage: str, topics: list[str], count: int, rate: float, sample: float | None = None) -> dict:
    from hadamard_contact_ros.experiment.domain import DomainLease
    out = Path(tempfile.mkdtemp(prefix='hcr-bench-rec-'))
    try:
        with DomainLease() as lease:
            env = lease.env()
            env['PYTHONPATH'] = str(REPO)
            log = out / 'recorder.log'
            rec = _recorder(out, 'bag', storage, topics, env, log)
            rss = []
            try:
                pub = subprocess.Popen([PY, str(PUBLISHER), '--topics', *topics, '--count', str(count),
                                        '--rate', str(rate), '--timeout', '60'], env=env, stdout=subprocess.PIPE,
                                       stderr=subprocess.PIPE, text=True, cwd=REPO)
                _wait_line(rec, log, 'recording ', 60.0)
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
                code = stop(rec, grace=60.0)
                tail = log.read_text(errors='replace').strip().splitlines()
        published = int(pub_out.split()[1])
        send_s = float(pub_out.split()[3])
        counts = _count(out / 'bag')
        recorded = sum(counts.values())
        r = {'storage': storage, 'topics': len(topics), 'published': published, 'recorded': recorded,
             'lost': published - recorded, 'send_s': send_s, 'messages_per_s': recorded / send_s,
             'recorder_exit': code, 'recorder_last_line': tail[-1] if tail else '',
             'recorder_reports_lost': sum('message(s) lost' in t for t in tail),
             'bag_bytes': sum(f.stat().st_size for f in (out / 'bag').iterdir()), 'rss_peak_mb': peak}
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


def run(soak_seconds: float = 120.0, soak_storage: str = 'mcap') -> dict:
    out = {'throughput': [throughput(s) for s in ('mcap', 'sqlite3')]}
    if soak_seconds > 0:
        out['soak'] = soak(soak_storage, soak_seconds)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--soak-seconds', type=float, default=120.0)
    ap.add_argument('--soak-storage', choices=('mcap', 'sqlite3'), default='mcap')
    a = ap.parse_args(argv)
    sigterm_raises()
    r = run(a.soak_seconds, a.soak_storage)
    for t in r['throughput']:
        print(f"recorder {t['storage']}: {t['lossless_messages_per_s']:.0f} messages/s written with no loss "
              f"(offered " + ', '.join(f"{s['offered']}: lost {s['lost']}" for s in t['steps']) + ')')
    if 'soak' in r:
        s = r['soak']
        print(f"recorder soak ({s['storage']}, 11 topics x 1 kHz, {s['duration_s']:.0f} s): RSS {s['rss_first_mb']} -> "
              f"{s['rss_last_mb']} MB (max {s['rss_max_mb']}), slope {s['rss_slope_mb_per_min']:.2f} MB/min, "
              f"lost {s['lost']}")
    print(json.dumps(r))


if __name__ == '__main__':
    sys.exit(main())
