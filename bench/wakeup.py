"""The machine's own wake-up latency: the floor under a free-running plant's largest period.

A plant's clock thread sleeps to an absolute 1 ms grid and steps; its period can be no steadier than the
kernel (and, in a virtual machine, the host) wakes a thread that does nothing else. One probe process per
CPU, pinned to it, at ``SCHED_FIFO`` 99 where allowed (else normal scheduling, said in the output), sleeps
to the same 1 ms grid for ``duration`` s and records how late each wake-up was. Reported per CPU: the
wake-ups, the largest lateness, how many were more than 1 and 4 ms late, and the instants of those above
2 ms; over the CPUs, the largest lateness and the episodes in which every CPU was late at once (within 5
ms: the whole machine stopped, as when a host deschedules a virtual machine's CPUs).

    .venv/bin/python -m bench.wakeup [--duration 60]

:class:`Probe` runs the same beside a benchmark's run (``bench.free_running``, ``bench.two_hosts``), so a
run's largest period is printed next to the largest wake-up lateness of the same minute, and each of the
plants' long periods (``long_periods`` of their timing summaries) is checked for a machine stall at the
same instant (:func:`coinciding`). A probe costs
about 1 % of a CPU (a wake-up a millisecond per CPU) and, at priority 99, preempts the plants for a few
microseconds each time.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from typing import Any

PERIOD_NS = 1_000_000
LATE_NS = (1_000_000, 4_000_000)
LISTED_NS = 2_000_000
"""Wake-ups later than this are listed (instant and lateness), at most :data:`MAX_LISTED` of them."""
MAX_LISTED = 5000
PRIORITY = 99
TOGETHER_S = 0.005


def probe(cpu: int, duration: float, priority: int, stop: list[int] | None = None) -> dict[str, Any]:
    """Sleep to a 1 ms grid on ``cpu`` for ``duration`` s (0: until ``stop`` is not empty); the lateness
    figures (see the module doc)."""
    os.sched_setaffinity(0, {cpu})
    policy = 'normal'
    if priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            policy = f'SCHED_FIFO {priority}'
        except OSError:
            pass
    clock = time.monotonic_ns
    due = clock() + PERIOD_NS
    end = due + int(duration * 1e9) if duration > 0 else None
    worst, wakeups = 0, 0
    over = [0, 0]
    late: list[tuple[float, float]] = []
    stop = [] if stop is None else stop
    while (end is None or due < end) and not stop:
        gap = due - clock()
        if gap > 0:
            time.sleep(gap / 1e9)
        now = clock()
        lat = now - due
        wakeups += 1
        worst = max(worst, lat)
        over[0] += lat > LATE_NS[0]
        over[1] += lat > LATE_NS[1]
        if lat > LISTED_NS and len(late) < MAX_LISTED:
            late.append((now / 1e9, lat / 1e6))
        due += PERIOD_NS
        if now - due > PERIOD_NS:  # after a long stall: the next grid point ahead, not a burst of catch-up
            due += (now - due) // PERIOD_NS * PERIOD_NS
    return {'cpu': cpu, 'policy': policy, 'wakeups': wakeups, 'max_ms': worst / 1e6, 'over_1ms': over[0],
            'over_4ms': over[1], 'late': late}


class Probe:
    """:func:`probe` on every CPU in child processes, from :meth:`start` for ``duration`` s (0: until
    :meth:`result`); :meth:`result` ends them (SIGTERM) and gives :func:`summarize` of their figures."""

    def __init__(self, duration: float = 0.0, priority: int = PRIORITY) -> None:
        self.duration, self.priority = duration, priority
        self.procs: list[subprocess.Popen] = []

    def start(self) -> Probe:
        for cpu in sorted(os.sched_getaffinity(0)):
            self.procs.append(subprocess.Popen(
                [sys.executable, '-m', 'bench.wakeup', '--child', str(cpu), '--duration', repr(self.duration),
                 '--priority', str(self.priority)], stdout=subprocess.PIPE, text=True))
        for p in self.procs:  # each has its SIGTERM handler once it says so
            assert p.stdout is not None
            if p.stdout.readline().strip() != 'ready':
                self.stop()
                raise RuntimeError(f'the wake-up probe did not start (exit {p.wait()})')
        return self

    def result(self, timeout: float = 120.0) -> dict[str, Any]:
        cpus = []
        if not self.duration:
            for p in self.procs:
                p.terminate()
        for p in self.procs:
            try:
                out, _ = p.communicate(timeout=self.duration + timeout)
            except subprocess.TimeoutExpired:
                self.stop()
                raise RuntimeError(f'the wake-up probe did not end within {timeout:g} s of its stop') from None
            if p.returncode != 0:
                raise RuntimeError(f'the wake-up probe exited {p.returncode}')
            cpus.append(json.loads(out))
        return summarize(cpus)

    def stop(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.kill()
                p.wait()


def summarize(cpus: list[dict[str, Any]]) -> dict[str, Any]:
    """Over the CPUs: the largest lateness, the wake-ups more than 4 ms late, and the episodes in which every
    CPU was more than 4 ms late within :data:`TOGETHER_S` of each other (instant, largest lateness)."""
    together = []
    late4 = [[(t, m) for t, m in c['late'] if m > LATE_NS[1] / 1e6] for c in cpus]
    if len(cpus) > 1:
        for t, lat in late4[0]:
            others = [max((m for u, m in c if abs(u - t) <= TOGETHER_S), default=None) for c in late4[1:]]
            if all(o is not None for o in others):
                together.append((t, max([lat, *others])))
    return {'cpus': cpus, 'policy': cpus[0]['policy'] if cpus else 'none',
            'max_ms': max((c['max_ms'] for c in cpus), default=0.0),
            'over_4ms': sum(c['over_4ms'] for c in cpus), 'all_cpus_late': together}


def coinciding(periods: list[list[float]], s: dict[str, Any]) -> int:
    """How many of a plant's ``long_periods`` (end on the monotonic clock in s, length in ms) overlap a
    wake-up of the probe ``s`` more than :data:`LISTED_NS` late on some CPU (the interval from its due
    instant to its wake-up): stalls the machine gave every thread, not only the plant's."""
    stalls = [(t - m / 1e3, t) for c in s['cpus'] for t, m in c['late']]
    return sum(any(a < end and b > end - ms / 1e3 for a, b in stalls) for end, ms in periods)


def line(s: dict[str, Any]) -> str:
    return (f"machine wake-up ({s['policy']}, {len(s['cpus'])} CPUs): max {s['max_ms']:.2f} ms, "
            f"{s['over_4ms']} wake-ups > 4 ms late, {len(s['all_cpus_late'])} with every CPU late at once")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='seconds')
    ap.add_argument('--priority', type=int, default=PRIORITY, help='SCHED_FIFO priority, 0: normal scheduling')
    ap.add_argument('--child', type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child is not None:
        stop: list[int] = []
        # SIGTERM ends it (SIGINT may be ignored: a child of a background job without job control inherits that).
        signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
        print('ready', flush=True)
        print(json.dumps(probe(a.child, a.duration, a.priority, stop)))
        return 0
    s = Probe(a.duration, a.priority).start().result()
    for c in s['cpus']:
        worst = [(t, lat) for t, lat in c['late'] if lat > LATE_NS[1] / 1e6][:8]
        print(f"  cpu {c['cpu']}: {c['wakeups']} wake-ups, max {c['max_ms']:.2f} ms late, {c['over_1ms']} > 1 ms, "
              f"{c['over_4ms']} > 4 ms" + ''.join(f'; {lat:.1f} ms at {t:.3f} s' for t, lat in worst))
    print(line(s))
    for t, lat in s['all_cpus_late']:
        print(f'  every CPU late at once: {lat:.1f} ms at {t:.3f} s (monotonic)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
