"""Shared helpers of the benchmarks: percentiles, /proc sampling of processes, the repo's interpreter."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable
CLK_TCK = os.sysconf('SC_CLK_TCK')
PAGE = os.sysconf('SC_PAGE_SIZE')


def percentile(values, q: float) -> float:
    import numpy as np
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else float('nan')


def cpu_seconds(pid: int) -> float | None:
    """utime + stime of a process (and its reaped children, which nodes do not have) in seconds."""
    try:
        f = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(f[11]) + int(f[12])) / CLK_TCK


def thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds per thread name of a process (threads of one name summed)."""
    out: dict[str, float] = {}
    try:
        tasks = list(Path(f'/proc/{pid}/task').iterdir())
    except OSError:
        return out
    for t in tasks:
        try:
            text = (t / 'stat').read_text()
        except OSError:
            continue
        name = text[text.index('(') + 1:text.rindex(')')]
        f = text.rsplit(')', 1)[1].split()
        out[name] = out.get(name, 0.0) + (int(f[11]) + int(f[12])) / CLK_TCK
    return out


def ctx_switches(pid: int) -> int | None:
    """Voluntary context switches of all threads of a process (each one a wake-up)."""
    total = 0
    try:
        tasks = list(Path(f'/proc/{pid}/task').iterdir())
    except OSError:
        return None
    for t in tasks:
        try:
            for line in (t / 'status').read_text().splitlines():
                if line.startswith('voluntary_ctxt_switches:'):
                    total += int(line.split()[1])
        except OSError:
            continue
    return total


def rss_mb(pid: int) -> tuple[float, float] | None:
    """(current, peak) resident memory of a process in MB, from /proc/<pid>/status."""
    try:
        text = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return None
    vals = {'VmRSS': float('nan')}
    for line in text.splitlines():
        if line.startswith(('VmRSS:', 'VmHWM:')):
            k, v = line.split(':', 1)
            vals[k] = int(v.split()[0]) / 1024.0
    return vals.get('VmRSS', float('nan')), vals.get('VmHWM', float('nan'))


class ProcSampler:
    """Samples CPU time and memory of named processes; call :meth:`sample` now and then."""

    def __init__(self) -> None:
        self.pids: dict[str, int] = {}
        self.first: dict[str, tuple[float, float]] = {}
        self.last: dict[str, tuple[float, float]] = {}
        self.rss: dict[str, list[tuple[float, float]]] = {}
        self.peak: dict[str, float] = {}
        self.threads: dict[str, dict[str, float]] = {}

    def add(self, name: str, pid: int) -> None:
        self.pids[name] = pid

    def sample(self) -> None:
        now = time.monotonic()
        for name, pid in self.pids.items():
            c = cpu_seconds(pid)
            m = rss_mb(pid)
            if c is None or m is None or m[0] != m[0]:
                continue
            self.threads[name] = thread_cpu(pid)
            x = ctx_switches(pid) or 0
            self.first.setdefault(name, (now, c, x))
            self.last[name] = (now, c, x)
            self.rss.setdefault(name, []).append((now, m[0]))
            self.peak[name] = max(self.peak.get(name, 0.0), m[1])

    def rebase(self) -> None:
        """Count CPU from now on (e.g. once the loop starts, leaving out start-up)."""
        self.first.clear()
        self.sample()

    def summary(self) -> dict[str, dict[str, float]]:
        out = {}
        for name in self.pids:
            if name not in self.last:
                continue
            (t0, c0, x0), (t1, c1, x1) = self.first[name], self.last[name]
            rss = [r for _, r in self.rss[name]]
            out[name] = {'wakeups': x1 - x0, 'cpu_percent': 100.0 * (c1 - c0) / (t1 - t0) if t1 > t0 else float('nan'),
                         'cpu_s': c1 - c0, 'rss_mb': rss[-1], 'rss_peak_mb': self.peak[name],
                         'rss_first_mb': rss[0],
                         'threads_cpu_s': {k: round(v, 2) for k, v in sorted(self.threads.get(name, {}).items(),
                                                                               key=lambda kv: -kv[1])[:6]}}
        return out


def ros_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env['PYTHONUNBUFFERED'] = '1'
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    return env


def stop(popen, grace: float = 5.0) -> int | None:
    """SIGINT, then SIGKILL after ``grace`` s, one process by its PID."""
    import signal
    import subprocess
    if popen.poll() is None:
        popen.send_signal(signal.SIGINT)
        try:
            popen.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            popen.kill()
            popen.wait(timeout=5)
    return popen.returncode


def fmt(v: float, nd: int = 3) -> str:
    return f'{v:.{nd}f}' if isinstance(v, float) else str(v)


def sigterm_raises() -> None:
    """SIGTERM (e.g. from ``timeout``) raises KeyboardInterrupt, so every ``finally`` stops its processes."""
    import signal

    def handler(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, handler)
